/*
 * truth.c - the truth record and its writer (truth.h; format in docs/simulator.md).
 */
#include "truth.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "signal.h"
#include "simclock.h"

struct truth_run {
	struct sample_clock sc;
	int64_t t_end;
	bool open;
	const char *ended_by; /* "run_end", "next_run", "exit" */
};

struct truth_fault {
	char chip[16];
	char type[32];
	int64_t t0, t1;
	char *detail;
};

struct truth_note {
	char *key, *value;
};

static struct {
	pthread_mutex_t lock;
	struct truth_run *runs[SIM_TRUTH_CHIPS];
	size_t nruns[SIM_TRUTH_CHIPS], caprun[SIM_TRUTH_CHIPS];
	struct truth_fault *faults;
	size_t nfaults, capfaults;
	struct truth_note *notes;
	size_t nnotes, capnotes;
	uint64_t transfers[SIM_TRUTH_CHIPS], transfers_ok[SIM_TRUTH_CHIPS];
	uint64_t bus_transfers;
	bool have_scn;
	struct scenario scn;
	bool incomplete;
	bool used; /* anything recorded: only then is a truth file written */
	/* The simulator's CPU time: counted without the lock (the bus path takes sim_lock).  The
	 * time inside the brackets (and the calibrations); the brackets; the estimated cost of a
	 * bracket's clock reads outside it (the lowest calibration so far, -1 before the first). */
	_Atomic uint64_t cpu_inside_ns, cpu_brackets;
	_Atomic int64_t cpu_probe_ns;
	_Atomic int cpu_on; /* IMUSIM_CPU: -1 not read yet, 0 off, 1 on */
} T = { .lock = PTHREAD_MUTEX_INITIALIZER, .cpu_probe_ns = -1, .cpu_on = -1 };

/* This thread's bracket: depth (0 = none open) and the CPU clock at its outermost start. */
static _Thread_local struct {
	unsigned depth;
	int64_t t0_ns;
} cpu_tl;

static const char *const chip_key[SIM_TRUTH_CHIPS] = { "gyro", "accel" };
static const char *const chip_model[SIM_TRUTH_CHIPS] = { "FXAS21002C", "MMA8451Q" };

/* Grow *arr (element size sz) to hold n+1 elements; false on allocation failure. */
static bool grow(void **arr, size_t *cap, size_t n, size_t sz)
{
	if (n < *cap)
		return true;
	size_t nc = *cap ? 2 * *cap : 16;
	void *p = realloc(*arr, nc * sz);
	if (!p) {
		T.incomplete = true;
		return false;
	}
	*arr = p;
	*cap = nc;
	return true;
}

static void close_run(struct truth_run *r, int64_t t_end, const char *why)
{
	r->open = false;
	r->t_end = t_end;
	r->ended_by = why;
}

void sim_truth_run_begin(unsigned chip_id, const struct sample_clock *sc)
{
	if (chip_id >= SIM_TRUTH_CHIPS)
		return;
	pthread_mutex_lock(&T.lock);
	T.used = true;
	size_t n = T.nruns[chip_id];
	if (n && T.runs[chip_id][n - 1].open)
		close_run(&T.runs[chip_id][n - 1], sc->t_valid, "next_run");
	if (grow((void **)&T.runs[chip_id], &T.caprun[chip_id], n, sizeof(struct truth_run))) {
		T.runs[chip_id][n] = (struct truth_run){ .sc = *sc, .open = true };
		T.nruns[chip_id] = n + 1;
	}
	pthread_mutex_unlock(&T.lock);
}

void sim_truth_run_end(unsigned chip_id, int64_t now)
{
	if (chip_id >= SIM_TRUTH_CHIPS)
		return;
	pthread_mutex_lock(&T.lock);
	size_t n = T.nruns[chip_id];
	if (n && T.runs[chip_id][n - 1].open)
		close_run(&T.runs[chip_id][n - 1], now, "run_end");
	pthread_mutex_unlock(&T.lock);
}

