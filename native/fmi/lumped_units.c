/* The lumped units over the core's lumped models (native/core/hemo_lumped.h): the left
 * heart, the 3-element Windkessel and the venous return, with the FMU semantics of
 * hemo_fmu.fmu.slaves (HeartAdapter, WindkesselAdapter) and venous_return_slave.
 *
 * The unit file holds the model's parameters as built ("params"), the sub-step bound of
 * one step ("controls": max_substeps, 0 = none) and the variable table; a variable's target
 * says what it is: "param" (index: the HEMO_*_P_* index), an input ("heart.P_la", ...), an
 * output read from the state ("state", index HEMO_*_S_*), from the outputs ("out", index
 * HEMO_*_OUT_*) or a parameter's value ("param_out"). */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../core/hemo_lumped.h"
#include "instance.h"

enum { KIND_HEART, KIND_WINDKESSEL, KIND_VENOUS_RETURN };
enum { L_NONE, L_PARAM, L_INPUT, L_STATE, L_OUT, L_PARAM_OUT, L_OPEN };
/* the inputs (their index in lu_unit.inputs) */
enum { IN_P_LA, IN_Q_AO, IN_P_AO, IN_Q_WK, IN_P_OUT, IN_Q_MV, IN_Q_IN /* + inlet */ };

typedef struct lu_unit {
    int kind;
    int n_params, n_state, n_out;
    double *params, *state, *out, *inflows;
    const double *built; /* the unit file's params */
    double seconds_per_substep, max_step_seconds; /* the cost bound of a step ("cost") */
    int64_t max_substeps, n_inlets;
    int *what, *which; /* per variable: L_*, and its index */
} lu_unit;

static lu_unit *lu_of(hemo_instance *inst) { return inst->unit; }

static hemo_status lu_create(hemo_instance *inst, int kind, int n_params, int n_state,
                                 int n_out)
{
    lu_unit *u = calloc(1, sizeof *u);
    if (!u) return inst_error(inst, "out of memory");
    inst->unit = u;
    u->kind = kind;
    u->n_params = n_params;
    u->n_state = n_state;
    u->n_out = n_out;
    const uf_section *p = inst_section(inst, "params", UF_F64, n_params),
                     *c = inst_section(inst, "controls", UF_I64, 2);
    const uf_section *cost = inst_section(inst, "cost", UF_F64, 2);
    if (!p || !c || !cost) return ST_ERROR;
    u->seconds_per_substep = ((const double *)cost->data)[0];
    u->max_step_seconds = ((const double *)cost->data)[1];
    u->built = p->data;
    u->max_substeps = ((const int64_t *)c->data)[0];
    u->n_inlets = ((const int64_t *)c->data)[1];
    if (u->n_inlets < 0 || u->n_inlets > 1000 || u->max_substeps < 0)
        return inst_error(inst, "unit file: bad controls. Fix: rebuild the FMU");
    u->params = malloc((size_t)n_params * sizeof(double));
    u->state = malloc((size_t)n_state * sizeof(double));
    u->out = malloc((size_t)n_out * sizeof(double));
    u->inflows = calloc((size_t)(u->n_inlets + 1), sizeof(double));
    u->what = calloc((size_t)(inst->n_vars + 1), sizeof(int));
    u->which = calloc((size_t)(inst->n_vars + 1), sizeof(int));
    if (!u->params || !u->state || !u->out || !u->inflows || !u->what || !u->which)
        return inst_error(inst, "out of memory");
    static const char *const INPUTS[] = {"heart.P_la", "heart.Q_ao", "heart.P_ao", "wk.Q",
                                         "wk.P_out", "vr.Q_mv", "vr.Q_in"};
    for (int64_t k = 0; k < inst->n_vars; k++) {
        const char *t = inst->vtargets[k];
        int64_t i = inst->vindex[k];
        int limit = 0;
        if (strcmp(t, "param") == 0) { u->what[k] = L_PARAM; limit = n_params; }
        else if (strcmp(t, "param_out") == 0) { u->what[k] = L_PARAM_OUT; limit = n_params; }
        else if (strcmp(t, "state") == 0) { u->what[k] = L_STATE; limit = n_state; }
        else if (strcmp(t, "out") == 0) { u->what[k] = L_OUT; limit = n_out; }
        else if (strcmp(t, "open") == 0) { u->what[k] = L_OPEN; limit = 1; i = 0; }
        else if (strcmp(t, "time") == 0) { u->what[k] = L_NONE; limit = 1; i = 0; }
        else {
            for (int j = 0; j < (int)(sizeof INPUTS / sizeof *INPUTS); j++)
                if (strcmp(t, INPUTS[j]) == 0) {
                    u->what[k] = L_INPUT;
                    /* the venous return's inlets: index 0 .. n_inlets - 1 */
                    limit = j == IN_Q_IN ? IN_Q_IN + (int)u->n_inlets : j + 1;
                    i = j == IN_Q_IN ? IN_Q_IN + i : j;
                }
        }
        if (!limit || i < 0 || i >= limit)
            return inst_error(inst, "unit file: variable '%s' has the unknown target '%s' or "
                                    "index %lld. Fix: rebuild the FMU with hemo-fmu build",
                              inst->vnames[k], t, (long long)inst->vindex[k]);
        u->which[k] = (int)i;
    }
    return ST_OK;
}

