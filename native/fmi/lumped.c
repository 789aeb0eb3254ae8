/* The lumped units (heart, Windkessel, venous return) over the core's lumped models. */
#include "instance.h"

static hemo_status lumped_missing(hemo_instance *inst)
{
    return inst_error(inst, "this binary has no %s unit yet", inst->ops->kind);
}
static void lumped_release(hemo_instance *inst) { (void)inst; }
static hemo_status lumped_start(hemo_instance *inst) { (void)inst; return ST_OK; }
static hemo_status lumped_step(hemo_instance *inst, double t, double h) { (void)t; (void)h; return lumped_missing(inst); }
static int64_t lumped_size(hemo_instance *inst) { (void)inst; return 0; }
static void lumped_get(hemo_instance *inst, double *out) { (void)inst; (void)out; }
static hemo_status lumped_set(hemo_instance *inst, const double *in) { (void)inst; (void)in; return ST_OK; }
const unit_ops heart_ops = {"heart", lumped_missing, lumped_release, lumped_start, NULL, NULL, lumped_step, lumped_size, lumped_get, lumped_set};
const unit_ops windkessel_ops = {"windkessel", lumped_missing, lumped_release, lumped_start, NULL, NULL, lumped_step, lumped_size, lumped_get, lumped_set};
const unit_ops venous_return_ops = {"venous_return", lumped_missing, lumped_release, lumped_start, NULL, NULL, lumped_step, lumped_size, lumped_get, lumped_set};