/* ---- CPU time ---------------------------------------------------------------------------- */

#define CPU_PROBES 15 /* empty brackets timed by one calibration (odd: a true median) */
#define CPU_RECALIBRATE_FROM 64 /* calibrate again at 64, 128, 256, ... brackets */

static int64_t thread_cpu_ns(void)
{
	struct timespec ts;

	if (clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts))
		return 0; /* Linux always has it; a failed read counts nothing */
	return (int64_t)ts.tv_sec * 1000000000ll + ts.tv_nsec;
}

/* The CPU time of the whole process (all its threads), ns. */
static int64_t process_cpu_ns(void)
{
	struct timespec ts;

	if (clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts))
		return 0;
	return (int64_t)ts.tv_sec * 1000000000ll + ts.tv_nsec;
}

static int cmp_i64(const void *a, const void *b)
{
	int64_t x = *(const int64_t *)a, y = *(const int64_t *)b;
	return (x > y) - (x < y);
}

/* The cost of a bracket's clock reads that falls outside it: a clock read is sampled part-way
 * through its own system call, so the part before the first sample and after the second (the
 * outside) is about the part between them in an empty bracket (the inside).  One calibration
 * takes the median of CPU_PROBES empty brackets; the estimate is the lowest calibration so far
 * (one taken while another process shares the core runs slow, and its error would count once
 * per bracket).  The calibration's own time is counted. */
static void cpu_calibrate(void)
{
	int64_t d[CPU_PROBES];
	int64_t start = thread_cpu_ns();

	for (unsigned i = 0; i < CPU_PROBES; i++) {
		int64_t t0 = thread_cpu_ns();
		d[i] = thread_cpu_ns() - t0;
	}
	qsort(d, CPU_PROBES, sizeof(d[0]), cmp_i64);
	int64_t m = d[CPU_PROBES / 2] > 0 ? d[CPU_PROBES / 2] : 0;
	int64_t old = atomic_load(&T.cpu_probe_ns);
	while ((old < 0 || m < old) && !atomic_compare_exchange_weak(&T.cpu_probe_ns, &old, m))
		;
	atomic_fetch_add_explicit(&T.cpu_inside_ns, (uint64_t)(thread_cpu_ns() - start),
				  memory_order_relaxed);
}

/* IMUSIM_CPU=1 turns the count on (read once; another value is reported once and leaves it
 * off). */
static bool cpu_on(void)
{
	int on = atomic_load_explicit(&T.cpu_on, memory_order_relaxed);

	if (on < 0) {
		const char *e = getenv("IMUSIM_CPU");

		on = e && !strcmp(e, "1");
		if (e && *e && strcmp(e, "0") && strcmp(e, "1"))
			fprintf(stderr, "imusim: IMUSIM_CPU: must be 0 or 1, not %s (CPU not counted)\n", e);
		atomic_store(&T.cpu_on, on);
	}
	return on;
}

void sim_truth_cpu_enter(void)
{
	if (!cpu_on())
		return;
	if (cpu_tl.depth++)
		return;
	if (atomic_load_explicit(&T.cpu_probe_ns, memory_order_relaxed) < 0)
		cpu_calibrate(); /* (two threads may both do it: both count, the lower is kept) */
	cpu_tl.t0_ns = thread_cpu_ns();
}

void sim_truth_cpu_leave(void)
{
	if (!cpu_on() || !cpu_tl.depth || --cpu_tl.depth)
		return;
	int64_t d = thread_cpu_ns() - cpu_tl.t0_ns;
	atomic_fetch_add_explicit(&T.cpu_inside_ns, (uint64_t)(d > 0 ? d : 0), memory_order_relaxed);
	uint64_t n = atomic_fetch_add_explicit(&T.cpu_brackets, 1, memory_order_relaxed) + 1;
	if (n >= CPU_RECALIBRATE_FROM && !(n & (n - 1)))
		cpu_calibrate();
}

