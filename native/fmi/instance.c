/* The FMI semantics every unit shares (instance.h): the unit file, the variables and their
 * checks, the state machine, FMU states.  A call FMI forbids in the current state, an
 * unknown value reference or a value out of range is refused with ST_ERROR and a logged
 * reason and changes nothing (the instance stays usable); a failed initialisation or step
 * puts the instance in the error state, which fmi*SetFMUState and fmi*Reset leave. */
#include "instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MSG_LEN 1024

static const unit_ops *const UNITS[] = {&tree_ops, &heart_ops, &windkessel_ops,
                                        &venous_return_ops};

static const char *mode_name(int mode)
{
    switch (mode) {
    case M_INSTANTIATED: return "instantiated";
    case M_INITIALIZATION: return "initialization mode";
    case M_STEP_COMPLETE: return "step complete";
    case M_STEP_FAILED: return "step failed (the last step was discarded)";
    case M_TERMINATED: return "terminated";
    case M_FATAL: return "fatal";
    default: return "error (an earlier call failed)";
    }
}

static int category_of(hemo_status status)
{
    switch (status) {
    case ST_WARNING: return LOG_WARNING;
    case ST_DISCARD: return LOG_DISCARD;
    case ST_ERROR: return LOG_ERROR;
    case ST_FATAL: return LOG_FATAL;
    default: return LOG_EVENTS;
    }
}

