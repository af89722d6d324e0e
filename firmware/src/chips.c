/* chips.c - the driver table and the shared bring-up (see chips.h). */
#include "chips.h"

static int fxas_drv_probe(void *st, const struct xport *xp, const struct chip_config *c)
{
	const struct fxas_config fc = { .addr = c->addr, .range_dps = c->range, .odr_hz = c->odr_hz,
					.acq = c->acq };

	return fxas_probe(st, xp, &fc);
}

static int fxas_drv_reset(void *st)
{
	return fxas_reset(st);
}

static int fxas_drv_configure(void *st)
{
	return fxas_configure(st);
}

static int fxas_drv_standby(void *st)
{
	return fxas_standby(st);
}

static void fxas_drv_info(const void *st, struct sensor_info *info)
{
	fxas_get_info(st, info);
}

static const struct chip_fault *fxas_drv_fault(const void *st)
{
	return &((const struct fxas_state *)st)->fault;
}

static const char *fxas_drv_warning(const void *st)
{
	return ((const struct fxas_state *)st)->engineering_sample ? "engineering sample" : NULL;
}

static unsigned int fxas_drv_settle(const void *st)
{
	return ((const struct fxas_state *)st)->settle_samples;
}

const struct chip_driver chip_driver_fxas21002c = {
	.name = "FXAS21002C",
	.kind = SENSOR_KIND_GYRO,
	.probe = fxas_drv_probe,
	.reset = fxas_drv_reset,
	.configure = fxas_drv_configure,
	.standby = fxas_drv_standby,
	.get_info = fxas_drv_info,
	.fault = fxas_drv_fault,
	.probe_warning = fxas_drv_warning,
	.settle_samples = fxas_drv_settle,
	.ops = &fxas_sensor_ops,
};

static int mma_drv_probe(void *st, const struct xport *xp, const struct chip_config *c)
{
	const struct mma_config mc = { .addr = c->addr, .range_g = c->range, .odr_hz = c->odr_hz,
				       .acq = c->acq };

	return mma_probe(st, xp, &mc);
}

static int mma_drv_reset(void *st)
{
	return mma_reset(st);
}

static int mma_drv_configure(void *st)
{
	return mma_configure(st);
}

static int mma_drv_standby(void *st)
{
	return mma_standby(st);
}

static void mma_drv_info(const void *st, struct sensor_info *info)
{
	mma_get_info(st, info);
}

static const struct chip_fault *mma_drv_fault(const void *st)
{
	return &((const struct mma_state *)st)->fault;
}

static const char *mma_drv_warning(const void *st)
{
	(void)st;
	return NULL;
}

static unsigned int mma_drv_settle(const void *st)
{
	return ((const struct mma_state *)st)->settle_samples;
}

const struct chip_driver chip_driver_mma8451q = {
	.name = "MMA8451Q",
	.kind = SENSOR_KIND_ACCEL,
	.probe = mma_drv_probe,
	.reset = mma_drv_reset,
	.configure = mma_drv_configure,
	.standby = mma_drv_standby,
	.get_info = mma_drv_info,
	.fault = mma_drv_fault,
	.probe_warning = mma_drv_warning,
	.settle_samples = mma_drv_settle,
	.ops = &mma_sensor_ops,
};

int chip_bring_up(struct chip *c, const struct xport *xp, const char **step)
{
	void *st = chip_state(c);
	int err;

	*step = "probe";
	err = c->drv->probe(st, xp, &c->cfg);
	if (err < 0)
		return err;
	*step = "soft reset";
	err = c->drv->reset(st);
	if (err < 0)
		return err;
	*step = "configuration";
	return c->drv->configure(st);
}

void chip_get_info(const struct chip *c, struct sensor_info *info)
{
	c->drv->get_info(&c->st, info);
}

int chip_standby(struct chip *c)
{
	return c->drv->standby(chip_state(c));
}
