/* mma8451q_regs.h - NXP MMA8451Q register map (Linux mma8452.c, NXP ISSDK
 * mma845x.h). Masks are in register position; _SHIFT is the field's lsb. */
#ifndef IMULOG_MMA8451Q_REGS_H
#define IMULOG_MMA8451Q_REGS_H

/* Identity (§2.1) */
#define MMA_WHO_AM_I_VALUE 0x1A

/* Data and status (§2.2, §2.3, §2.8): STATUS + X/Y/Z in one 7-byte burst from 0x00 (F_READ = 0);
 * each axis is 14-bit two's complement, left-justified in 16 bits, MSB first. */
#define MMA_REG_STATUS     0x00
#define MMA_STATUS_ZYXOW_MASK 0x80
#define MMA_STATUS_ZYXDR_MASK 0x08
#define MMA_REG_OUT_X_MSB  0x01

/* FIFO (§2.7) */
#define MMA_REG_F_SETUP    0x09
#define MMA_F_SETUP_F_MODE_MASK  0xC0
#define MMA_F_SETUP_F_MODE_SHIFT 6
#define MMA_F_SETUP_F_WMRK_MASK  0x3F

#define MMA_REG_SYSMOD     0x0B
#define MMA_REG_INT_SOURCE 0x0C
#define MMA_REG_WHO_AM_I   0x0D

/* XYZ_DATA_CFG: full scale, high-pass output (§2.5) */
#define MMA_REG_XYZ_DATA_CFG 0x0E
#define MMA_XYZ_DATA_CFG_HPF_OUT_MASK 0x10
#define MMA_XYZ_DATA_CFG_FS_MASK      0x03
#define MMA_XYZ_DATA_CFG_FS_SHIFT     0
#define MMA_FS_2G 0x0
#define MMA_FS_4G 0x1
#define MMA_FS_8G 0x2

/* CTRL_REG1: ODR, low noise, fast read, mode (§2.4, §2.6, §2.8) */
#define MMA_REG_CTRL_REG1  0x2A
#define MMA_CTRL_REG1_ASLP_RATE_MASK 0xC0
#define MMA_CTRL_REG1_DR_MASK        0x38
#define MMA_CTRL_REG1_DR_SHIFT       3
#define MMA_CTRL_REG1_LNOISE_MASK    0x04
#define MMA_CTRL_REG1_F_READ_MASK    0x02
#define MMA_CTRL_REG1_ACTIVE_MASK    0x01

/* CTRL_REG2: self-test, soft reset, oversampling modes (§2.6, §2.11) */
#define MMA_REG_CTRL_REG2  0x2B
#define MMA_CTRL_REG2_ST_MASK    0x80
#define MMA_CTRL_REG2_RST_MASK   0x40
#define MMA_CTRL_REG2_SMODS_MASK 0x18
#define MMA_CTRL_REG2_SLPE_MASK  0x04
#define MMA_CTRL_REG2_MODS_MASK  0x03
#define MMA_CTRL_REG2_MODS_SHIFT 0
#define MMA_MODS_NORMAL  0x0
#define MMA_MODS_LNLP    0x1
#define MMA_MODS_HIRES   0x2
#define MMA_MODS_LP      0x3

/* Interrupts (§2.12) */
#define MMA_REG_CTRL_REG3  0x2C
#define MMA_CTRL_REG3_IPOL_MASK  0x02 /* 1 = active-high */
#define MMA_CTRL_REG3_PP_OD_MASK 0x01 /* 1 = open-drain */
#define MMA_REG_CTRL_REG4  0x2D /* enables; CTRL_REG5 routes the same bits (1 = INT1) */
#define MMA_REG_CTRL_REG5  0x2E
#define MMA_INT_FIFO_MASK  0x40
#define MMA_INT_DRDY_MASK  0x01

#endif