void inst_log(hemo_instance *inst, hemo_status status, const char *category, const char *fmt, ...)
{
    if (!inst || !inst->log) return;
    /* errors always reach the host; the rest only when asked for */
    int always = status >= ST_ERROR;
    if (!always && !(inst->logging_on && (inst->categories & category_of(status)))) return;
    char msg[MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    inst->log(inst, status, category, msg);
}

static const char *status_category(hemo_status status)
{
    switch (status) {
    case ST_WARNING: return "logStatusWarning";
    case ST_DISCARD: return "logStatusDiscard";
    case ST_ERROR: return "logStatusError";
    case ST_FATAL: return "logStatusFatal";
    default: return "logEvents";
    }
}

hemo_status inst_error(hemo_instance *inst, const char *fmt, ...)
{
    if (!inst || !inst->log) return ST_ERROR;
    char msg[MSG_LEN];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    inst->log(inst, ST_ERROR, status_category(ST_ERROR), msg);
    return ST_ERROR;
}


/* a duration as hemo_fmu.cost words it */
static void duration(double seconds, char *buf, size_t len)
{
    if (seconds >= 86400) snprintf(buf, len, "%.3g days", seconds / 86400);
    else if (seconds >= 3600) snprintf(buf, len, "%.3g h", seconds / 3600);
    else if (seconds >= 60) snprintf(buf, len, "%.3g min", seconds / 60);
    else snprintf(buf, len, "%.2g s", seconds);
}

hemo_status inst_step_cost(hemo_instance *inst, double t, double h, double seconds,
                           double limit, const char *what)
{
    if (isfinite(seconds) && seconds <= limit) return ST_OK;
    char cost[64], lim[64];
    duration(seconds, cost, sizeof cost);
    duration(limit, lim, sizeof lim);
    inst_error(inst, "%sDoStep: %s instance '%s': step t = %.9g s refused: the step h = %.6g s "
                     "would take about %s of CPU (%s), above the limit of %s per %sDoStep. Fix: "
                     "take shorter communication steps; nothing was changed", inst->api,
               inst->model_identifier, inst->name, t, h, isfinite(seconds) ? cost : "forever",
               what, lim, inst->api);
    return ST_REFUSED;
}

/* ------------------------------------------------------------------ the unit file */
const uf_section *inst_section(hemo_instance *inst, const char *name, int type,
                               int64_t min_count)
{
    char msg[MSG_LEN];
    const uf_section *s = uf_get(&inst->file, name, type, min_count, msg, sizeof msg);
    if (!s) inst_error(inst, "%s", msg);
    return s;
}

int64_t inst_find(const hemo_instance *inst, const char *target, int64_t index)
{
    for (int64_t k = 0; k < inst->n_vars; k++)
        if (inst->vindex[k] == index && strcmp(inst->vtargets[k], target) == 0) return k;
    return -1;
}

/* split n lines of a text section into a pointer table (the text copied, NUL-ended) */
static int split_lines(const uf_section *s, int64_t n, char **text, const char ***lines)
{
    *text = malloc((size_t)s->count + 1);
    *lines = calloc((size_t)(n > 0 ? n : 1), sizeof **lines);
    if (!*text || !*lines) return -1;
    memcpy(*text, s->data, (size_t)s->count);
    (*text)[s->count] = '\0';
    int64_t k = 0;
    char *p = *text;
    while (k < n) {
        (*lines)[k++] = p;
        char *nl = strchr(p, '\n');
        if (!nl) break;
        *nl = '\0';
        p = nl + 1;
    }
    return k == n ? 0 : -1;
}

static hemo_status read_variables(hemo_instance *inst)
{
    const uf_section *type = inst_section(inst, "var_type", UF_I64, 0);
    if (!type) return ST_ERROR;
    int64_t n = type->count;
    const uf_section *ca = inst_section(inst, "var_causality", UF_I64, n),
                     *va = inst_section(inst, "var_variability", UF_I64, n),
                     *fl = inst_section(inst, "var_flags", UF_I64, n),
                     *ix = inst_section(inst, "var_index", UF_I64, n),
                     *st = inst_section(inst, "var_start", UF_F64, n),
                     *mn = inst_section(inst, "var_min", UF_F64, n),
                     *mx = inst_section(inst, "var_max", UF_F64, n),
                     *names = inst_section(inst, "var_names", UF_TEXT, 0),
                     *targets = inst_section(inst, "var_targets", UF_TEXT, 0);
    if (!ca || !va || !fl || !ix || !st || !mn || !mx || !names || !targets) return ST_ERROR;
    const uf_section *count = inst_section(inst, "var_count", UF_I64, n);
    if (!count) return ST_ERROR;
    inst->vcount = count->data;
    inst->n_vars = n;
    inst->vtype = type->data;
    inst->causality = ca->data;
    inst->variability = va->data;
    inst->vflags = fl->data;
    inst->vindex = ix->data;
    inst->vstart = st->data;
    inst->vmin = mn->data;
    inst->vmax = mx->data;
    if (split_lines(names, n, &inst->vname_text, &inst->vnames) != 0 ||
        split_lines(targets, n, &inst->vtarget_text, &inst->vtargets) != 0)
        return inst_error(inst, "unit file: the variable names do not match the table. Fix: "
                                "rebuild the FMU with hemo-fmu build");
    for (int64_t k = 0; k < n; k++)
        if (inst->vtype[k] < VAR_REAL || inst->vtype[k] > VAR_BOOL || inst->causality[k] < 0 ||
            inst->causality[k] > CA_INDEPENDENT || inst->variability[k] < 0 ||
            inst->variability[k] > VA_CONSTANT || inst->vcount[k] < 1 ||
            (inst->vcount[k] > 1 && (inst->causality[k] != CA_OUTPUT || !inst->ops->get_array)))
            return inst_error(inst, "unit file: variable %lld has an unknown type. Fix: "
                                    "rebuild the FMU with hemo-fmu build", (long long)k);
    inst->values = malloc((size_t)(n > 0 ? n : 1) * sizeof(double));
    if (!inst->values) return inst_error(inst, "out of memory");
    memcpy(inst->values, inst->vstart, (size_t)n * sizeof(double));
    return ST_OK;
}

/* the length of a text section's content (it is NUL-padded, strnlen is not C11) */
static size_t text_length(const char *s, size_t n)
{
    size_t k = 0;
    while (k < n && s[k]) k++;
    return k;
}

static char *copy_bytes(const char *s, size_t n)
{
    char *c = malloc(n + 1);
    if (c) {
        memcpy(c, s, n);
        c[n] = '\0';
    }
    return c;
}

static char *copy_text(const char *s)
{
    size_t n = strlen(s);
    char *c = malloc(n + 1);
    if (c) memcpy(c, s, n + 1);
    return c;
}

hemo_instance *inst_create(const char *name, const char *guid, const char *resources,
                           hemo_log_fn log, void *host, int logging_on, const char *api)
{
    hemo_instance *inst = calloc(1, sizeof *inst);
    if (!inst) return NULL;
    inst->api = api;
    inst->log = log;
    inst->host = host;
    inst->logging_on = logging_on;
    inst->categories = LOG_ALL;
    inst->name = copy_text(name ? name : "");
    inst->resources = copy_text(resources ? resources : "");
    inst->mode = M_INSTANTIATED;
    if (!inst->name || !inst->resources) {
        inst_error(inst, "out of memory");
        inst_free(inst);
        return NULL;
    }
    char path[4096], msg[MSG_LEN];
    snprintf(path, sizeof path, "%s/unit.bin", inst->resources);
    if (uf_read(&inst->file, path, msg, sizeof msg) != 0) {
        inst_error(inst, "%s", msg);
        inst_free(inst);
        return NULL;
    }
    const uf_section *g = inst_section(inst, "guid", UF_TEXT, 1),
                     *kind = inst_section(inst, "kind", UF_TEXT, 1),
                     *ident = inst_section(inst, "model_identifier", UF_TEXT, 1);
    if (!g || !kind || !ident) {
        inst_free(inst);
        return NULL;
    }
    /* text sections are NUL-padded to 8 bytes, so not always NUL-ended: copies */
    inst->guid_len = (int64_t)text_length(g->data, (size_t)g->count);
    inst->guid = inst->guid_copy = copy_bytes(g->data, (size_t)inst->guid_len);
    inst->model_identifier = inst->identifier_copy =
        copy_bytes(ident->data, text_length(ident->data, (size_t)ident->count));
    if (!inst->guid_copy || !inst->identifier_copy) {
        inst_error(inst, "out of memory");
        inst_free(inst);
        return NULL;
    }
    if (!guid || strlen(guid) != (size_t)inst->guid_len ||
        memcmp(guid, inst->guid, (size_t)inst->guid_len) != 0) {
        inst_error(inst, "the GUID (instantiation token) '%s' is not this FMU's '%.*s': the "
                         "model description and the binary are of different builds. Fix: "
                         "pass the fmuGUID of this FMU's modelDescription.xml",
                   guid ? guid : "(null)", (int)inst->guid_len, inst->guid);
        inst_free(inst);
        return NULL;
    }
    size_t kn = text_length(kind->data, (size_t)kind->count);
    for (size_t u = 0; u < sizeof UNITS / sizeof *UNITS; u++)
        if (strlen(UNITS[u]->kind) == kn && memcmp(UNITS[u]->kind, kind->data, kn) == 0)
            inst->ops = UNITS[u];
    if (!inst->ops) {
        inst_error(inst, "unit file: unknown kind '%.*s'. Fix: rebuild the FMU with hemo-fmu "
                         "build", (int)kn, (const char *)kind->data);
        inst_free(inst);
        return NULL;
    }
    if (read_variables(inst) != ST_OK || inst->ops->create(inst) != ST_OK ||
        inst->ops->start(inst) != ST_OK) {
        inst_free(inst);
        return NULL;
    }
    inst_log(inst, ST_OK, "logEvents", "%.*s instance '%s' created from %s",
             (int)strlen(inst->model_identifier), inst->model_identifier, inst->name, path);
    return inst;
}

void inst_free(hemo_instance *inst)
{
    if (!inst) return;
    while (inst->states) {
        fmu_state *s = inst->states;
        inst->states = s->next;
        free(s->data);
        free(s);
    }
    if (inst->ops && inst->ops->release) inst->ops->release(inst);
    free(inst->values);
    free(inst->vnames);
    free(inst->vname_text);
    free(inst->vtargets);
    free(inst->vtarget_text);
    uf_free(&inst->file);
    free(inst->name);
    free(inst->resources);
    free(inst->guid_copy);
    free(inst->identifier_copy);
    free(inst);
}

/* ------------------------------------------------------------------ the state machine */
hemo_status inst_allowed(hemo_instance *inst, const char *function, int modes)
{
    if ((int)inst->mode & modes) return ST_OK;
    return inst_error(inst, "%s is not allowed in the state '%s' (FMI's state machine); "
                            "nothing was changed", function, mode_name((int)inst->mode));
}

hemo_status inst_set_debug_logging(hemo_instance *inst, int on, size_t n,
                                   const char *const categories[])
{
    static const char *const NAMES[] = {"logEvents", "logStatusWarning", "logStatusDiscard",
                                        "logStatusError", "logStatusFatal", "logAll"};
    static const int BITS[] = {LOG_EVENTS, LOG_WARNING, LOG_DISCARD, LOG_ERROR, LOG_FATAL,
                               LOG_ALL};
    int mask = 0;
    for (size_t i = 0; i < n; i++) {
        int found = 0;
        for (size_t c = 0; c < sizeof NAMES / sizeof *NAMES; c++)
            if (categories && categories[i] && strcmp(categories[i], NAMES[c]) == 0) {
                mask |= BITS[c];
                found = 1;
            }
        if (!found)
            return inst_error(inst, "SetDebugLogging: unknown log category '%s'; this FMU "
                                    "declares logEvents, logStatusWarning, logStatusDiscard, "
                                    "logStatusError, logStatusFatal, logAll",
                              categories && categories[i] ? categories[i] : "(null)");
    }
    inst->logging_on = on;
    inst->categories = n == 0 ? LOG_ALL : mask;
    return ST_OK;
}

hemo_status inst_setup_experiment(hemo_instance *inst, double start, int stop_defined, double stop)
{
    if (!isfinite(start) || (stop_defined && !(isfinite(stop) && stop >= start)))
        return inst_error(inst, "SetupExperiment: start time %g s, stop time %g s: give a "
                                "finite start and a stop at or after it", start, stop);
    inst->start_time = start;
    inst->stop_time = stop;
    inst->stop_time_defined = stop_defined;
    inst->t = start;
    return ST_OK;
}

/* a failure of the unit: the instance is in the error state until restored or reset */
static hemo_status failed(hemo_instance *inst, hemo_status status)
{
    if (status == ST_DISCARD) inst->mode = M_STEP_FAILED;
    else if (status == ST_FATAL) inst->mode = M_FATAL;
    else if (status >= ST_ERROR) inst->mode = M_ERROR;
    return status;
}

hemo_status inst_enter_initialization(hemo_instance *inst)
{
    inst->mode = M_INITIALIZATION;
    inst->t = inst->start_time;
    return ST_OK;
}

hemo_status inst_exit_initialization(hemo_instance *inst)
{
    inst->t = inst->start_time;
    hemo_status s = inst->ops->start(inst);
    if (s >= ST_ERROR) return failed(inst, s);
    inst->mode = M_STEP_COMPLETE;
    inst_log(inst, ST_OK, "logEvents", "initialised at t = %.9g s", inst->start_time);
    return s;
}

hemo_status inst_do_step(hemo_instance *inst, double t, double h)
{
    if (!(isfinite(t) && isfinite(h) && h >= 0.0))
        return inst_error(inst, "DoStep: t = %g s, h = %g s: give a finite time and a step "
                                ">= 0; nothing was changed", t, h);
    if (fabs(t - inst->t) > 1e-9 * fmax(1.0, fabs(t)))
        return inst_error(inst, "DoStep: the step starts at t = %.9g s but the FMU is at "
                                "t = %.9g s. Fix: call DoStep at the FMU's current time (after "
                                "a rollback, at the restored time); nothing was changed",
                          t, inst->t);
    hemo_status s = inst->ops->step(inst, t, h);
    if (s == ST_REFUSED) return ST_ERROR;
    if (s >= ST_DISCARD) return failed(inst, s);
    inst->t = t + h;
    return s;
}

hemo_status inst_terminate(hemo_instance *inst)
{
    inst->mode = M_TERMINATED;
    return ST_OK;
}

hemo_status inst_reset(hemo_instance *inst)
{
    memcpy(inst->values, inst->vstart, (size_t)inst->n_vars * sizeof(double));
    inst->start_time = inst->t = 0.0;
    inst->stop_time_defined = 0;
    inst->mode = M_INSTANTIATED;
    hemo_status s = inst->ops->start(inst);
    return s >= ST_ERROR ? failed(inst, s) : s;
}

/* ------------------------------------------------------------------ values */
static const char *const TYPE_NAMES[] = {"Real (Float64)", "Integer", "Boolean"};

static hemo_status check_vr(hemo_instance *inst, const char *function, int type, uint64_t vr)
{
    if (vr >= (uint64_t)inst->n_vars)
        return inst_error(inst, "%s: unknown value reference %llu (this FMU has 0 .. %lld); "
                                "nothing was changed", function, (unsigned long long)vr,
                          (long long)inst->n_vars - 1);
    if (inst->vcount[vr] != 1 && function[3] == '2')
        return inst_error(inst, "%s: value reference %llu ('%s') is an array variable (of the "
                                "FMI 3.0 FMU)", function, (unsigned long long)vr, inst->vnames[vr]);
    if (inst->vtype[vr] != type)
        return inst_error(inst, "%s: value reference %llu ('%s') is a %s variable, not %s; "
                                "nothing was changed", function, (unsigned long long)vr,
                          inst->vnames[vr], TYPE_NAMES[inst->vtype[vr]], TYPE_NAMES[type]);
    return ST_OK;
}

hemo_status inst_get(hemo_instance *inst, const char *function, int type, const uint64_t *vr,
                     size_t n, double *out)
{
    if (n > 0 && (!vr || !out))
        return inst_error(inst, "%s: NULL value reference or value array", function);
    for (size_t i = 0; i < n; i++)
        if (check_vr(inst, function, type, vr[i]) != ST_OK) return ST_ERROR;
    for (size_t i = 0; i < n; i++)
        out[i] = inst->causality[vr[i]] == CA_INDEPENDENT ? inst->t : inst->values[vr[i]];
    return ST_OK;
}

hemo_status inst_get_values(hemo_instance *inst, const char *function, int type,
                            const uint64_t *vr, size_t n_vr, double *out, size_t n_values)
{
    if (n_vr > 0 && (!vr || !out))
        return inst_error(inst, "%s: NULL value reference or value array", function);
    size_t total = 0;
    for (size_t i = 0; i < n_vr; i++) {
        if (check_vr(inst, function, type, vr[i]) != ST_OK) return ST_ERROR;
        total += (size_t)inst->vcount[vr[i]];
    }
    if (total != n_values)
        return inst_error(inst, "%s: the %zu value references have %zu values, not %zu "
                                "(nValues)", function, n_vr, total, n_values);
    size_t at = 0;
    for (size_t i = 0; i < n_vr; i++) {
        int64_t k = (int64_t)vr[i];
        if (inst->causality[k] == CA_INDEPENDENT) out[at] = inst->t;
        else if (inst->vcount[k] == 1) out[at] = inst->values[k];
        else inst->ops->get_array(inst, k, out + at);
        at += (size_t)inst->vcount[k];
    }
    return ST_OK;
}

static hemo_status check_value(hemo_instance *inst, const char *function, uint64_t k, double v)
{
    const char *name = inst->vnames[k];
    int64_t ca = inst->causality[k], va = inst->variability[k];
    if (ca == CA_OUTPUT || ca == CA_LOCAL || ca == CA_INDEPENDENT || va == VA_CONSTANT)
        return inst_error(inst, "%s: '%s' is %s: it cannot be set (set the inputs and "
                                "parameters; outputs are computed by the FMU); nothing was "
                                "changed", function, name,
                          ca == CA_OUTPUT ? "an output" : "not settable");
    if (inst->mode == M_STEP_COMPLETE && ca == CA_PARAMETER && va == VA_FIXED)
        return inst_error(inst, "%s: '%s' is a fixed parameter: it cannot change after "
                                "initialisation (set it before ExitInitializationMode, or "
                                "Reset); nothing was changed", function, name);
    int64_t type = inst->vtype[k], flags = inst->vflags[k];
    if (type == VAR_REAL && !isfinite(v))
        return inst_error(inst, "%s: '%s' = %g is not finite; nothing was changed", function,
                          name, v);
    if (type == VAR_BOOL && v != 0.0 && v != 1.0)
        return inst_error(inst, "%s: '%s': a Boolean is 0 or 1", function, name);
    double lo = inst->vmin[k], hi = inst->vmax[k];
    int below = !isnan(lo) && ((flags & VF_MIN_EXCLUSIVE) ? v <= lo : v < lo);
    int above = !isnan(hi) && ((flags & VF_MAX_EXCLUSIVE) ? v >= hi : v > hi);
    if (below || above)
        return inst_error(inst, "%s: '%s' = %.9g is outside its range %s%g, %g%s (the model "
                                "description's min and max); nothing was changed", function,
                          name, v, (flags & VF_MIN_EXCLUSIVE) ? "(" : "[", lo, hi,
                          (flags & VF_MAX_EXCLUSIVE) ? ")" : "]");
    if (inst->ops->check) return inst->ops->check(inst, (int64_t)k, v);
    return ST_OK;
}

hemo_status inst_set(hemo_instance *inst, const char *function, int type, const uint64_t *vr,
                     size_t n, const double *in)
{
    if (n > 0 && (!vr || !in))
        return inst_error(inst, "%s: NULL value reference or value array", function);
    /* every value checked before any is set: a refused call changes nothing */
    for (size_t i = 0; i < n; i++)
        if (check_vr(inst, function, type, vr[i]) != ST_OK ||
            check_value(inst, function, vr[i], in[i]) != ST_OK)
            return ST_ERROR;
    for (size_t i = 0; i < n; i++) inst->values[vr[i]] = in[i];
    /* before the run starts, the initial state follows what was set (the outputs of
     * initialization mode are computed from it) */
    if (inst->mode & (M_INSTANTIATED | M_INITIALIZATION)) {
        hemo_status s = inst->ops->start(inst);
        if (s >= ST_ERROR) return s; /* logged; the values stay for a correction */
    } else if (inst->ops->inputs_changed) {
        inst->ops->inputs_changed(inst);
    }
    return ST_OK;
}

/* ------------------------------------------------------------------ FMU states */
static int64_t state_length(hemo_instance *inst)
{
    return 3 + inst->n_vars + inst->ops->state_size(inst);
}

static fmu_state *new_state(hemo_instance *inst)
{
    fmu_state *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->n = state_length(inst);
    s->data = malloc((size_t)s->n * sizeof(double));
    if (!s->data) {
        free(s);
        return NULL;
    }
    s->owner = inst;
    s->next = inst->states;
    inst->states = s;
    return s;
}

static int owns(hemo_instance *inst, const fmu_state *state)
{
    for (const fmu_state *s = inst->states; s; s = s->next)
        if (s == state) return 1;
    return 0;
}

hemo_status inst_get_state(hemo_instance *inst, fmu_state **state)
{
    if (!state) return inst_error(inst, "GetFMUState: NULL state pointer");
    fmu_state *s = *state;
    if (s && !owns(inst, s))
        return inst_error(inst, "GetFMUState: the state passed is not one of this instance's");
    if (!s && !(s = new_state(inst))) return inst_error(inst, "GetFMUState: out of memory");
    s->data[0] = (double)inst->mode;
    s->data[1] = inst->t;
    s->data[2] = inst->start_time;
    memcpy(s->data + 3, inst->values, (size_t)inst->n_vars * sizeof(double));
    inst->ops->get_state(inst, s->data + 3 + inst->n_vars);
    *state = s;
    return ST_OK;
}

hemo_status inst_set_state(hemo_instance *inst, const fmu_state *s)
{
    if (!s || !owns(inst, s))
        return inst_error(inst, "SetFMUState: the state is not one of this instance's (got "
                                "from it by GetFMUState or DeSerializeFMUState, and not freed)");
    hemo_status st = inst->ops->set_state(inst, s->data + 3 + inst->n_vars);
    if (st >= ST_ERROR) return st;
    inst->mode = (hemo_mode)(int)s->data[0];
    inst->t = s->data[1];
    inst->start_time = s->data[2];
    memcpy(inst->values, s->data + 3, (size_t)inst->n_vars * sizeof(double));
    return ST_OK;
}

hemo_status inst_free_state(hemo_instance *inst, fmu_state **state)
{
    if (!state || !*state) return ST_OK; /* FMI: freeing NULL does nothing */
    for (fmu_state **p = &inst->states; *p; p = &(*p)->next)
        if (*p == *state) {
            fmu_state *s = *p;
            *p = s->next;
            free(s->data);
            free(s);
            *state = NULL;
            return ST_OK;
        }
    return inst_error(inst, "FreeFMUState: the state is not one of this instance's");
}

/* serialised: "HEMOFMUS" | u32 version | u32 0 | u64 hash of the GUID | u64 n | n doubles |
 * u64 FNV-1a of all before */
#define STATE_MAGIC "HEMOFMUS"
#define STATE_VERSION 3u

static uint64_t fnv(const unsigned char *p, size_t n, uint64_t h)
{
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 1099511628211ULL;
    }
    return h;
}

