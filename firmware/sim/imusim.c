/*
 * imusim.c - wrapper: run a command with the simulated IMU chips preloaded.
 *
 *   imusim [--scenario FILE] [--seed N] [--bus N] [--virtual-time] [--truth PATH] [--help]
 *          -- COMMAND ARGS...
 *
 * Validates the scenario with the library's own parser, finds libimusim.so next to this
 * executable, sets LD_PRELOAD/IMUSIM_* and runs COMMAND as a child (fork+exec+wait), forwarding
 * SIGINT/SIGTERM/SIGHUP/SIGQUIT.  Exit status: the child's, 128+N if it died of signal N,
 * 2 for usage or scenario errors, 127 if COMMAND cannot be executed.
 */
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <signal.h>
#include <stdbool.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "scenario.h"

static volatile sig_atomic_t child_pid;

static void usage(FILE *out)
{
	fputs("usage: imusim [--scenario FILE] [--seed N] [--bus N] [--virtual-time] [--truth PATH]\n"
	      "              [--help] -- COMMAND [ARGS...]\n"
	      "Run COMMAND with simulated FXAS21002C/MMA8451Q chips on /dev/i2c-N "
	      "(see docs/simulator.md).\n"
	      "  --scenario FILE  scene description (key = value; [gyro] and [accel] sections)\n"
	      "  --seed N         noise seed (overrides the scenario's seed)\n"
	      "  --bus N          i2c bus number to simulate (overrides the scenario; default 1)\n"
	      "  --virtual-time   run COMMAND on a virtual clock, as fast as it can go\n"
	      "  --truth PATH     write what the simulator really did (JSON, PATH.<chip>.instants)\n"
	      "  --help           this text\n",
	      out);
}

__attribute__((format(printf, 1, 2))) static int die_usage(const char *fmt, ...);
static int die_usage(const char *fmt, ...)
{
	va_list ap;

	fputs("imusim: ", stderr);
	va_start(ap, fmt);
	vfprintf(stderr, fmt, ap);
	va_end(ap);
	fputs(" (try --help)\n", stderr);
	return 2;
}

static void forward(int sig)
{
	if (child_pid > 0)
		kill((pid_t)child_pid, sig);
}

static int setenv_or_die(const char *name, const char *value)
{
	if (setenv(name, value, 1)) {
		fprintf(stderr, "imusim: setenv %s: %s\n", name, strerror(errno));
		return -1;
	}
	return 0;
}