static void lu_release(hemo_instance *inst)
{
    lu_unit *u = lu_of(inst);
    if (!u) return;
    free(u->params);
    free(u->state);
    free(u->out);
    free(u->inflows);
    free(u->what);
    free(u->which);
    free(u);
    inst->unit = NULL;
}

/* the parameters: as built, then as set */
static void current_params(hemo_instance *inst, lu_unit *u)
{
    memcpy(u->params, u->built, (size_t)u->n_params * sizeof(double));
    for (int64_t k = 0; k < inst->n_vars; k++)
        if (u->what[k] == L_PARAM) u->params[u->which[k]] = inst->values[k];
}

static double input(hemo_instance *inst, lu_unit *u, int which)
{
    for (int64_t k = 0; k < inst->n_vars; k++)
        if (u->what[k] == L_INPUT && u->which[k] == which) return inst->values[k];
    return 0.0;
}

/* the outputs from the state, the parameters and the inputs now (the heart's valve and the
 * Windkessel's inlet pressure follow their inputs at once) */
static void lu_outputs(hemo_instance *inst, lu_unit *u)
{
    if (u->kind == KIND_HEART)
        hemo_heart_outputs(u->params, u->state, input(inst, u, IN_P_AO), u->out);
    else if (u->kind == KIND_WINDKESSEL)
        hemo_windkessel_outputs(u->params, u->state, input(inst, u, IN_Q_WK),
                                input(inst, u, IN_P_OUT), u->out);
    else
        hemo_venous_return_outputs(u->params, u->state, u->out);
    for (int64_t k = 0; k < inst->n_vars; k++) {
        int i = u->which[k];
        switch (u->what[k]) {
        case L_STATE: inst->values[k] = u->state[i]; break;
        case L_OUT: inst->values[k] = u->out[i]; break;
        case L_PARAM_OUT: inst->values[k] = u->params[i]; break;
        case L_OPEN: inst->values[k] = u->out[HEMO_HEART_OUT_OPEN] != 0.0; break;
        default: break;
        }
    }
}

static hemo_status lu_failure(hemo_instance *inst, int status, const char *msg, double t,
                                  double h)
{
    if (status == HEMO_LUMPED_TOO_MANY_SUBSTEPS) {
        inst_error(inst, "%sDoStep refused: %s instance '%s': step t = %.9g s: %s. Fix: take "
                         "shorter communication steps; nothing was changed", inst->api,
                   inst->model_identifier, inst->name, t, msg);
        return ST_REFUSED;
    }
    if (status == HEMO_LUMPED_STEP_TOO_LONG) {
        inst_log(inst, ST_DISCARD, "logStatusDiscard",
                 "%sDoStep discarded: %s instance '%s': step t = %.9g s, h = %g s: %s (the "
                 "state is unchanged: restore a state and retry with a shorter step)",
                 inst->api, inst->model_identifier, inst->name, t, h, msg);
        return ST_DISCARD;
    }
    if (h >= 0)
        inst_error(inst, "%sDoStep failed: %s instance '%s': step t = %.9g s, h = %g s: %s",
                   inst->api, inst->model_identifier, inst->name, t, h, msg);
    else
        inst_error(inst, "%sExitInitializationMode failed: %s instance '%s': %s", inst->api,
                   inst->model_identifier, inst->name, msg);
    return ST_ERROR;
}

static hemo_status lu_start(hemo_instance *inst)
{
    lu_unit *u = lu_of(inst);
    char msg[HEMO_LUMPED_MSG_LEN];
    current_params(inst, u);
    int s;
    if (u->kind == KIND_HEART) s = hemo_heart_init(u->params, u->state, msg, sizeof msg);
    else if (u->kind == KIND_WINDKESSEL) s = hemo_windkessel_init(u->params, u->state, msg, sizeof msg);
    else s = hemo_venous_return_init(u->params, u->state, msg, sizeof msg);
    if (s != HEMO_LUMPED_OK) return lu_failure(inst, s, msg, inst->start_time, -1.0);
    u->state[0] = inst->start_time; /* every model's state starts with its time */
    lu_outputs(inst, u);
    return ST_OK;
}

