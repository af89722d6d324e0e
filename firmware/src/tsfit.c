/* tsfit.c - least-squares sample-instant model (see tsfit.h). */
#include "tsfit.h"

#include <math.h>
#include <string.h>

/* Outlier gate, once TSFIT_GATE_MIN observations are held: |residual| > 4·RMS + P/2. */
#define TSFIT_GATE_MIN 16

void tsfit_reset(struct tsfit *f, double nominal_period_ns)
{
	memset(f, 0, sizeof(*f));
	f->nominal_period_ns = nominal_period_ns;
	f->period_ns = nominal_period_ns;
}

static void refit(struct tsfit *f)
{
	const unsigned int n = f->n;
	int64_t k0 = f->k[(f->head + n - 1) % TSFIT_WINDOW];
	int64_t t0 = f->t[(f->head + n - 1) % TSFIT_WINDOW];
	double sk = 0, st = 0, skk = 0, skt = 0, mk, mt, ss = 0;

	for (unsigned int i = 0; i < n; i++) {
		unsigned int j = (f->head + i) % TSFIT_WINDOW;
		double dk = (double)(f->k[j] - k0), dt = (double)(f->t[j] - t0);

		sk += dk;
		st += dt;
	}
	mk = sk / n;
	mt = st / n;
	for (unsigned int i = 0; i < n; i++) {
		unsigned int j = (f->head + i) % TSFIT_WINDOW;
		double dk = (double)(f->k[j] - k0) - mk, dt = (double)(f->t[j] - t0) - mt;

		skk += dk * dk;
		skt += dk * dt;
	}
	/* One observation, or all at one k: keep the period, move the line through them. */
	if (n >= 2 && skk > 0) {
		double p = skt / skk;

		/* a period off by more than 10 % is not a chip clock: keep the last good one */
		if (p > 0.9 * f->nominal_period_ns && p < 1.1 * f->nominal_period_ns)
			f->period_ns = p;
	}
	f->k_ref = k0 + (int64_t)llround(mk);
	f->t_ref = t0;
	f->dt_ref = mt + f->period_ns * ((double)(f->k_ref - k0) - mk);
	for (unsigned int i = 0; i < n; i++) {
		unsigned int j = (f->head + i) % TSFIT_WINDOW;
		double r = (double)(f->t[j] - t0) - (double)(f->t_ref - t0) - f->dt_ref -
			   f->period_ns * (double)(f->k[j] - f->k_ref);

		ss += r * r;
	}
	f->rms_ns = sqrt(ss / n);
}

bool tsfit_add(struct tsfit *f, int64_t k, int64_t t_ns)
{
	if (f->n >= TSFIT_GATE_MIN) {
		double r = (double)(t_ns - tsfit_at(f, k));

		if (fabs(r) > 4.0 * f->rms_ns + 0.5 * f->period_ns) {
			f->rejected++;
			return false;
		}
	}
	if (f->n == TSFIT_WINDOW) {
		f->head = (f->head + 1) % TSFIT_WINDOW;
		f->n--;
	}
	f->k[(f->head + f->n) % TSFIT_WINDOW] = k;
	f->t[(f->head + f->n) % TSFIT_WINDOW] = t_ns;
	f->n++;
	refit(f);
	return true;
}

int64_t tsfit_at(const struct tsfit *f, int64_t k)
{
	return f->t_ref + (int64_t)llround(f->dt_ref + f->period_ns * (double)(k - f->k_ref));
}

int64_t tsfit_index_at(const struct tsfit *f, int64_t t_ns)
{
	double x = ((double)(t_ns - f->t_ref) - f->dt_ref) / f->period_ns;
	int64_t k = f->k_ref + (int64_t)floor(x);

	/* floor of a rounded model: settle the last ulp against tsfit_at itself */
	while (tsfit_at(f, k + 1) <= t_ns)
		k++;
	while (tsfit_at(f, k) > t_ns)
		k--;
	return k;
}
