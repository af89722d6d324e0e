/* fake_i2c.h - in-process register-array transport for driver unit tests (header-only; include
 * from one test file). Each fake chip is 256 registers at one 7-bit address, with an
 * auto-incrementing burst read, a write log, scripted failures and a soft-reset model. */
#ifndef IMULOG_TEST_FAKE_I2C_H
#define IMULOG_TEST_FAKE_I2C_H

#include <errno.h>
#include <stdint.h>
#include <string.h>

#include "transport.h"

#define FAKE_MAX_CHIPS 2
#define FAKE_LOG_MAX 64

struct fake_chip {
	uint8_t addr;
	uint8_t regs[256];
	/* Soft reset model: a write of rst_mask to rst_reg NACKs (if nack_reset_write), then the
	 * next reset_nack_reads transfers fail with -EREMOTEIO, then rst_mask reads set for
	 * reset_busy_reads reads of rst_reg, then clears. */
	uint8_t rst_reg, rst_mask;
	int nack_reset_write;
	int reset_nack_reads, reset_busy_reads;
	int nack_left, busy_left;
	/* Registers that ignore writes (to test read-back verification). */
	uint8_t stuck_reg;
	int stuck;
};

struct fake_bus {
	struct fake_chip chips[FAKE_MAX_CHIPS];
	int n_chips;
	int fail_next;       /* fail this many transfers ... */
	int fail_err;        /* ... with this negative errno */
	uint64_t delay_us;   /* total delay requested */
	int reads, writes;
	uint8_t log[FAKE_LOG_MAX][3]; /* (addr, reg, val) of every successful write */
	int n_log;
};

static inline struct fake_chip *fake_find(struct fake_bus *b, uint8_t addr)
{
	for (int i = 0; i < b->n_chips; i++)
		if (b->chips[i].addr == addr)
			return &b->chips[i];
	return NULL;
}

static inline int fake_read_regs(void *ctx, uint8_t addr, uint8_t reg, uint8_t *buf, size_t len)
{
	struct fake_bus *b = ctx;
	struct fake_chip *c = fake_find(b, addr);

	b->reads++;
	if (b->fail_next > 0) {
		b->fail_next--;
		return b->fail_err;
	}
	if (!c)
		return -ENXIO;
	if (c->nack_left > 0) {
		c->nack_left--;
		return -EREMOTEIO;
	}
	for (size_t i = 0; i < len; i++)
		buf[i] = c->regs[(uint8_t)(reg + i)];
	if (reg <= c->rst_reg && c->rst_reg < reg + len && c->busy_left > 0) {
		if (--c->busy_left == 0)
			c->regs[c->rst_reg] &= (uint8_t)~c->rst_mask;
	}
	return 0;
}

static inline int fake_write_reg(void *ctx, uint8_t addr, uint8_t reg, uint8_t val)
{
	struct fake_bus *b = ctx;
	struct fake_chip *c = fake_find(b, addr);

	b->writes++;
	if (b->fail_next > 0) {
		b->fail_next--;
		return b->fail_err;
	}
	if (!c)
		return -ENXIO;
	if (c->nack_left > 0) {
		c->nack_left--;
		return -EREMOTEIO;
	}
	if (c->rst_mask && reg == c->rst_reg && (val & c->rst_mask)) {
		c->regs[reg] = val;
		c->nack_left = c->reset_nack_reads;
		c->busy_left = c->reset_busy_reads;
		if (c->busy_left == 0)
			c->regs[reg] &= (uint8_t)~c->rst_mask;
		if (c->nack_reset_write)
			return -EREMOTEIO;
		return 0;
	}
	if (!(c->stuck && reg == c->stuck_reg))
		c->regs[reg] = val;
	if (b->n_log < FAKE_LOG_MAX) {
		b->log[b->n_log][0] = addr;
		b->log[b->n_log][1] = reg;
		b->log[b->n_log][2] = val;
		b->n_log++;
	}
	return 0;
}

static inline void fake_delay_us(void *ctx, unsigned int us)
{
	((struct fake_bus *)ctx)->delay_us += us;
}

static const struct xport_ops fake_ops = {
	.read_regs = fake_read_regs,
	.write_reg = fake_write_reg,
	.delay_us = fake_delay_us,
};

static inline struct fake_chip *fake_add_chip(struct fake_bus *b, uint8_t addr)
{
	struct fake_chip *c = &b->chips[b->n_chips++];

	memset(c, 0, sizeof(*c));
	c->addr = addr;
	return c;
}

static inline struct xport fake_xport(struct fake_bus *b)
{
	return (struct xport){ .ops = &fake_ops, .ctx = b };
}

/* Last value written to reg of addr, or -1. */
static inline int fake_last_write(const struct fake_bus *b, uint8_t addr, uint8_t reg)
{
	for (int i = b->n_log - 1; i >= 0; i--)
		if (b->log[i][0] == addr && b->log[i][1] == reg)
			return b->log[i][2];
	return -1;
}

#endif
