/* FMI 3.0 co-simulation over the instance layer (instance.h), with the official headers.
 *
 * The same units and checks as fmi2.c; FMI 3.0 adds array variables (the whole-vessel
 * fields of a tree) and the Int32 type.  Every function of fmi3Functions.h is exported;
 * what this FMU does not provide (model exchange, scheduled execution, event mode, clocks,
 * derivatives) returns fmi3Error with the reason logged.  Early return is not offered: the
 * core reports no event inside a step (a valve opens at a step boundary, by its input). */
#include <stdlib.h>
#include <string.h>

#include "headers/fmi3Functions.h"
#include "instance.h"

#define MASK3_ENTER_INIT M_INSTANTIATED
#define MASK3_EXIT_INIT M_INITIALIZATION
#define MASK3_TERMINATE (M_STEP_COMPLETE | M_STEP_FAILED)
#define MASK3_RESET M_LIVE
#define MASK3_GET (M_INITIALIZATION | M_STEP_COMPLETE | M_STEP_FAILED | M_TERMINATED)
#define MASK3_SET (M_INSTANTIATED | M_INITIALIZATION | M_STEP_COMPLETE)
#define MASK3_GET_STATE (M_INSTANTIATED | M_INITIALIZATION | M_STEP_COMPLETE | M_STEP_FAILED | \
                         M_TERMINATED)
#define MASK3_SET_STATE M_LIVE
#define MASK3_DO_STEP M_STEP_COMPLETE
#define MASK3_LOGGING M_LIVE

typedef struct fmi3_host {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
} fmi3_host;

static void logger3(hemo_instance *inst, hemo_status status, const char *category, const char *msg)
{
    fmi3_host *h = inst->host;
    if (h && h->log) h->log(h->env, (fmi3Status)status, category, msg);
}

#define INSTANCE3(c, fn, mask)                                          \
    hemo_instance *inst = (hemo_instance *)(c);                         \
    if (!inst) return fmi3Error;                                        \
    if (inst_allowed(inst, fn, mask) != ST_OK) return fmi3Error

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String categories[])
{
    INSTANCE3(c, "fmi3SetDebugLogging", MASK3_LOGGING);
    return (fmi3Status)inst_set_debug_logging(inst, on, n, categories);
}

static void refuse_instantiate(const char *name, fmi3InstanceEnvironment env,
                               fmi3LogMessageCallback log, const char *what)
{
    if (log) {
        char msg[512];
        snprintf(msg, sizeof msg, "%s: this FMU provides co-simulation only "
                                  "(fmi3InstantiateCoSimulation); instance '%s' not created",
                 what, name ? name : "");
        log(env, fmi3Error, "logStatusError", msg);
    }
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String name, fmi3String token, fmi3String path,
                                          fmi3Boolean visible, fmi3Boolean logging_on,
                                          fmi3InstanceEnvironment env, fmi3LogMessageCallback log)
{
    (void)token; (void)path; (void)visible; (void)logging_on;
    refuse_instantiate(name, env, log, "fmi3InstantiateModelExchange");
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String name, fmi3String token, fmi3String path, fmi3Boolean visible,
    fmi3Boolean logging_on, fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
    fmi3ClockUpdateCallback clock_update, fmi3LockPreemptionCallback lock,
    fmi3UnlockPreemptionCallback unlock)
{
    (void)token; (void)path; (void)visible; (void)logging_on; (void)clock_update; (void)lock;
    (void)unlock;
    refuse_instantiate(name, env, log, "fmi3InstantiateScheduledExecution");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String path,
                                         fmi3Boolean visible, fmi3Boolean logging_on,
                                         fmi3Boolean event_mode_used,
                                         fmi3Boolean early_return_allowed,
                                         const fmi3ValueReference required[], size_t n_required,
                                         fmi3InstanceEnvironment env, fmi3LogMessageCallback log,
                                         fmi3IntermediateUpdateCallback intermediate)
{
    (void)visible; (void)early_return_allowed; (void)required; (void)intermediate;
    fmi3_host *host = calloc(1, sizeof *host);
    if (!host) return NULL;
    host->env = env;
    host->log = log;
    hemo_instance probe;
    memset(&probe, 0, sizeof probe);
    probe.name = (char *)(name ? name : "");
    probe.log = logger3;
    probe.host = host;
    const char *why = NULL;
    if (!name || !name[0]) why = "the instance needs a non-empty name";
    else if (event_mode_used) why = "event mode is not provided (hasEventMode = false)";
    else if (n_required > 0) why = "no intermediate variables are provided";
    else if (!path || !path[0]) why = "no resourcePath: this FMU needs its resources folder";
    if (why) {
        inst_error(&probe, "fmi3InstantiateCoSimulation: %s", why);
        free(host);
        return NULL;
    }
    char dir[4096];
    size_t n = strlen(path);
    if (n >= sizeof dir) {
        inst_error(&probe, "fmi3InstantiateCoSimulation: resourcePath is too long");
        free(host);
        return NULL;
    }
    memcpy(dir, path, n + 1);
    while (n > 1 && (dir[n - 1] == '/' || dir[n - 1] == '\\')) dir[--n] = '\0';
    hemo_instance *inst = inst_create(name, token, dir, logger3, host, logging_on, "fmi3");
    if (!inst) free(host);
    return inst;
}

