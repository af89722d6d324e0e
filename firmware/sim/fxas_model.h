/*
 * fxas_model.h - register-level model of the NXP FXAS21002C gyroscope (FXAS21002C
 * datasheet Rev. 2.1; NXP ISSDK fxas21002.h; Linux fxas21002c_core.c).
 */
#ifndef IMUSIM_FXAS_MODEL_H
#define IMUSIM_FXAS_MODEL_H

#include "chip.h"
#include "fifo_core.h"
#include "scenario.h"
#include "signal.h"

#define FXAS_REG_STATUS       0x00
#define FXAS_REG_OUT_X_MSB    0x01
#define FXAS_REG_DR_STATUS    0x07
#define FXAS_REG_F_STATUS     0x08
#define FXAS_REG_F_SETUP      0x09
#define FXAS_REG_F_EVENT      0x0A
#define FXAS_REG_INT_SRC_FLAG 0x0B
#define FXAS_REG_WHO_AM_I     0x0C
#define FXAS_REG_CTRL_REG0    0x0D
#define FXAS_REG_RT_CFG       0x0E
#define FXAS_REG_RT_SRC       0x0F
#define FXAS_REG_RT_THS       0x10
#define FXAS_REG_RT_COUNT     0x11
#define FXAS_REG_TEMP         0x12
#define FXAS_REG_CTRL_REG1    0x13
#define FXAS_REG_CTRL_REG2    0x14
#define FXAS_REG_CTRL_REG3    0x15
#define FXAS_NREGS            0x16

#define FXAS_CTRL1_RST        0x40
#define FXAS_CTRL1_ST         0x20
#define FXAS_CTRL1_DR_SHIFT   2
#define FXAS_CTRL1_DR_MASK    0x1C
#define FXAS_CTRL1_ACTIVE     0x02
#define FXAS_CTRL1_READY      0x01
#define FXAS_CTRL2_INT_CFG_FIFO 0x80 /* 1 = INT1, 0 = INT2 */
#define FXAS_CTRL2_INT_EN_FIFO  0x40
#define FXAS_CTRL2_INT_CFG_DRDY 0x08
#define FXAS_CTRL2_INT_EN_DRDY  0x04
#define FXAS_CTRL2_IPOL         0x02 /* 1 = active-high */
#define FXAS_CTRL2_PP_OD        0x01 /* 1 = open-drain */
#define FXAS_CTRL3_WRAPTOONE  0x08
#define FXAS_CTRL3_EXTCTRLEN  0x04
#define FXAS_CTRL3_FS_DOUBLE  0x01
#define FXAS_INT_BOOTEND      0x08
#define FXAS_INT_SRC_FIFO     0x04
#define FXAS_INT_SRC_DRDY     0x01
#define FXAS_FIFO_DEPTH       SIM_FIFO_DEPTH

/* Self-test deflection, deg/s on every axis: +8191 LSB at +-250 dps (7.8125 mdps/LSB) as a
 * user reports (NXP Community thread 391207); a rate-equivalent force, so the same in deg/s at
 * any range. */
#define FXAS_ST_DPS           (8191 * 0.0078125)

/* Start-up time to valid data (datasheet 60 ms from standby; Linux uses 7 ms from ready). */
#define FXAS_STANDBY_TO_ACTIVE_NS 60000000ll
#define FXAS_READY_TO_ACTIVE_NS   7000000ll

enum fxas_mode { FXAS_STANDBY, FXAS_READY, FXAS_ACTIVE };

struct fxas {
	struct chip chip;          /* first member: (struct chip *) casts to struct fxas * */
	struct scn_chip cfg;
	uint64_t seed;
	uint8_t reg[FXAS_NREGS];   /* stored (writable) registers */
	enum fxas_mode mode;
	int64_t boot_end;          /* RST reads 1 until this instant */
	bool booting;
	bool bootend;              /* INT_SRC_FLAG.BOOTEND, cleared by reading INT_SRC_FLAG */
	struct sample_clock sc;
	struct sim_signal sig;     /* the true signal (signal.h) */
	uint64_t ngen;             /* samples generated in this run */
	uint8_t dr_status;
	int16_t out[3];            /* output registers (latest sample) */
	struct sim_fifo fifo;      /* F_MODE != 0; its event is F_EVENT = INT source SRC_FIFO */
	struct chip_hooks hooks;   /* run counter and fault hooks (survive resets) */
};

extern const struct chip_ops sim_fxas_ops;

/* Power-on: registers to reset values, standby. */
void sim_fxas_init(struct fxas *f, const struct scn_chip *cfg, uint64_t seed, int64_t now);
/* Current nominal ODR (Hz) and output LSB (deg/s) from the registers. */
double sim_fxas_odr_hz(const struct fxas *f);
double sim_fxas_lsb_dps(const struct fxas *f);
/* The true (unquantised) value of sample k of the current run, deg/s. */
void sim_fxas_sample_true(struct fxas *f, uint64_t k, double v[3]);

#endif