static hemo_status lu_step(hemo_instance *inst, double t, double h)
{
    lu_unit *u = lu_of(inst);
    char msg[HEMO_LUMPED_MSG_LEN];
    current_params(inst, u);
    if (u->seconds_per_substep > 0.0 && h > 0.0) { /* hemo_fmu.cost.lumped_step_problem */
        int dt_max = u->kind == KIND_HEART ? HEMO_HEART_P_DT_MAX : HEMO_VR_P_DT_MAX;
        double n = u->params[dt_max] > 0.0 ? h / u->params[dt_max] : INFINITY;
        char what[120];
        snprintf(what, sizeof what, "%.3g sub-steps of dt_max = %.3g s", n, u->params[dt_max]);
        hemo_status s = inst_step_cost(inst, t, h, n * u->seconds_per_substep,
                                       u->max_step_seconds, what);
        if (s != ST_OK) return s;
    }
    int s;
    if (u->kind == KIND_HEART) {
        s = hemo_heart_check(u->params, msg, sizeof msg);
        if (s == HEMO_LUMPED_OK)
            s = hemo_heart_step(u->params, u->state, input(inst, u, IN_P_LA),
                                input(inst, u, IN_Q_AO), h, u->max_substeps, msg, sizeof msg);
    } else if (u->kind == KIND_WINDKESSEL) {
        s = hemo_windkessel_check(u->params, msg, sizeof msg);
        if (s == HEMO_LUMPED_OK)
            s = hemo_windkessel_step(u->params, u->state, input(inst, u, IN_Q_WK),
                                     input(inst, u, IN_P_OUT), h, msg, sizeof msg);
    } else {
        for (int64_t i = 0; i < u->n_inlets; i++) u->inflows[i] = input(inst, u, IN_Q_IN + (int)i);
        s = hemo_venous_return_check(u->params, msg, sizeof msg);
        if (s == HEMO_LUMPED_OK)
            s = hemo_venous_return_step(u->params, u->state, u->inflows, u->n_inlets,
                                        input(inst, u, IN_Q_MV), h, u->max_substeps, msg,
                                        sizeof msg);
    }
    if (s != HEMO_LUMPED_OK) return lu_failure(inst, s, msg, t, h);
    lu_outputs(inst, u);
    return ST_OK;
}

static void lu_inputs_changed(hemo_instance *inst)
{
    lu_unit *u = lu_of(inst);
    current_params(inst, u);
    lu_outputs(inst, u);
}

static int64_t lu_state_size(hemo_instance *inst) { return lu_of(inst)->n_state; }

static void lu_get_state(hemo_instance *inst, double *out)
{
    lu_unit *u = lu_of(inst);
    memcpy(out, u->state, (size_t)u->n_state * sizeof(double));
}

static hemo_status lu_set_state(hemo_instance *inst, const double *in)
{
    lu_unit *u = lu_of(inst);
    memcpy(u->state, in, (size_t)u->n_state * sizeof(double));
    return ST_OK;
}

static hemo_status heart_create(hemo_instance *inst)
{
    return lu_create(inst, KIND_HEART, HEMO_HEART_N_PARAMS, HEMO_HEART_N_STATE,
                         HEMO_HEART_N_OUT);
}

static hemo_status windkessel_create(hemo_instance *inst)
{
    return lu_create(inst, KIND_WINDKESSEL, HEMO_WK_N_PARAMS, HEMO_WK_N_STATE, HEMO_WK_N_OUT);
}

static hemo_status venous_return_create(hemo_instance *inst)
{
    return lu_create(inst, KIND_VENOUS_RETURN, HEMO_VR_N_PARAMS, HEMO_VR_N_STATE,
                         HEMO_VR_N_OUT);
}

#define LUMPED_OPS(kind, create)                                                         \
    {kind, create, lu_release, lu_start, NULL, NULL, lu_inputs_changed,      \
     lu_step, lu_state_size, lu_get_state, lu_set_state}
const unit_ops heart_ops = LUMPED_OPS("heart", heart_create);
const unit_ops windkessel_ops = LUMPED_OPS("windkessel", windkessel_create);
const unit_ops venous_return_ops = LUMPED_OPS("venous_return", venous_return_create);