int64_t sim_truth_cpu_probe_ns(void)
{
	int64_t p = atomic_load_explicit(&T.cpu_probe_ns, memory_order_relaxed);
	return p > 0 ? p : 0;
}

uint64_t sim_truth_cpu_brackets(void)
{
	return atomic_load_explicit(&T.cpu_brackets, memory_order_relaxed) + (cpu_tl.depth ? 1 : 0);
}

uint64_t sim_truth_cpu_ns(void)
{
	uint64_t n = atomic_load_explicit(&T.cpu_inside_ns, memory_order_relaxed);

	if (cpu_tl.depth) {
		int64_t d = thread_cpu_ns() - cpu_tl.t0_ns;
		n += (uint64_t)(d > 0 ? d : 0);
	}
	return n + sim_truth_cpu_brackets() * (uint64_t)sim_truth_cpu_probe_ns();
}

/* ---- the record ------------------------------------------------------------------------ */

void sim_truth_transfer(unsigned chip_mask, bool ok)
{
	pthread_mutex_lock(&T.lock);
	T.bus_transfers++;
	for (unsigned c = 0; c < SIM_TRUTH_CHIPS; c++)
		if (chip_mask & (1u << c)) {
			T.transfers[c]++;
			T.transfers_ok[c] += ok;
		}
	pthread_mutex_unlock(&T.lock);
}

static char *dup_or_null(const char *s)
{
	if (!s)
		return NULL;
	char *d = strdup(s);
	if (!d)
		T.incomplete = true;
	return d;
}

void sim_truth_fault(const char *chip, const char *type, int64_t t_start_ns, int64_t t_end_ns,
		     const char *detail)
{
	pthread_mutex_lock(&T.lock);
	T.used = true;
	if (grow((void **)&T.faults, &T.capfaults, T.nfaults, sizeof(struct truth_fault))) {
		struct truth_fault *f = &T.faults[T.nfaults++];
		memset(f, 0, sizeof(*f));
		snprintf(f->chip, sizeof(f->chip), "%s", chip ? chip : "");
		snprintf(f->type, sizeof(f->type), "%s", type ? type : "");
		f->t0 = t_start_ns;
		f->t1 = t_end_ns;
		f->detail = dup_or_null(detail);
	}
	pthread_mutex_unlock(&T.lock);
}

void sim_truth_note(const char *key, const char *value)
{
	if (!key)
		return;
	pthread_mutex_lock(&T.lock);
	T.used = true;
	size_t i;
	for (i = 0; i < T.nnotes; i++)
		if (!strcmp(T.notes[i].key, key))
			break;
	if (i < T.nnotes) {
		free(T.notes[i].value);
		T.notes[i].value = dup_or_null(value ? value : "");
	} else if (grow((void **)&T.notes, &T.capnotes, T.nnotes, sizeof(struct truth_note))) {
		T.notes[T.nnotes].key = dup_or_null(key);
		T.notes[T.nnotes].value = dup_or_null(value ? value : "");
		if (T.notes[T.nnotes].key)
			T.nnotes++;
	}
	pthread_mutex_unlock(&T.lock);
}

void sim_truth_set_scenario(const struct scenario *s)
{
	pthread_mutex_lock(&T.lock);
	T.scn = *s;
	T.have_scn = true;
	pthread_mutex_unlock(&T.lock);
}

void sim_truth_clear(void)
{
	pthread_mutex_lock(&T.lock);
	for (unsigned c = 0; c < SIM_TRUTH_CHIPS; c++) {
		free(T.runs[c]);
		T.runs[c] = NULL;
		T.nruns[c] = T.caprun[c] = 0;
	}
	for (size_t i = 0; i < T.nfaults; i++)
		free(T.faults[i].detail);
	free(T.faults);
	for (size_t i = 0; i < T.nnotes; i++) {
		free(T.notes[i].key);
		free(T.notes[i].value);
	}
	free(T.notes);
	T.faults = NULL;
	T.notes = NULL;
	T.nfaults = T.capfaults = T.nnotes = T.capnotes = 0;
	memset(T.transfers, 0, sizeof(T.transfers));
	memset(T.transfers_ok, 0, sizeof(T.transfers_ok));
	T.bus_transfers = 0;
	T.have_scn = T.incomplete = T.used = false;
	atomic_store(&T.cpu_inside_ns, 0);
	atomic_store(&T.cpu_brackets, 0);
	pthread_mutex_unlock(&T.lock);
}