static uint64_t guid_hash(hemo_instance *inst)
{
    return fnv((const unsigned char *)inst->guid, (size_t)inst->guid_len, 14695981039346656037ULL);
}

size_t inst_serialized_size(hemo_instance *inst)
{
    return 8 + 4 + 4 + 8 + 8 + (size_t)state_length(inst) * 8 + 8;
}

static void put64(unsigned char *p, uint64_t v)
{
    for (int k = 0; k < 8; k++) p[k] = (unsigned char)(v >> (8 * k));
}

static uint64_t get64(const unsigned char *p)
{
    uint64_t v = 0;
    for (int k = 7; k >= 0; k--) v = (v << 8) | p[k];
    return v;
}

hemo_status inst_serialize(hemo_instance *inst, const fmu_state *s, unsigned char *out, size_t size)
{
    if (!s || !owns(inst, s)) return inst_error(inst, "SerializeFMUState: not one of this instance's states");
    size_t need = inst_serialized_size(inst);
    if (!out || size < need)
        return inst_error(inst, "SerializeFMUState: the buffer holds %zu bytes, the state "
                                "needs %zu (SerializedFMUStateSize)", size, need);
    memcpy(out, STATE_MAGIC, 8);
    put64(out + 8, STATE_VERSION);
    put64(out + 16, guid_hash(inst));
    put64(out + 24, (uint64_t)s->n);
    for (int64_t i = 0; i < s->n; i++) {
        uint64_t bits;
        memcpy(&bits, &s->data[i], 8);
        put64(out + 32 + 8 * i, bits);
    }
    put64(out + need - 8, fnv(out, need - 8, 14695981039346656037ULL));
    return ST_OK;
}

