/*
 * fifo_core.h - the FIFO and status-flag core shared by the two chip models (fxas_model.c,
 * mma_model.c): the 32-sample ring with its overflow and interrupt-source flags, the F_STATUS
 * byte, and the STATUS / DR_STATUS arrival and clearing rules.  The FXAS21002C (DR_STATUS 0x07,
 * F_STATUS 0x08) and the MMA8451Q (STATUS / F_STATUS at 0x00) have the same bit layouts and the
 * same FIFO behaviour (Linux fxas21002c.h, mma8452.c; NXP ISSDK fxas21002.h, mma845x.h;
 * docs/simulator.md "Status flags and the clearing rule", "FIFO (both chips)").
 *
 * STATUS: b7 ZYXOW, b6..4 ZOW YOW XOW, b3 ZYXDR, b2..0 ZDR YDR XDR.
 * F_STATUS: b7 F_OVF, b6 watermark flag, b5..0 F_CNT.
 *
 * Header-only (static inline): the models #include it, and so do the unit tests that #include
 * the models.  No clock, no global state; nothing here can fail.
 */
#ifndef IMUSIM_FIFO_CORE_H
#define IMUSIM_FIFO_CORE_H

#include <stdbool.h>
#include <stdint.h>
#include <string.h>

#define SIM_FIFO_DEPTH 32

/* F_SETUP.F_MODE (bits 7:6) of both chips.  Trigger mode has no trigger source in the
 * simulator, so it behaves as circular. */
enum sim_fifo_mode {
	SIM_FIFO_OFF = 0,
	SIM_FIFO_CIRCULAR = 1,
	SIM_FIFO_STOP = 2,
	SIM_FIFO_TRIGGER = 3,
};

struct sim_fifo {
	int16_t s[SIM_FIFO_DEPTH][3]; /* ring of samples, the oldest at head */
	unsigned head, count;
	bool ovf;                /* F_OVF: a sample arrived while full; cleared when one is read */
	bool event;              /* the FIFO interrupt source (FXAS F_EVENT, MMA SRC_FIFO) */
	uint64_t event_sample;   /* index of the sample that raised `event` (FXAS FE_TIME) */
};

/* ---- STATUS / DR_STATUS ---------------------------------------------------------------- */

/* STATUS after a sample arrives: every xDR and ZYXDR set; an axis whose xDR was still set
 * gets its xOW, and ZYXOW is set with any xOW. */
static inline uint8_t sim_status_arrive(uint8_t status)
{
	uint8_t st = (uint8_t)(status | ((status & 0x07) << 4) | 0x07);

	return (uint8_t)((st & 0x77) | 0x08 | ((st & 0x70) ? 0x80 : 0));
}

/* STATUS after reading axis' MSB: its xDR and xOW clear; ZYXDR and ZYXOW are the OR of the
 * per-axis bits that remain (the clearing rule in docs/simulator.md). */
static inline uint8_t sim_status_clear_axis(uint8_t status, unsigned axis)
{
	uint8_t st = (uint8_t)(status & ~((1u << axis) | (0x10u << axis)) & 0x77);

	if (st & 0x07)
		st |= 0x08;
	if (st & 0x70)
		st |= 0x80;
	return st;
}

/* ---- FIFO ring -------------------------------------------------------------------------- */

/* Empty the FIFO and clear F_OVF and the interrupt source (F_MODE = 00, a new run, reset). */
static inline void sim_fifo_flush(struct sim_fifo *f)
{
	f->head = f->count = 0;
	f->ovf = f->event = false;
}

static inline unsigned sim_fifo_count(const struct sim_fifo *f)
{
	return f->count;
}

/* The watermark flag: a non-zero watermark `wmrk` (F_SETUP bits 5:0) is reached. */
static inline bool sim_fifo_wm_flag(const struct sim_fifo *f, unsigned wmrk)
{
	return wmrk && f->count >= wmrk;
}

/* F_STATUS: F_OVF, the watermark flag and F_CNT. */
static inline uint8_t sim_fifo_status(const struct sim_fifo *f, unsigned wmrk)
{
	return (uint8_t)((f->count & 0x3F) | (f->ovf ? 0x80 : 0) |
			 (sim_fifo_wm_flag(f, wmrk) ? 0x40 : 0));
}

/* Sample k arrives.  When full, F_OVF is set and circular (and trigger) mode drops the oldest
 * sample while stop mode discards the new one.  The interrupt source is raised by the arrival
 * that finds F_OVF or the watermark flag set, and stays until sim_fifo_ack_event. */
static inline void sim_fifo_push(struct sim_fifo *f, const int16_t s[3], enum sim_fifo_mode mode,
				 unsigned wmrk, uint64_t k)
{
	bool store = true;

	if (f->count == SIM_FIFO_DEPTH) {
		f->ovf = true;
		if (mode == SIM_FIFO_STOP) {
			store = false;
		} else {
			f->head = (f->head + 1) % SIM_FIFO_DEPTH;
			f->count--;
		}
	}
	if (store) {
		memcpy(f->s[(f->head + f->count) % SIM_FIFO_DEPTH], s, 3 * sizeof(int16_t));
		f->count++;
	}
	if (!f->event && (f->ovf || sim_fifo_wm_flag(f, wmrk))) {
		f->event = true;
		f->event_sample = k;
	}
}

/* The oldest sample (what the output registers show in FIFO mode), NULL when empty. */
static inline const int16_t *sim_fifo_front(const struct sim_fifo *f)
{
	return f->count ? f->s[f->head] : NULL;
}

/* The oldest sample has been read out: drop it and clear F_OVF (no-op when empty). */
static inline void sim_fifo_pop(struct sim_fifo *f)
{
	if (!f->count)
		return;
	f->head = (f->head + 1) % SIM_FIFO_DEPTH;
	f->count--;
	f->ovf = false;
}

/* Reading F_STATUS clears the interrupt source. */
static inline void sim_fifo_ack_event(struct sim_fifo *f)
{
	f->event = false;
}

/* How many samples after the next one arrive before the one that raises the interrupt source
 * (0: the next one does, or it is raised already): the watermark or the overflow, whichever
 * comes first. */
static inline uint64_t sim_fifo_samples_before_event(const struct sim_fifo *f, unsigned wmrk)
{
	if (f->ovf || sim_fifo_wm_flag(f, wmrk))
		return 0;
	uint64_t to_ovf = SIM_FIFO_DEPTH - f->count;
	uint64_t to_wm = wmrk > f->count ? wmrk - f->count - 1 : 0;
	return wmrk && to_wm < to_ovf ? to_wm : to_ovf;
}

#endif