/* ---- JSON output ---------------------------------------------------------------------- */

static void json_str(FILE *f, const char *s)
{
	fputc('"', f);
	for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
		if (*p == '"' || *p == '\\')
			fprintf(f, "\\%c", *p);
		else if (*p < 0x20)
			fprintf(f, "\\u%04x", *p);
		else
			fputc(*p, f);
	}
	fputc('"', f);
}

static void json_num(FILE *f, double v)
{
	if (isfinite(v))
		fprintf(f, "%.17g", v);
	else
		fputs("null", f);
}

static void json_key(FILE *f, const char *indent, const char *key, const char *suffix)
{
	fprintf(f, ",\n%s\"%s%s%s\": ", indent, key, suffix ? "_" : "", suffix ? suffix : "");
}

static void json_vec(FILE *f, const double *v, unsigned n, double scale)
{
	fputc('[', f);
	for (unsigned i = 0; i < n; i++) {
		if (i)
			fputs(", ", f);
		json_num(f, v[i] * scale);
	}
	fputc(']', f);
}

/* A per-axis quantity in output and SI units: "<key>_<unit><per>" for both unit systems. */
static void json_both(FILE *f, const char *ind, const char *key, const double v[3],
		      const char *out_unit, const char *si_unit, double si_scale, const char *per)
{
	char suffix[64];
	snprintf(suffix, sizeof(suffix), "%s%s", out_unit, per);
	json_key(f, ind, key, suffix);
	json_vec(f, v, 3, 1.0);
	snprintf(suffix, sizeof(suffix), "%s%s", si_unit, per);
	json_key(f, ind, key, suffix);
	json_vec(f, v, 3, si_scale);
}

