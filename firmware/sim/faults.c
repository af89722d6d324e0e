/*
 * faults.c - the fault scheduler (see faults.h and docs/simulator.md "Faults").
 */
#include "faults.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "noise.h"
#include "truth.h"

static const char *const type_names[SCN_FAULT_NTYPES] = {
	"nack", "timeout", "lockup", "slow", "reset", "unplug", "who_am_i", "stuck", "stall"
};

const char *sim_fault_type_name(int type)
{
	return type >= 0 && type < SCN_FAULT_NTYPES ? type_names[type] : "?";
}

const char *sim_fault_target_name(int target)
{
	switch (target) {
	case SCN_TARGET_GYRO: return "gyro";
	case SCN_TARGET_ACCEL: return "accel";
	case SCN_TARGET_BUS: return "bus";
	default: return "host";
	}
}

static int64_t s_to_ns(double s)
{
	return (int64_t)llround(s * 1e9);
}

static bool is_transfer_fault(int type)
{
	return type == SCN_FAULT_NACK || type == SCN_FAULT_TIMEOUT || type == SCN_FAULT_LOCKUP ||
	       type == SCN_FAULT_SLOW;
}

static void recompute_next(struct sim_faults *f)
{
	f->next_event = FAULTS_NEVER;
	f->next_stall = FAULTS_NEVER;
	for (unsigned i = 0; i < f->n; i++) {
		const struct fault_state *st = &f->st[i];
		if (f->cfg[i].type == SCN_FAULT_STALL) {
			if (!st->started && st->t_start < f->next_stall)
				f->next_stall = st->t_start;
			continue;
		}
		if (!st->started && st->t_start < f->next_event)
			f->next_event = st->t_start;
		else if (st->started && !st->ended && st->t_end < f->next_event)
			f->next_event = st->t_end;
	}
}

void sim_faults_init(struct sim_faults *f, const struct scenario *s, int64_t origin,
		     struct chip *gyro, struct chip *accel)
{
	memset(f, 0, sizeof(*f));
	f->cfg = s->faults;
	f->n = s->nfaults;
	f->seed = s->seed;
	f->chips[SCN_TARGET_GYRO] = gyro;
	f->chips[SCN_TARGET_ACCEL] = accel;
	f->adapter_timeout_ns = FAULTS_DEFAULT_ADAPTER_TIMEOUT_NS;
	for (unsigned i = 0; i < f->n; i++) {
		const struct scn_fault *c = &f->cfg[i];
		struct fault_state *st = &f->st[i];
		st->t_start = origin + s_to_ns(c->at_s);
		if (c->type == SCN_FAULT_RESET)
			st->t_end = st->t_start;
		else if (c->duration_s < 0)
			st->t_end = FAULTS_NEVER;
		else
			st->t_end = st->t_start + s_to_ns(c->duration_s);
	}
	recompute_next(f);
}

static struct chip *target_chip(struct sim_faults *f, const struct scn_fault *c)
{
	return c->target <= SCN_TARGET_ACCEL ? f->chips[c->target] : NULL;
}

/* Chip-state action at the start (begin = true) or end of fault i, at instant t. */
static void act(struct sim_faults *f, unsigned i, bool begin, int64_t t)
{
	const struct scn_fault *c = &f->cfg[i];
	struct chip *ch = target_chip(f, c);

	if (!ch)
		return; /* chip not present: nothing to act on */
	switch (c->type) {
	case SCN_FAULT_RESET:
		if (begin)
			ch->ops->reset(ch, t);
		break;
	case SCN_FAULT_UNPLUG:
		/* Power is lost at the unplug and back at the replug: reset state both times. */
		f->unplugged[c->target] = begin;
		ch->ops->reset(ch, t);
		break;
	case SCN_FAULT_WHO_AM_I:
		if (ch->ops->set_who_am_i)
			ch->ops->set_who_am_i(ch, begin ? c->who_am_i : -1);
		break;
	case SCN_FAULT_STUCK:
		if (ch->ops->set_stuck)
			ch->ops->set_stuck(ch, begin);
		break;
	default:
		break;
	}
}

void sim_faults_apply(struct sim_faults *f, int64_t now)
{
	if (now < f->next_event)
		return;
	/* Starts and ends in time order, so a fault that both starts and ends before now leaves
	 * the chip as it was after its end, and overlapping faults compose in order. */
	for (;;) {
		unsigned best = f->n;
		bool begin = false;
		int64_t tb = FAULTS_NEVER;
		for (unsigned i = 0; i < f->n; i++) {
			const struct fault_state *st = &f->st[i];
			if (f->cfg[i].type == SCN_FAULT_STALL)
				continue;
			if (!st->started && st->t_start <= now && st->t_start < tb) {
				best = i, begin = true, tb = st->t_start;
			} else if (st->started && !st->ended && st->t_end <= now && st->t_end < tb) {
				best = i, begin = false, tb = st->t_end;
			}
		}
		if (best == f->n)
			break;
		struct fault_state *st = &f->st[best];
		if (begin) {
			st->started = true;
			act(f, best, true, tb);
			if (f->cfg[best].type == SCN_FAULT_RESET)
				st->ended = true;
		} else {
			st->ended = true;
			act(f, best, false, tb);
		}
	}
	recompute_next(f);
}

static bool active(const struct fault_state *st, int64_t now)
{
	return st->started && !st->ended && now >= st->t_start && now < st->t_end;
}

