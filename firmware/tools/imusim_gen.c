/*
 * imusim_gen.c - write a chip's true signal straight from sim_signal_value() to a .npy file,
 * for fast statistical tests of the noise model (tests/test_sim_noise.py).
 *
 *   imusim_gen [--scenario FILE] [--seed N] [--chip gyro|accel] [--odr HZ] [--run R]
 *              [--every K] [--lsb X] --n N --out FILE.npy
 *
 * Writes a float64 array of shape (N, 3): samples 0, K, 2K, ... (N of them) of run R (default 1)
 * of the chip's signal at nominal ODR HZ (default 800), in output units.  --lsb X rounds each
 * value to the nearest multiple of X, as the models' quantisation does (sim_noise_quantise,
 * unsaturated).  No sample clock is attached: the instants are origin + k/ODR.
 * Exit status 0, or 2 with a message for bad arguments, scenario or output file.
 */
#include <errno.h>
#include <getopt.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "noise.h"
#include "scenario.h"
#include "signal.h"

static int fail(const char *msg, const char *arg)
{
	fprintf(stderr, "imusim_gen: %s%s%s\n", msg, arg ? ": " : "", arg ? arg : "");
	return 2;
}

static int write_header(FILE *f, unsigned long long n)
{
	char hdr[128];
	int hl = snprintf(hdr, sizeof(hdr),
			  "{'descr': '<f8', 'fortran_order': False, 'shape': (%llu, 3), }", n);
	int pad = (64 - (10 + hl + 1) % 64) % 64;
	unsigned hlen = (unsigned)(hl + pad + 1);
	unsigned char pre[10] = { 0x93, 'N', 'U', 'M', 'P', 'Y', 1, 0, (unsigned char)(hlen & 0xFF),
				  (unsigned char)(hlen >> 8) };
	if (fwrite(pre, 1, sizeof(pre), f) != sizeof(pre) || fwrite(hdr, 1, (size_t)hl, f) != (size_t)hl)
		return -1;
	for (int i = 0; i < pad; i++)
		fputc(' ', f);
	return fputc('\n', f) == EOF ? -1 : 0;
}

int main(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "scenario", required_argument, NULL, 's' }, { "seed", required_argument, NULL, 'S' },
		{ "chip", required_argument, NULL, 'c' },     { "odr", required_argument, NULL, 'o' },
		{ "run", required_argument, NULL, 'r' },      { "every", required_argument, NULL, 'e' },
		{ "lsb", required_argument, NULL, 'l' },      { "n", required_argument, NULL, 'n' },
		{ "out", required_argument, NULL, 'O' },      { NULL, 0, NULL, 0 },
	};
	const char *scen = NULL, *out = NULL, *seedarg = NULL;
	unsigned chip = 0;
	double odr = 800.0, lsb = 0.0;
	uint64_t run = 1, every = 1, n = 0;
	char err[SCN_ERR_MAX];
	int c;

	while ((c = getopt_long(argc, argv, "", opts, NULL)) != -1) {
		char *end = NULL;
		switch (c) {
		case 's': scen = optarg; break;
		case 'S': seedarg = optarg; break;
		case 'O': out = optarg; break;
		case 'c':
			if (!strcmp(optarg, "gyro"))
				chip = 0;
			else if (!strcmp(optarg, "accel"))
				chip = 1;
			else
				return fail("--chip must be gyro or accel", optarg);
			break;
		case 'o':
			odr = strtod(optarg, &end);
			if (*end || !(odr > 0))
				return fail("bad --odr", optarg);
			break;
		case 'l':
			lsb = strtod(optarg, &end);
			if (*end || !(lsb > 0))
				return fail("bad --lsb", optarg);
			break;
		case 'r': case 'e': case 'n': {
			uint64_t v;
			if (scenario_parse_seed(optarg, &v) || (c == 'e' && v == 0))
				return fail("bad number", optarg);
			if (c == 'r')
				run = v;
			else if (c == 'e')
				every = v;
			else
				n = v;
			break;
		}
		default:
			return fail("usage: imusim_gen [--scenario F] [--seed N] [--chip gyro|accel] "
				    "[--odr HZ] [--run R] [--every K] [--lsb X] --n N --out F.npy", NULL);
		}
	}
	if (!out || !n)
		return fail("--n and --out are required", NULL);

	struct scenario scn;
	scenario_defaults(&scn);
	if (scen && scenario_load(&scn, scen, err, sizeof(err)))
		return fail(err, NULL);
	if (seedarg && scenario_parse_seed(seedarg, &scn.seed))
		return fail("bad --seed", seedarg);

	static struct sim_signal sig;
	if (sim_signal_init(&sig, chip ? &scn.accel : &scn.gyro, scn.seed, chip))
		return fail("bad signal configuration", NULL);

	FILE *f = fopen(out, "wb");
	if (!f)
		return fail(strerror(errno), out);
	if (write_header(f, (unsigned long long)n))
		return fail("write error", out);
	enum { CHUNK = 4096 };
	static double buf[CHUNK][3];
	size_t nb = 0;
	for (uint64_t i = 0; i < n; i++) {
		sim_signal_value(&sig, run, i * every, odr, 1.0, buf[nb]);
		if (lsb > 0)
			for (int a = 0; a < 3; a++)
				buf[nb][a] = lsb * sim_noise_quantise(buf[nb][a], lsb, INT32_MIN,
								      INT32_MAX);
		if (++nb == CHUNK) {
			fwrite(buf, sizeof(buf[0]), nb, f);
			nb = 0;
		}
	}
	if (nb)
		fwrite(buf, sizeof(buf[0]), nb, f);
	if (ferror(f) | fclose(f))
		return fail("write error", out);
	return 0;
}