static void json_scn_chip(FILE *f, unsigned id, const struct scn_chip *c, uint64_t seed)
{
	static const char *const motion[] = { "none", "constant", "rocking", "step" };
	const char *ind = "      ";
	const char *u = id == 0 ? "dps" : "g";
	const char *si = id == 0 ? "rad_s" : "m_s2";
	double k = id == 0 ? M_PI / 180.0 : 9.80665;
	const struct scn_signal *g = &c->sig;

	fprintf(f, "    \"%s\": {\n%s\"chip\": \"%s\"", chip_key[id], ind, chip_model[id]);
	json_key(f, ind, "present", NULL);
	fputs(c->present ? "true" : "false", f);
	json_key(f, ind, "address", NULL);
	fprintf(f, "%u", c->address);
	json_key(f, ind, "who_am_i", NULL);
	fprintf(f, "%u", c->who_am_i);
	json_key(f, ind, "output_unit", NULL);
	json_str(f, u);
	json_key(f, ind, "si_unit", NULL);
	json_str(f, si);
	json_both(f, ind, "bias", c->bias, u, si, k, "");
	if (id == 1)
		json_both(f, ind, "gravity", c->gravity, u, si, k, "");
	json_both(f, ind, "white_noise", c->white_noise, u, si, k, "_per_sqrt_hz");
	json_both(f, ind, "bias_instability", g->bias_instability, u, si, k, "");
	json_key(f, ind, "flicker_band_s", NULL);
	json_vec(f, g->flicker_band_s, 2, 1.0);
	double floor3[3];
	for (int a = 0; a < 3; a++)
		floor3[a] = g->bias_instability[a] * sqrt(2.0 * M_LN2 / M_PI);
	json_both(f, ind, "flicker_adev_floor", floor3, u, si, k, "");
	json_both(f, ind, "rate_random_walk", g->rate_random_walk, u, si, k, "_per_sqrt_s");
	json_both(f, ind, "rate_ramp", g->rate_ramp, u, si, k, "_per_s");
	json_both(f, ind, "bias_tempco", g->bias_tempco, u, si, k, "_per_c");
	json_key(f, ind, "bias_tempco_ref_c", NULL);
	json_num(f, 25.0);
	json_key(f, ind, "temperature_c", NULL);
	json_num(f, c->temperature_c);
	json_key(f, ind, "temperature_ramp_c_per_hour", NULL);
	json_num(f, g->temp_ramp_c_per_hour);
	json_key(f, ind, "temperature_sine_amplitude_c", NULL);
	json_num(f, g->temp_sine[0]);
	json_key(f, ind, "temperature_sine_period_s", NULL);
	json_num(f, g->temp_sine[1]);
	json_both(f, ind, "vibration_amplitude", g->vibration, u, si, k, "");
	json_key(f, ind, "vibration_freq_hz", NULL);
	json_num(f, g->vibration[3]);
	json_key(f, ind, "motion", NULL);
	json_str(f, motion[g->motion]);
	json_both(f, ind, "motion_value", g->motion_value, u, si, k, "");
	json_key(f, ind, g->motion == SCN_MOTION_ROCKING ? "motion_period_s" : "motion_t_on_s",
		 NULL);
	json_num(f, g->motion_param[0]);
	json_key(f, ind, "motion_t_off_s", NULL);
	json_num(f, g->motion_param[1]);
	json_key(f, ind, "odr_error_ppm", NULL);
	json_num(f, c->odr_error_ppm);
	json_key(f, ind, "odr_drift_ppm_per_hour", NULL);
	json_num(f, g->odr_drift_ppm_per_hour);
	json_key(f, ind, "reset_time_ms", NULL);
	json_num(f, c->reset_time_ms);
	/* the flicker generator actually used (signal.c) */
	struct sim_signal *s = calloc(1, sizeof(*s));
	json_key(f, ind, "flicker_components", NULL);
	fputc('[', f);
	if (s && !sim_signal_init(s, c, seed, id) && s->any_flk) {
		for (unsigned j = 0; j < s->nflk; j++) {
			double sig[3];
			for (int a = 0; a < 3; a++)
				sig[a] = g->bias_instability[a] * s->flk_sigma_per_b;
			fprintf(f, "%s{\"tau_c_s\": ", j ? ", " : "");
			json_num(f, s->flk_tau_s[j]);
			fprintf(f, ", \"sigma_%s\": ", u);
			json_vec(f, sig, 3, 1.0);
			fprintf(f, ", \"sigma_%s\": ", si);
			json_vec(f, sig, 3, k);
			fputc('}', f);
		}
	}
	fputs("]\n    }", f);
	free(s);
}

static int write_npy(const char *path, const struct truth_run *runs, size_t nruns,
		     const uint64_t *counts, uint64_t total)
{
	FILE *f = fopen(path, "wbe");
	if (!f)
		return -1;
	char hdr[128];
	int hl = snprintf(hdr, sizeof(hdr), "{'descr': '<i8', 'fortran_order': False, "
					    "'shape': (%llu,), }", (unsigned long long)total);
	int pad = 64 - (10 + hl + 1) % 64;
	if (pad == 64)
		pad = 0;
	unsigned hlen = (unsigned)(hl + pad + 1);
	unsigned char pre[10] = { 0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, (unsigned char)(hlen & 0xFF),
				  (unsigned char)(hlen >> 8) };
	fwrite(pre, 1, sizeof(pre), f);
	fwrite(hdr, 1, (size_t)hl, f);
	for (int i = 0; i < pad; i++)
		fputc(' ', f);
	fputc('\n', f);
	int64_t buf[4096];
	size_t nb = 0;
	for (size_t r = 0; r < nruns; r++) {
		for (uint64_t k = 0; k < counts[r]; k++) {
			int64_t t = sample_clock_instant(&runs[r].sc, k);
			/* little-endian int64 (the .npy descr); all our targets are little-endian */
			buf[nb++] = t;
			if (nb == sizeof(buf) / sizeof(buf[0])) {
				fwrite(buf, sizeof(buf[0]), nb, f);
				nb = 0;
			}
		}
	}
	if (nb)
		fwrite(buf, sizeof(buf[0]), nb, f);
	int rc = ferror(f) ? -1 : 0;
	if (fclose(f))
		rc = -1;
	return rc;
}