hemo_status inst_deserialize(hemo_instance *inst, const unsigned char *in, size_t size,
                             fmu_state **state)
{
    if (!state || !in) return inst_error(inst, "DeSerializeFMUState: NULL argument");
    size_t need = inst_serialized_size(inst);
    const char *why = NULL;
    if (size < 40 || memcmp(in, STATE_MAGIC, 8) != 0) why = "they are not an FMU state of hemo-fmu";
    else if (get64(in + 8) != STATE_VERSION) why = "they are of another state format version";
    else if (get64(in + 16) != guid_hash(inst)) why = "they are a state of another FMU (GUID)";
    else if (size != need || get64(in + 24) != (uint64_t)state_length(inst))
        why = "their size is not this instance's state size";
    else if (get64(in + need - 8) != fnv(in, need - 8, 14695981039346656037ULL))
        why = "they are damaged or truncated (hash)";
    if (why) return inst_error(inst, "DeSerializeFMUState refused %zu bytes: %s", size, why);
    fmu_state *s = *state;
    if (s && !owns(inst, s)) return inst_error(inst, "DeSerializeFMUState: not one of this instance's states");
    if (!s && !(s = new_state(inst))) return inst_error(inst, "DeSerializeFMUState: out of memory");
    for (int64_t i = 0; i < s->n; i++) {
        uint64_t bits = get64(in + 32 + 8 * i);
        memcpy(&s->data[i], &bits, 8);
    }
    *state = s;
    return ST_OK;
}
