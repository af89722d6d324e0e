/*
 * mma_model.h - register-level model of the NXP MMA8451Q accelerometer (MMA8451Q
 * datasheet Rev. 10.3; NXP ISSDK mma845x.h; Linux mma8452.c).
 */
#ifndef IMUSIM_MMA_MODEL_H
#define IMUSIM_MMA_MODEL_H

#include "chip.h"
#include "fifo_core.h"
#include "scenario.h"
#include "signal.h"

#define MMA_REG_STATUS        0x00
#define MMA_REG_OUT_X_MSB     0x01
#define MMA_REG_F_SETUP       0x09
#define MMA_REG_TRIG_CFG      0x0A
#define MMA_REG_SYSMOD        0x0B
#define MMA_REG_INT_SOURCE    0x0C
#define MMA_REG_WHO_AM_I      0x0D
#define MMA_REG_XYZ_DATA_CFG  0x0E
#define MMA_REG_HP_FILTER     0x0F
#define MMA_REG_PL_STATUS     0x10
#define MMA_REG_PL_CFG        0x11
#define MMA_REG_PL_BF_ZCOMP   0x13
#define MMA_REG_PL_THS        0x14
#define MMA_REG_FF_MT_SRC     0x16
#define MMA_REG_TRANSIENT_SRC 0x1E
#define MMA_REG_PULSE_SRC     0x22
#define MMA_REG_CTRL_REG1     0x2A
#define MMA_REG_CTRL_REG2     0x2B
#define MMA_REG_CTRL_REG3     0x2C
#define MMA_REG_CTRL_REG4     0x2D
#define MMA_REG_CTRL_REG5     0x2E
#define MMA_REG_OFF_X         0x2F
#define MMA_REG_OFF_Z         0x31
#define MMA_NREGS             0x32

#define MMA_CTRL1_DR_SHIFT    3
#define MMA_CTRL1_DR_MASK     0x38
#define MMA_CTRL1_LNOISE      0x04
#define MMA_CTRL1_F_READ      0x02
#define MMA_CTRL1_ACTIVE      0x01
#define MMA_CTRL2_ST          0x80
#define MMA_CTRL2_RST         0x40
#define MMA_CTRL2_MODS_MASK   0x03
#define MMA_CTRL3_IPOL        0x02 /* 1 = active-high */
#define MMA_CTRL3_PP_OD       0x01 /* 1 = open-drain */
#define MMA_INT_FIFO          0x40 /* CTRL_REG4 enable / CTRL_REG5 route (1 = INT1) / INT_SOURCE */
#define MMA_INT_DRDY          0x01
#define MMA_FIFO_DEPTH        SIM_FIFO_DEPTH

/* Self-test deflection, g: X +181 and Y +255 LSB at +-4 g (NXP support), Z +2031 LSB at +-4 g
 * (the measured off/on pairs in the NXP Community thread "In 2g mode, what is the offset values
 * added...", which give ~0.99 g at every range; the "typical +1680" figure is unverified).
 * A force, so constant in g: x2 LSB at +-2 g, x1/2 at +-8 g. */
#define MMA_ST_X_G            (181.0 / 2048.0)
#define MMA_ST_Y_G            (255.0 / 2048.0)
#define MMA_ST_Z_G            (2031.0 / 2048.0)

/* Noise density of normal (non-LNOISE) mode relative to LNOISE (126 vs 99 ug/sqrt(Hz),
 * MMA8451Q datasheet Rev. 10.3, unverified). */
#define MMA_NO_LNOISE_FACTOR  (126.0 / 99.0)

struct mma {
	struct chip chip;          /* first member */
	struct scn_chip cfg;
	uint64_t seed;
	uint8_t reg[MMA_NREGS];
	bool active;
	int64_t nack_end;          /* address NACKed until this instant (soft reset) */
	struct sample_clock sc;
	struct sim_signal sig;     /* the true signal (signal.h) */
	uint64_t ngen;
	uint8_t status;
	int16_t out[3];            /* left-justified 14-bit values as they appear in registers */
	struct sim_fifo fifo;      /* F_MODE != 0; its event is INT_SOURCE.SRC_FIFO */
	struct chip_hooks hooks;   /* run counter and fault hooks (survive resets) */
};

extern const struct chip_ops sim_mma_ops;

void sim_mma_init(struct mma *m, const struct scn_chip *cfg, uint64_t seed, int64_t now);
double sim_mma_odr_hz(const struct mma *m);
/* g per count of the 14-bit value. */
double sim_mma_lsb_g(const struct mma *m);
/* Noise density multiplier for the current MODS/LNOISE/ODR (1.0 for high-res + LNOISE). */
double sim_mma_noise_factor(const struct mma *m);
void sim_mma_sample_true(struct mma *m, uint64_t k, double v[3]);

#endif
