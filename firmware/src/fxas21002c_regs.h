/* fxas21002c_regs.h - NXP FXAS21002C register map (Linux fxas21002c.h and NXP ISSDK
 * fxas21002.h agree on every entry). Masks are in register position; _SHIFT is the field's lsb. */
#ifndef IMULOG_FXAS21002C_REGS_H
#define IMULOG_FXAS21002C_REGS_H

/* Identity (§1.1) */
#define FXAS_WHO_AM_I_PROD 0xD7 /* production parts */
#define FXAS_WHO_AM_I_ENG  0xD6 /* engineering samples (Linux accepts them too) */

/* Data and status (§1.2, §1.3, §1.8): 0x00 STATUS aliases DR_STATUS when F_MODE = 0; X/Y/Z are
 * s16 big-endian; with WRAPTOONE = 0 a 7-byte burst from 0x00 is STATUS + X/Y/Z. */
#define FXAS_REG_STATUS     0x00
#define FXAS_REG_OUT_X_MSB  0x01
#define FXAS_REG_DR_STATUS  0x07
#define FXAS_DR_STATUS_ZYXOW_MASK 0x80
#define FXAS_DR_STATUS_ZYXDR_MASK 0x08
#define FXAS_REG_F_STATUS   0x08

/* FIFO (§1.7) */
#define FXAS_REG_F_SETUP    0x09
#define FXAS_F_SETUP_F_MODE_MASK  0xC0
#define FXAS_F_SETUP_F_MODE_SHIFT 6
#define FXAS_F_SETUP_F_WMRK_MASK  0x3F
#define FXAS_REG_F_EVENT    0x0A
#define FXAS_REG_INT_SRC_FLAG 0x0B
#define FXAS_INT_SRC_FLAG_BOOTEND_MASK 0x08

#define FXAS_REG_WHO_AM_I   0x0C

/* CTRL_REG0: bandwidth, high-pass filter, full scale (§1.5, §1.6) */
#define FXAS_REG_CTRL_REG0  0x0D
#define FXAS_CTRL_REG0_BW_MASK     0xC0
#define FXAS_CTRL_REG0_BW_SHIFT    6
#define FXAS_CTRL_REG0_SPIW_MASK   0x20
#define FXAS_CTRL_REG0_SEL_MASK    0x18
#define FXAS_CTRL_REG0_SEL_SHIFT   3
#define FXAS_CTRL_REG0_HPF_EN_MASK 0x04
#define FXAS_CTRL_REG0_FS_MASK     0x03
#define FXAS_CTRL_REG0_FS_SHIFT    0
#define FXAS_FS_2000DPS 0x0
#define FXAS_FS_1000DPS 0x1
#define FXAS_FS_500DPS  0x2
#define FXAS_FS_250DPS  0x3

/* Temperature (§1.14): s8, 1 degC/LSB */
#define FXAS_REG_TEMP       0x12

/* CTRL_REG1: reset, self-test, ODR, mode (§1.4, §1.10, §1.11) */
#define FXAS_REG_CTRL_REG1  0x13
#define FXAS_CTRL_REG1_RST_MASK    0x40
#define FXAS_CTRL_REG1_ST_MASK     0x20
#define FXAS_CTRL_REG1_DR_MASK     0x1C
#define FXAS_CTRL_REG1_DR_SHIFT    2
#define FXAS_CTRL_REG1_ACTIVE_MASK 0x02
#define FXAS_CTRL_REG1_READY_MASK  0x01

/* CTRL_REG2: interrupt enables and routing (§1.12) */
#define FXAS_REG_CTRL_REG2  0x14
#define FXAS_CTRL_REG2_INT_CFG_FIFO_MASK 0x80 /* 1 = INT1, 0 = INT2 */
#define FXAS_CTRL_REG2_INT_EN_FIFO_MASK  0x40
#define FXAS_CTRL_REG2_INT_CFG_DRDY_MASK 0x08 /* 1 = INT1, 0 = INT2 */
#define FXAS_CTRL_REG2_INT_EN_DRDY_MASK  0x04
#define FXAS_CTRL_REG2_IPOL_MASK         0x02 /* 1 = active-high */
#define FXAS_CTRL_REG2_PP_OD_MASK        0x01 /* 1 = open-drain */

/* CTRL_REG3: auto-increment wrap, EXTCTRLEN, FS_DOUBLE (§1.5, §1.8) */
#define FXAS_REG_CTRL_REG3  0x15
#define FXAS_CTRL_REG3_WRAPTOONE_MASK 0x08
#define FXAS_CTRL_REG3_EXTCTRLEN_MASK 0x04
#define FXAS_CTRL_REG3_FS_DOUBLE_MASK 0x01

#endif