void fmi3FreeInstance(fmi3Instance c)
{
    hemo_instance *inst = c;
    if (!inst) return;
    void *host = inst->host;
    inst_free(inst);
    free(host);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tolerance_defined,
                                       fmi3Float64 tolerance, fmi3Float64 start,
                                       fmi3Boolean stop_defined, fmi3Float64 stop)
{
    (void)tolerance_defined;
    (void)tolerance;
    INSTANCE3(c, "fmi3EnterInitializationMode", MASK3_ENTER_INIT);
    if (inst_setup_experiment(inst, start, stop_defined, stop) != ST_OK) return fmi3Error;
    return (fmi3Status)inst_enter_initialization(inst);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c)
{
    INSTANCE3(c, "fmi3ExitInitializationMode", MASK3_EXIT_INIT);
    return (fmi3Status)inst_exit_initialization(inst);
}

fmi3Status fmi3Terminate(fmi3Instance c)
{
    INSTANCE3(c, "fmi3Terminate", MASK3_TERMINATE);
    return (fmi3Status)inst_terminate(inst);
}

fmi3Status fmi3Reset(fmi3Instance c)
{
    INSTANCE3(c, "fmi3Reset", MASK3_RESET);
    return (fmi3Status)inst_reset(inst);
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_handling, fmi3Boolean *terminate,
                      fmi3Boolean *early_return, fmi3Float64 *last_successful)
{
    (void)no_set_prior;
    INSTANCE3(c, "fmi3DoStep", MASK3_DO_STEP);
    fmi3Status s = (fmi3Status)inst_do_step(inst, t, h);
    if (event_handling) *event_handling = fmi3False;
    if (terminate) *terminate = fmi3False;
    if (early_return) *early_return = fmi3False;
    if (last_successful) *last_successful = inst->t;
    return s;
}

/* ------------------------------------------------------------------ values */
static fmi3Status get3(hemo_instance *inst, const char *fn, int type, const fmi3ValueReference vr[],
                       size_t n_vr, void *values, size_t n_values)
{
    uint64_t refs[256];
    if (n_vr > 256) return (fmi3Status)inst_error(inst, "%s: at most 256 value references per call", fn);
    double *buf = malloc((n_values ? n_values : 1) * sizeof(double));
    if (!buf) return (fmi3Status)inst_error(inst, "%s: out of memory", fn);
    for (size_t i = 0; i < n_vr; i++) refs[i] = vr[i];
    if (inst_get_values(inst, fn, type, refs, n_vr, buf, n_values) != ST_OK) {
        free(buf);
        return fmi3Error;
    }
    for (size_t i = 0; i < n_values; i++) {
        if (type == VAR_REAL) ((fmi3Float64 *)values)[i] = buf[i];
        else if (type == VAR_INT) ((fmi3Int32 *)values)[i] = (fmi3Int32)buf[i];
        else ((fmi3Boolean *)values)[i] = buf[i] != 0.0;
    }
    free(buf);
    return fmi3OK;
}

static fmi3Status set3(hemo_instance *inst, const char *fn, int type, const fmi3ValueReference vr[],
                       size_t n_vr, const void *values, size_t n_values)
{
    uint64_t refs[256];
    double vals[256];
    if (n_vr > 256) return (fmi3Status)inst_error(inst, "%s: at most 256 values per call", fn);
    if (n_values != n_vr)
        return (fmi3Status)inst_error(inst, "%s: %zu values for %zu scalar variables (this FMU's "
                                            "settable variables are scalars)", fn, n_values, n_vr);
    for (size_t i = 0; i < n_vr; i++) {
        refs[i] = vr[i];
        if (type == VAR_REAL) vals[i] = ((const fmi3Float64 *)values)[i];
        else if (type == VAR_INT) vals[i] = (double)((const fmi3Int32 *)values)[i];
        else vals[i] = ((const fmi3Boolean *)values)[i] ? 1.0 : 0.0;
    }
    return (fmi3Status)inst_set(inst, fn, type, refs, n_vr, vals);
}