static void load_scenario_from_env(struct scenario *s)
{
	char err[SCN_ERR_MAX];
	const char *p = getenv("IMUSIM_SCENARIO");
	const char *e;

	scenario_defaults(s);
	if (p && *p)
		scenario_load(s, p, err, sizeof(err)); /* the library already reported problems */
	if ((e = getenv("IMUSIM_SEED")) && *e)
		scenario_parse_seed(e, &s->seed);
	if ((e = getenv("IMUSIM_BUS")) && *e)
		scenario_parse_bus(e, &s->bus);
}

static int write_locked(const char *path, int64_t now)
{
	struct scenario scn;
	if (T.have_scn)
		scn = T.scn;
	else
		load_scenario_from_env(&scn);

	size_t plen = strlen(path);
	char *tmp = malloc(plen + 32);
	char *ipath = malloc(plen + 32);
	if (!tmp || !ipath) {
		free(tmp);
		free(ipath);
		errno = ENOMEM;
		return -1;
	}
	int rc = 0;
	snprintf(tmp, plen + 32, "%s.tmp", path);
	FILE *f = fopen(tmp, "we");
	if (!f) {
		free(tmp);
		free(ipath);
		return -1;
	}
	fprintf(f, "{\n  \"format\": \"imusim-truth\",\n  \"version\": 1,\n  \"seed\": %llu,\n"
		   "  \"bus\": %d,\n  \"t_write_ns\": %lld,\n  \"complete\": %s,\n",
		(unsigned long long)scn.seed, scn.bus, (long long)now,
		T.incomplete ? "false" : "true");
	fputs("  \"scenario\": {\n", f);
	json_scn_chip(f, 0, &scn.gyro, scn.seed);
	fputs(",\n", f);
	json_scn_chip(f, 1, &scn.accel, scn.seed);
	fputs("\n  },\n  \"chips\": {\n", f);
	for (unsigned c = 0; c < SIM_TRUTH_CHIPS; c++) {
		size_t n = T.nruns[c];
		uint64_t *counts = calloc(n ? n : 1, sizeof(uint64_t));
		uint64_t total = 0;
		if (!counts) {
			rc = -1;
			break;
		}
		fprintf(f, "    \"%s\": {\n      \"chip\": \"%s\",\n      \"runs\": [", chip_key[c],
			chip_model[c]);
		for (size_t r = 0; r < n; r++) {
			const struct truth_run *tr = &T.runs[c][r];
			int64_t t_end = tr->open ? now : tr->t_end;
			counts[r] = sample_clock_count(&tr->sc, t_end);
			fprintf(f, "%s\n        {\"index\": %zu, \"t_valid_ns\": %lld, \"t_end_ns\": %lld, "
				   "\"ended_by\": \"%s\", \"odr_nominal_hz\": ",
				r ? "," : "", r, (long long)tr->sc.t_valid, (long long)t_end,
				tr->open ? "exit" : tr->ended_by);
			json_num(f, tr->sc.odr_hz);
			fputs(", \"odr_error_ppm\": ", f);
			json_num(f, tr->sc.ppm);
			fputs(", \"odr_drift_ppm_per_hour\": ", f);
			json_num(f, tr->sc.drift_ppm_per_hour);
			fputs(", \"period0_ns\": ", f);
			json_num(f, tr->sc.period_ns);
			fprintf(f, ", \"samples\": %llu, \"first_sample\": %llu}",
				(unsigned long long)counts[r], (unsigned long long)total);
			total += counts[r];
		}
		fprintf(f, "%s],\n      \"samples\": %llu,\n      \"transfers\": %llu,\n"
			   "      \"transfers_ok\": %llu,\n      \"instants_file\": ",
			n ? "\n      " : "", (unsigned long long)total,
			(unsigned long long)T.transfers[c], (unsigned long long)T.transfers_ok[c]);
		if (n) {
			snprintf(ipath, plen + 32, "%s.%s.instants", path, chip_key[c]);
			const char *base = strrchr(ipath, '/');
			json_str(f, base ? base + 1 : ipath);
			if (write_npy(ipath, T.runs[c], n, counts, total))
				rc = -1;
		} else {
			fputs("null", f);
		}
		fputs("\n    },\n", f);
		free(counts);
	}
	fprintf(f, "    \"bus\": {\"transfers\": %llu}\n", (unsigned long long)T.bus_transfers);
	fputs("  },\n  \"faults\": [", f);
	for (size_t i = 0; i < T.nfaults; i++) {
		const struct truth_fault *ft = &T.faults[i];
		fprintf(f, "%s\n    {\"chip\": ", i ? "," : "");
		json_str(f, ft->chip);
		fputs(", \"type\": ", f);
		json_str(f, ft->type);
		fprintf(f, ", \"t_start_ns\": %lld, \"t_end_ns\": %lld, \"detail\": ",
			(long long)ft->t0, (long long)ft->t1);
		if (ft->detail)
			json_str(f, ft->detail);
		else
			fputs("null", f);
		fputc('}', f);
	}
	fprintf(f, "%s],\n  \"notes\": {", T.nfaults ? "\n  " : "");
	for (size_t i = 0; i < T.nnotes; i++) {
		fprintf(f, "%s\n    ", i ? "," : "");
		json_str(f, T.notes[i].key);
		fputs(": ", f);
		json_str(f, T.notes[i].value ? T.notes[i].value : "");
	}
	/* last, so that they cover nearly all of this writer's own work; null: not counted */
	fprintf(f, "%s},\n", T.nnotes ? "\n  " : "");
	if (cpu_on()) {
		uint64_t sim_ns = sim_truth_cpu_ns();
		fprintf(f, "  \"sim_cpu_brackets\": %llu,\n  \"sim_cpu_probe_ns\": %lld,\n"
			   "  \"sim_cpu_ns\": %llu,\n",
			(unsigned long long)sim_truth_cpu_brackets(), (long long)sim_truth_cpu_probe_ns(),
			(unsigned long long)sim_ns);
	} else {
		fputs("  \"sim_cpu_brackets\": null,\n  \"sim_cpu_probe_ns\": null,\n"
		      "  \"sim_cpu_ns\": null,\n", f);
	}
	fprintf(f, "  \"process_cpu_ns\": %lld\n}\n", (long long)process_cpu_ns());
	if (ferror(f))
		rc = -1;
	if (fclose(f))
		rc = -1;
	if (!rc && rename(tmp, path))
		rc = -1;
	if (rc) {
		int e = errno;
		unlink(tmp);
		errno = e ? e : EIO;
	}
	free(tmp);
	free(ipath);
	return rc;
}

int sim_truth_write(const char *path, int64_t now)
{
	pthread_mutex_lock(&T.lock);
	int rc = write_locked(path, now);
	pthread_mutex_unlock(&T.lock);
	return rc;
}

__attribute__((destructor)) static void sim_truth_at_exit(void)
{
	const char *path = getenv("IMUSIM_TRUTH");

	if (!path || !*path || !T.used)
		return;
	sim_truth_cpu_enter();
	if (sim_truth_write(path, simclock_now()))
		fprintf(stderr, "imusim: writing the truth file %s: %s\n", path, strerror(errno));
	sim_truth_cpu_leave();
}