static bool hits_target(const struct scn_fault *c, const struct chip *ch)
{
	return c->target == SCN_TARGET_BUS || (ch && ch->id == (unsigned)c->target);
}

/* Uniform [0, 1) draw for transfer number k of fault i. */
static double draw(const struct sim_faults *f, unsigned i, uint64_t k)
{
	uint64_t h = sim_noise_mix64(f->seed ^ 0xFA0171ull);
	h = sim_noise_mix64(h ^ i);
	h = sim_noise_mix64(h ^ k);
	return (double)(h >> 11) * 0x1.0p-53;
}

int sim_faults_transfer(struct sim_faults *f, struct chip *c, int64_t now, int64_t *extra_ns)
{
	int rc = 0;

	*extra_ns = 0;
	if (!f->n)
		return 0;
	sim_faults_apply(f, now);
	if (c && c->id <= SCN_TARGET_ACCEL && f->unplugged[c->id]) {
		for (unsigned i = 0; i < f->n; i++)
			if (f->cfg[i].type == SCN_FAULT_UNPLUG && active(&f->st[i], now) &&
			    hits_target(&f->cfg[i], c)) {
				f->st[i].transfers++;
				f->st[i].hits++;
			}
		rc = -ENXIO; /* no device answers the address */
	}
	for (unsigned i = 0; i < f->n; i++) {
		const struct scn_fault *cf = &f->cfg[i];
		struct fault_state *st = &f->st[i];
		if (!is_transfer_fault(cf->type) || !active(st, now) || !hits_target(cf, c))
			continue;
		st->transfers++;
		int64_t timeout = cf->timeout_ms > 0 ? (int64_t)llround(cf->timeout_ms * 1e6)
						     : f->adapter_timeout_ns;
		switch (cf->type) {
		case SCN_FAULT_LOCKUP:
			/* SDA held low: the transfer waits until the adapter gives up or the bus is
			 * released, whichever comes first, and fails either way. */
			if (rc)
				break;
			st->hits++;
			*extra_ns += timeout < st->t_end - now ? timeout : st->t_end - now;
			rc = -cf->err;
			break;
		case SCN_FAULT_TIMEOUT:
			if (rc)
				break;
			st->hits++;
			*extra_ns += timeout;
			rc = -ETIMEDOUT;
			break;
		case SCN_FAULT_NACK:
			if (rc)
				break;
			if (cf->rate >= 1.0 || draw(f, i, st->transfers) < cf->rate) {
				st->hits++;
				rc = -EREMOTEIO;
			}
			break;
		default: /* SCN_FAULT_SLOW */
			st->hits++;
			*extra_ns += (int64_t)llround(cf->delay_ms * 1e6);
			break;
		}
	}
	return rc;
}

int64_t sim_faults_stall_due(struct sim_faults *f, int64_t now)
{
	int64_t len = 0;

	if (now < f->next_stall)
		return 0;
	for (unsigned i = 0; i < f->n; i++) {
		struct fault_state *st = &f->st[i];
		if (f->cfg[i].type != SCN_FAULT_STALL || st->started || st->t_start > now)
			continue;
		/* The stall is taken now (the first call after `at`): it lasts from now. */
		int64_t d = st->t_end - st->t_start;
		st->started = st->ended = true;
		st->t_start = now + len;
		st->t_end = st->t_start + d;
		st->hits = 1;
		len += d;
	}
	recompute_next(f);
	return len;
}

void sim_faults_finish(struct sim_faults *f, int64_t now)
{
	char detail[128];

	sim_faults_apply(f, now);
	for (unsigned i = 0; i < f->n; i++) {
		const struct scn_fault *c = &f->cfg[i];
		const struct fault_state *st = &f->st[i];
		int64_t end = st->ended ? st->t_end : now;
		if (!st->started)
			continue;
		switch (c->type) {
		case SCN_FAULT_NACK:
			snprintf(detail, sizeof(detail), "rate=%g transfers=%llu nacked=%llu", c->rate,
				 (unsigned long long)st->transfers, (unsigned long long)st->hits);
			break;
		case SCN_FAULT_TIMEOUT:
		case SCN_FAULT_LOCKUP:
			snprintf(detail, sizeof(detail), "errno=%s transfers=%llu",
				 c->type == SCN_FAULT_LOCKUP && c->err == EIO ? "EIO" : "ETIMEDOUT",
				 (unsigned long long)st->hits);
			break;
		case SCN_FAULT_SLOW:
			snprintf(detail, sizeof(detail), "delay_ms=%g transfers=%llu", c->delay_ms,
				 (unsigned long long)st->hits);
			break;
		case SCN_FAULT_UNPLUG:
			snprintf(detail, sizeof(detail), "ENXIO transfers=%llu%s",
				 (unsigned long long)st->hits, st->ended ? "" : " (not replugged)");
			break;
		case SCN_FAULT_WHO_AM_I:
			snprintf(detail, sizeof(detail), "value=0x%02X", c->who_am_i);
			break;
		case SCN_FAULT_STALL:
			snprintf(detail, sizeof(detail), "stall_ms=%.3f",
				 (double)(st->t_end - st->t_start) * 1e-6);
			break;
		default:
			detail[0] = '\0';
			break;
		}
		sim_truth_fault(sim_fault_target_name(c->target), type_names[c->type], st->t_start,
				end, detail);
	}
}