#define NULL3(fn) \
    if (nvr > 0 && (!vr || !values)) return (fmi3Status)inst_error(inst, fn ": NULL array")

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Float64 values[], size_t n)
{
    INSTANCE3(c, "fmi3GetFloat64", MASK3_GET);
    NULL3("fmi3GetFloat64");
    return get3(inst, "fmi3GetFloat64", VAR_REAL, vr, nvr, values, n);
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        fmi3Int32 values[], size_t n)
{
    INSTANCE3(c, "fmi3GetInt32", MASK3_GET);
    NULL3("fmi3GetInt32");
    return get3(inst, "fmi3GetInt32", VAR_INT, vr, nvr, values, n);
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          fmi3Boolean values[], size_t n)
{
    INSTANCE3(c, "fmi3GetBoolean", MASK3_GET);
    NULL3("fmi3GetBoolean");
    return get3(inst, "fmi3GetBoolean", VAR_BOOL, vr, nvr, values, n);
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t n)
{
    INSTANCE3(c, "fmi3SetFloat64", MASK3_SET);
    NULL3("fmi3SetFloat64");
    return set3(inst, "fmi3SetFloat64", VAR_REAL, vr, nvr, values, n);
}

fmi3Status fmi3SetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                        const fmi3Int32 values[], size_t n)
{
    INSTANCE3(c, "fmi3SetInt32", MASK3_SET);
    NULL3("fmi3SetInt32");
    return set3(inst, "fmi3SetInt32", VAR_INT, vr, nvr, values, n);
}

fmi3Status fmi3SetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t n)
{
    INSTANCE3(c, "fmi3SetBoolean", MASK3_SET);
    NULL3("fmi3SetBoolean");
    return set3(inst, "fmi3SetBoolean", VAR_BOOL, vr, nvr, values, n);
}

/* the types this FMU has no variable of: any reference to one is unknown */
#define NO_VARIABLES(fn, ctype, mask)                                                        \
    fmi3Status fn(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr, ctype values[], \
                  size_t n)                                                                  \
    {                                                                                        \
        (void)values;                                                                        \
        (void)n;                                                                             \
        INSTANCE3(c, #fn, mask);                                                             \
        if (nvr == 0) return fmi3OK;                                                         \
        return (fmi3Status)inst_error(inst, #fn ": this FMU has no variable of this type "   \
                                                "(value reference %u)", vr ? vr[0] : 0u);   \
    }
NO_VARIABLES(fmi3GetFloat32, fmi3Float32, MASK3_GET)
NO_VARIABLES(fmi3GetInt8, fmi3Int8, MASK3_GET)
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8, MASK3_GET)
NO_VARIABLES(fmi3GetInt16, fmi3Int16, MASK3_GET)
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16, MASK3_GET)
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32, MASK3_GET)
NO_VARIABLES(fmi3GetInt64, fmi3Int64, MASK3_GET)
NO_VARIABLES(fmi3GetUInt64, fmi3UInt64, MASK3_GET)
NO_VARIABLES(fmi3GetString, fmi3String, MASK3_GET)
NO_VARIABLES(fmi3SetFloat32, const fmi3Float32, MASK3_SET)
NO_VARIABLES(fmi3SetInt8, const fmi3Int8, MASK3_SET)
NO_VARIABLES(fmi3SetUInt8, const fmi3UInt8, MASK3_SET)
NO_VARIABLES(fmi3SetInt16, const fmi3Int16, MASK3_SET)
NO_VARIABLES(fmi3SetUInt16, const fmi3UInt16, MASK3_SET)
NO_VARIABLES(fmi3SetUInt32, const fmi3UInt32, MASK3_SET)
NO_VARIABLES(fmi3SetInt64, const fmi3Int64, MASK3_SET)
NO_VARIABLES(fmi3SetUInt64, const fmi3UInt64, MASK3_SET)
NO_VARIABLES(fmi3SetString, const fmi3String, MASK3_SET)

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         size_t sizes[], fmi3Binary values[], size_t n)
{
    (void)sizes; (void)values; (void)n;
    INSTANCE3(c, "fmi3GetBinary", MASK3_GET);
    if (nvr == 0) return fmi3OK;
    return (fmi3Status)inst_error(inst, "fmi3GetBinary: this FMU has no Binary variables "
                                        "(value reference %u)", vr ? vr[0] : 0u);
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                         const size_t sizes[], const fmi3Binary values[], size_t n)
{
    (void)sizes; (void)values; (void)n;
    INSTANCE3(c, "fmi3SetBinary", MASK3_SET);
    if (nvr == 0) return fmi3OK;
    return (fmi3Status)inst_error(inst, "fmi3SetBinary: this FMU has no Binary variables "
                                        "(value reference %u)", vr ? vr[0] : 0u);
}