int main(int argc, char **argv)
{
	static const struct option opts[] = {
		{ "scenario", required_argument, NULL, 's' },
		{ "seed", required_argument, NULL, 'S' },
		{ "bus", required_argument, NULL, 'b' },
		{ "virtual-time", no_argument, NULL, 'V' },
		{ "truth", required_argument, NULL, 'T' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	const char *scenario = NULL, *seed = NULL, *busarg = NULL, *truth = NULL;
	bool virtual_time = false;
	struct scenario scn;
	char err[SCN_ERR_MAX];
	int c;

	opterr = 0;
	while ((c = getopt_long(argc, argv, "+:h", opts, NULL)) != -1) {
		switch (c) {
		case 's': scenario = optarg; break;
		case 'S': seed = optarg; break;
		case 'b': busarg = optarg; break;
		case 'V': virtual_time = true; break;
		case 'T': truth = optarg; break;
		case 'h': usage(stdout); return 0;
		case ':': return die_usage("option %s needs an argument", argv[optind - 1]);
		default: return die_usage("unknown option %s", argv[optind - 1]);
		}
	}
	if (optind >= argc)
		return die_usage("missing command");

	scenario_defaults(&scn);
	if (scenario && scenario_load(&scn, scenario, err, sizeof(err))) {
		fprintf(stderr, "imusim: %s\n", err);
		return 2;
	}
	uint64_t seedv;
	int busv;
	if (seed && scenario_parse_seed(seed, &seedv))
		return die_usage("--seed: not an unsigned integer: %s", seed);
	if (busarg && scenario_parse_bus(busarg, &busv))
		return die_usage("--bus: not a bus number 0..1023: %s", busarg);

	/* libimusim.so lives next to this executable */
	char self[PATH_MAX];
	ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
	if (n < 0) {
		fprintf(stderr, "imusim: /proc/self/exe: %s\n", strerror(errno));
		return 2;
	}
	self[n] = '\0';
	char *slash = strrchr(self, '/');
	*slash = '\0';
	char lib[PATH_MAX + 32];
	snprintf(lib, sizeof(lib), "%s/libimusim.so", self);
	if (access(lib, R_OK)) {
		fprintf(stderr, "imusim: %s: %s\n", lib, strerror(errno));
		return 2;
	}

	const char *old = getenv("LD_PRELOAD");
	size_t plen = strlen(lib) + (old ? strlen(old) : 0) + 2;
	char *preload = malloc(plen);
	if (!preload)
		return 2;
	snprintf(preload, plen, "%s%s%s", lib, old && *old ? " " : "", old ? old : "");
	if (setenv_or_die("LD_PRELOAD", preload))
		return 2;
	free(preload);
	if (scenario) {
		char abs[PATH_MAX];
		if (!realpath(scenario, abs)) {
			fprintf(stderr, "imusim: %s: %s\n", scenario, strerror(errno));
			return 2;
		}
		if (setenv_or_die("IMUSIM_SCENARIO", abs))
			return 2;
	} else {
		unsetenv("IMUSIM_SCENARIO");
	}
	if (seed && setenv_or_die("IMUSIM_SEED", seed))
		return 2;
	if (busarg && setenv_or_die("IMUSIM_BUS", busarg))
		return 2;
	if (truth) {
		/* absolute, because COMMAND may change directory; the library writes it at exit */
		char cwd[PATH_MAX], abs[2 * PATH_MAX + 2];
		if (truth[0] != '/' && !getcwd(cwd, sizeof(cwd))) {
			fprintf(stderr, "imusim: getcwd: %s\n", strerror(errno));
			return 2;
		}
		snprintf(abs, sizeof(abs), "%s%s%s", truth[0] == '/' ? "" : cwd,
			 truth[0] == '/' ? "" : "/", truth);
		if (setenv_or_die("IMUSIM_TRUTH", abs))
			return 2;
	} else {
		unsetenv("IMUSIM_TRUTH");
	}
	if (virtual_time ? setenv_or_die("IMUSIM_VIRTUAL_TIME", "1") : unsetenv("IMUSIM_VIRTUAL_TIME"))
		return 2;
	/* ASan insists on being first in the link order; libimusim.so is preloaded first. */
	const char *asan = getenv("ASAN_OPTIONS");
	if (!asan || !*asan) {
		setenv("ASAN_OPTIONS", "verify_asan_link_order=0", 1);
	} else if (!strstr(asan, "verify_asan_link_order")) {
		size_t alen = strlen(asan) + 32;
		char *a = malloc(alen);
		if (a) {
			snprintf(a, alen, "%s:verify_asan_link_order=0", asan);
			setenv("ASAN_OPTIONS", a, 1);
			free(a);
		}
	}

	struct sigaction sa;
	memset(&sa, 0, sizeof(sa));
	sa.sa_handler = forward;
	sigemptyset(&sa.sa_mask);
	sa.sa_flags = SA_RESTART;
	int sigs[] = { SIGINT, SIGTERM, SIGHUP, SIGQUIT };
	sigset_t block, oldmask;
	sigemptyset(&block);
	for (size_t i = 0; i < sizeof(sigs) / sizeof(sigs[0]); i++)
		sigaddset(&block, sigs[i]);
	sigprocmask(SIG_BLOCK, &block, &oldmask);

	pid_t pid = fork();
	if (pid < 0) {
		fprintf(stderr, "imusim: fork: %s\n", strerror(errno));
		return 2;
	}
	if (pid == 0) {
		sigprocmask(SIG_SETMASK, &oldmask, NULL);
		execvp(argv[optind], argv + optind);
		fprintf(stderr, "imusim: %s: %s\n", argv[optind], strerror(errno));
		_exit(127);
	}
	child_pid = pid;
	for (size_t i = 0; i < sizeof(sigs) / sizeof(sigs[0]); i++)
		sigaction(sigs[i], &sa, NULL);
	sigprocmask(SIG_SETMASK, &oldmask, NULL);

	int status;
	while (waitpid(pid, &status, 0) < 0) {
		if (errno != EINTR) {
			fprintf(stderr, "imusim: waitpid: %s\n", strerror(errno));
			return 2;
		}
	}
	/* Issue #3: the truth file is written here, after the child has exited. */
	if (WIFEXITED(status))
		return WEXITSTATUS(status);
	if (WIFSIGNALED(status))
		return 128 + WTERMSIG(status);
	return 2;
}
