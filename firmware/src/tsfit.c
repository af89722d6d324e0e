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

static void sums_update(struct tsfit *f, int64_t k, int64_t t, int sign)
{
	int64_t dk = k - f->base_k, dt = t - f->base_t;

	f->s_k += sign * dk;
	f->s_t += sign * dt;
	f->s_kk += sign * (double)dk * (double)dk;
	f->s_kt += sign * (double)dk * (double)dt;
	f->s_tt += sign * (double)dt * (double)dt;
}

/* Move the base to the newest observation and recompute the sums over the window. */
static void rebase(struct tsfit *f)
{
	unsigned int newest = (f->head + f->n - 1) % TSFIT_WINDOW;

	f->base_k = f->k[newest];
	f->base_t = f->t[newest];
	f->s_k = f->s_t = 0;
	f->s_kk = f->s_kt = f->s_tt = 0;
	for (unsigned int i = 0; i < f->n; i++) {
		unsigned int j = (f->head + i) % TSFIT_WINDOW;

		sums_update(f, f->k[j], f->t[j], 1);
	}
	f->since_rebase = 0;
}

/* The least-squares line from the sums: centred moments, the period (guarded), the centroid
 * and the residual RMS. */
static void refit(struct tsfit *f)
{
	const double n = f->n;
	double mk = (double)f->s_k / n, mt = (double)f->s_t / n;
	double skk = f->s_kk - (double)f->s_k * mk;
	double skt = (double)f->s_kt - (double)f->s_k * mt;
	double stt = f->s_tt - (double)f->s_t * mt, ss;

	/* One observation, or all at one k: keep the period, move the line through them. */
	if (f->n >= 2 && skk > 0) {
		double p = skt / skk;

		/* a period off by more than 10 % is not a chip clock: keep the last good one */
		if (p > 0.9 * f->nominal_period_ns && p < 1.1 * f->nominal_period_ns)
			f->period_ns = p;
	}
	f->k_ref = f->base_k + (int64_t)llround(mk);
	f->t_ref = f->base_t;
	f->dt_ref = mt + f->period_ns * ((double)(f->k_ref - f->base_k) - mk);
	/* Σ residual² about the line of slope P through the centroid (≥ 0 up to rounding) */
	ss = stt - 2.0 * f->period_ns * skt + f->period_ns * f->period_ns * skk;
	f->rms_ns = ss > 0 ? sqrt(ss / n) : 0.0;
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
		sums_update(f, f->k[f->head], f->t[f->head], -1);
		f->head = (f->head + 1) % TSFIT_WINDOW;
		f->n--;
	}
	f->k[(f->head + f->n) % TSFIT_WINDOW] = k;
	f->t[(f->head + f->n) % TSFIT_WINDOW] = t_ns;
	f->n++;
	if (f->n == 1 || ++f->since_rebase >= TSFIT_WINDOW)
		rebase(f);
	else
		sums_update(f, k, t_ns, 1);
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