/* ------------------------------------------------------------------ FMU states */
fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *state)
{
    INSTANCE3(c, "fmi3GetFMUState", MASK3_GET_STATE);
    return (fmi3Status)inst_get_state(inst, (fmu_state **)state);
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState state)
{
    INSTANCE3(c, "fmi3SetFMUState", MASK3_SET_STATE);
    return (fmi3Status)inst_set_state(inst, state);
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *state)
{
    INSTANCE3(c, "fmi3FreeFMUState", M_LIVE);
    return (fmi3Status)inst_free_state(inst, (fmu_state **)state);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState state, size_t *size)
{
    (void)state;
    INSTANCE3(c, "fmi3SerializedFMUStateSize", MASK3_GET_STATE);
    if (!size) return (fmi3Status)inst_error(inst, "fmi3SerializedFMUStateSize: NULL size");
    *size = inst_serialized_size(inst);
    return fmi3OK;
}

fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState state, fmi3Byte bytes[], size_t size)
{
    INSTANCE3(c, "fmi3SerializeFMUState", MASK3_GET_STATE);
    return (fmi3Status)inst_serialize(inst, state, (unsigned char *)bytes, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte bytes[], size_t size,
                                   fmi3FMUState *state)
{
    INSTANCE3(c, "fmi3DeserializeFMUState", MASK3_SET_STATE);
    return (fmi3Status)inst_deserialize(inst, (const unsigned char *)bytes, size,
                                        (fmu_state **)state);
}

/* ------------------------------------------------------------------ what is not provided */
#define NOT_PROVIDED(inst_arg, fn, why) \
    return (fmi3Status)((inst_arg) ? inst_error((hemo_instance *)(inst_arg), fn ": not provided (" why ")") : ST_ERROR)

fmi3Status fmi3EnterEventMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EnterEventMode", "hasEventMode = false"); }
fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Clock v[])
{ (void)vr; (void)n; (void)v; NOT_PROVIDED(c, "fmi3GetClock", "no clocks"); }
fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Clock v[])
{ (void)vr; (void)n; (void)v; NOT_PROVIDED(c, "fmi3SetClock", "no clocks"); }
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c, fmi3ValueReference vr, size_t *n)
{ (void)vr; (void)n; NOT_PROVIDED(c, "fmi3GetNumberOfVariableDependencies", "the model description lists them"); }
fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference d, size_t ed[],
                                       fmi3ValueReference ind[], size_t ei[],
                                       fmi3DependencyKind k[], size_t n)
{ (void)d; (void)ed; (void)ind; (void)ei; (void)k; (void)n; NOT_PROVIDED(c, "fmi3GetVariableDependencies", "the model description lists them"); }
fmi3Status fmi3GetDirectionalDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                        const fmi3ValueReference k[], size_t nk,
                                        const fmi3Float64 s[], size_t ns, fmi3Float64 o[], size_t no)
{ (void)u; (void)nu; (void)k; (void)nk; (void)s; (void)ns; (void)o; (void)no; NOT_PROVIDED(c, "fmi3GetDirectionalDerivative", "providesDirectionalDerivative = false"); }
fmi3Status fmi3GetAdjointDerivative(fmi3Instance c, const fmi3ValueReference u[], size_t nu,
                                    const fmi3ValueReference k[], size_t nk,
                                    const fmi3Float64 s[], size_t ns, fmi3Float64 o[], size_t no)
{ (void)u; (void)nu; (void)k; (void)nk; (void)s; (void)ns; (void)o; (void)no; NOT_PROVIDED(c, "fmi3GetAdjointDerivative", "providesAdjointDerivatives = false"); }
fmi3Status fmi3EnterConfigurationMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EnterConfigurationMode", "no structural parameters of FMI 3.0"); }
fmi3Status fmi3ExitConfigurationMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3ExitConfigurationMode", "no structural parameters of FMI 3.0"); }
fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                  fmi3Float64 iv[], fmi3IntervalQualifier q[])
{ (void)vr; (void)n; (void)iv; (void)q; NOT_PROVIDED(c, "fmi3GetIntervalDecimal", "no clocks"); }
fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   fmi3UInt64 cn[], fmi3UInt64 r[], fmi3IntervalQualifier q[])
{ (void)vr; (void)n; (void)cn; (void)r; (void)q; NOT_PROVIDED(c, "fmi3GetIntervalFraction", "no clocks"); }
fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 s[])
{ (void)vr; (void)n; (void)s; NOT_PROVIDED(c, "fmi3GetShiftDecimal", "no clocks"); }
fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                fmi3UInt64 cn[], fmi3UInt64 r[])
{ (void)vr; (void)n; (void)cn; (void)r; NOT_PROVIDED(c, "fmi3GetShiftFraction", "no clocks"); }
fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 iv[])
{ (void)vr; (void)n; (void)iv; NOT_PROVIDED(c, "fmi3SetIntervalDecimal", "no clocks"); }
fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                   const fmi3UInt64 cn[], const fmi3UInt64 r[])
{ (void)vr; (void)n; (void)cn; (void)r; NOT_PROVIDED(c, "fmi3SetIntervalFraction", "no clocks"); }
fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 s[])
{ (void)vr; (void)n; (void)s; NOT_PROVIDED(c, "fmi3SetShiftDecimal", "no clocks"); }
fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                const fmi3UInt64 cn[], const fmi3UInt64 r[])
{ (void)vr; (void)n; (void)cn; (void)r; NOT_PROVIDED(c, "fmi3SetShiftFraction", "no clocks"); }
fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EvaluateDiscreteStates", "no event mode"); }
fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *d,
                                    fmi3Boolean *e, fmi3Boolean *f, fmi3Float64 *g)
{ (void)a; (void)b; (void)d; (void)e; (void)f; (void)g; NOT_PROVIDED(c, "fmi3UpdateDiscreteStates", "no event mode"); }
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EnterContinuousTimeMode", "co-simulation only"); }
fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c, fmi3Boolean n, fmi3Boolean *e, fmi3Boolean *t)
{ (void)n; (void)e; (void)t; NOT_PROVIDED(c, "fmi3CompletedIntegratorStep", "co-simulation only"); }
fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 t) { (void)t; NOT_PROVIDED(c, "fmi3SetTime", "co-simulation only"); }
fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 x[], size_t n)
{ (void)x; (void)n; NOT_PROVIDED(c, "fmi3SetContinuousStates", "co-simulation only"); }
fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance c, fmi3Float64 d[], size_t n)
{ (void)d; (void)n; NOT_PROVIDED(c, "fmi3GetContinuousStateDerivatives", "co-simulation only"); }
fmi3Status fmi3GetEventIndicators(fmi3Instance c, fmi3Float64 e[], size_t n)
{ (void)e; (void)n; NOT_PROVIDED(c, "fmi3GetEventIndicators", "co-simulation only"); }
fmi3Status fmi3GetContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; NOT_PROVIDED(c, "fmi3GetContinuousStates", "co-simulation only"); }
fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance c, fmi3Float64 x[], size_t n)
{ (void)x; (void)n; NOT_PROVIDED(c, "fmi3GetNominalsOfContinuousStates", "co-simulation only"); }
fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *n)
{ (void)n; NOT_PROVIDED(c, "fmi3GetNumberOfEventIndicators", "co-simulation only"); }
fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *n)
{ (void)n; NOT_PROVIDED(c, "fmi3GetNumberOfContinuousStates", "co-simulation only"); }
fmi3Status fmi3EnterStepMode(fmi3Instance c) { NOT_PROVIDED(c, "fmi3EnterStepMode", "no event mode: the FMU is in step mode after initialisation"); }
fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[], size_t n,
                                    const fmi3Int32 o[], fmi3Float64 v[], size_t nv)
{ (void)vr; (void)n; (void)o; (void)v; (void)nv; NOT_PROVIDED(c, "fmi3GetOutputDerivatives", "maxOutputDerivativeOrder = 0"); }
fmi3Status fmi3ActivateModelPartition(fmi3Instance c, fmi3ValueReference r, fmi3Float64 t)
{ (void)r; (void)t; NOT_PROVIDED(c, "fmi3ActivateModelPartition", "scheduled execution is not provided"); }
