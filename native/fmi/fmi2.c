/* FMI 2.0 co-simulation over the instance layer (instance.h), with the official headers.
 *
 * Each function first checks that FMI 2.0 allows it in the instance's state (the masks
 * below, after the state table of FMI 2.0 section 4.2.4); a forbidden call returns
 * fmi2Error with the reason logged and changes nothing. */
#include <stdlib.h>
#include <string.h>

#include "headers/fmi2Functions.h"
#include "instance.h"
#include "../fmi2_python/resource_uri.h"

/* the states in which FMI 2.0 allows each group of functions */
#define MASK_SETUP M_INSTANTIATED
#define MASK_ENTER_INIT M_INSTANTIATED
#define MASK_EXIT_INIT M_INITIALIZATION
#define MASK_TERMINATE (M_STEP_COMPLETE | M_STEP_FAILED)
#define MASK_RESET M_LIVE
#define MASK_GET (M_INITIALIZATION | M_STEP_COMPLETE | M_STEP_FAILED | M_TERMINATED | M_ERROR)
#define MASK_SET (M_INSTANTIATED | M_INITIALIZATION | M_STEP_COMPLETE)
#define MASK_STATE (M_INSTANTIATED | M_INITIALIZATION | M_STEP_COMPLETE | M_STEP_FAILED | \
                    M_TERMINATED | M_ERROR)
#define MASK_DO_STEP M_STEP_COMPLETE
#define MASK_STATUS (M_STEP_COMPLETE | M_STEP_FAILED | M_TERMINATED)
#define MASK_LOGGING M_LIVE

typedef struct fmi2_host {
    fmi2CallbackFunctions callbacks;
} fmi2_host;

/* FMI 2.0's logger takes a printf format: the message goes as the format with every '%'
 * doubled and no arguments, so a host that formats it (as FMI says) and one that prints it
 * as it is (fmpy: a ctypes callback sees no variadic arguments) both show the text */
static void logger2(hemo_instance *inst, hemo_status status, const char *category, const char *msg)
{
    fmi2_host *h = inst->host;
    if (!h || !h->callbacks.logger) return;
    char text[2048];
    size_t n = 0;
    for (const char *p = msg; *p && n + 2 < sizeof text; p++) {
        if (*p == '%') text[n++] = '%';
        text[n++] = *p;
    }
    text[n] = '\0';
    h->callbacks.logger(h->callbacks.componentEnvironment, inst->name, (fmi2Status)status,
                        category, text);
}

#define INSTANCE(c, fn, mask)                                           \
    hemo_instance *inst = (hemo_instance *)(c);                         \
    if (!inst) return fmi2Error;                                        \
    if (inst_allowed(inst, fn, mask) != ST_OK) return fmi2Error

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resource_uri, const fmi2CallbackFunctions *callbacks,
                              fmi2Boolean visible, fmi2Boolean logging_on)
{
    (void)visible;
    fmi2_host *host = calloc(1, sizeof *host);
    if (!host) return NULL;
    if (callbacks) host->callbacks = *callbacks;
    /* a temporary instance carries the log until the real one exists */
    hemo_instance probe;
    memset(&probe, 0, sizeof probe);
    probe.name = (char *)(name ? name : "");
    probe.log = logger2;
    probe.host = host;
    if (!name || !name[0]) {
        inst_error(&probe, "fmi2Instantiate: the instance needs a non-empty name");
        free(host);
        return NULL;
    }
    if (type != fmi2CoSimulation) {
        inst_error(&probe, "fmi2Instantiate: this FMU is for co-simulation only "
                           "(fmuType fmi2CoSimulation); model exchange is not provided");
        free(host);
        return NULL;
    }
    char path[4096], why[1024];
    if (!resource_path(resource_uri, path, sizeof path, why, sizeof why)) {
        inst_error(&probe, "fmi2Instantiate: %s", why);
        free(host);
        return NULL;
    }
    hemo_instance *inst = inst_create(name, guid, path, logger2, host, logging_on, "fmi2");
    if (!inst) free(host);
    return inst;
}

void fmi2FreeInstance(fmi2Component c)
{
    hemo_instance *inst = c;
    if (!inst) return;
    void *host = inst->host;
    inst_free(inst);
    free(host);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                               const fmi2String categories[])
{
    INSTANCE(c, "fmi2SetDebugLogging", MASK_LOGGING);
    return (fmi2Status)inst_set_debug_logging(inst, on, n, categories);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop)
{
    (void)tolerance_defined;
    (void)tolerance;
    INSTANCE(c, "fmi2SetupExperiment", MASK_SETUP);
    return (fmi2Status)inst_setup_experiment(inst, start, stop_defined, stop);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    INSTANCE(c, "fmi2EnterInitializationMode", MASK_ENTER_INIT);
    return (fmi2Status)inst_enter_initialization(inst);
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    INSTANCE(c, "fmi2ExitInitializationMode", MASK_EXIT_INIT);
    return (fmi2Status)inst_exit_initialization(inst);
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    INSTANCE(c, "fmi2Terminate", MASK_TERMINATE);
    return (fmi2Status)inst_terminate(inst);
}

fmi2Status fmi2Reset(fmi2Component c)
{
    INSTANCE(c, "fmi2Reset", MASK_RESET);
    return (fmi2Status)inst_reset(inst);
}

/* ------------------------------------------------------------------ values */
#define CHUNK 256 /* values converted per pass, so no call allocates */

static fmi2Status get_values(hemo_instance *inst, const char *fn, int type,
                             const fmi2ValueReference vr[], size_t n, void *out)
{
    uint64_t refs[CHUNK];
    double vals[CHUNK];
    for (size_t done = 0; done < n; done += CHUNK) {
        size_t m = n - done < CHUNK ? n - done : CHUNK;
        for (size_t i = 0; i < m; i++) refs[i] = vr[done + i];
        if (inst_get(inst, fn, type, refs, m, vals) != ST_OK) return fmi2Error;
        for (size_t i = 0; i < m; i++) {
            if (type == VAR_REAL) ((fmi2Real *)out)[done + i] = vals[i];
            else if (type == VAR_INT) ((fmi2Integer *)out)[done + i] = (fmi2Integer)vals[i];
            else ((fmi2Boolean *)out)[done + i] = vals[i] != 0.0 ? fmi2True : fmi2False;
        }
    }
    return fmi2OK;
}

static fmi2Status set_values(hemo_instance *inst, const char *fn, int type,
                             const fmi2ValueReference vr[], size_t n, const void *in)
{
    if (n > CHUNK)
        return (fmi2Status)inst_error(inst, "%s: at most %d values per call", fn, CHUNK);
    uint64_t refs[CHUNK];
    double vals[CHUNK];
    for (size_t i = 0; i < n; i++) {
        refs[i] = vr[i];
        if (type == VAR_REAL) vals[i] = ((const fmi2Real *)in)[i];
        else if (type == VAR_INT) vals[i] = (double)((const fmi2Integer *)in)[i];
        else vals[i] = ((const fmi2Boolean *)in)[i] ? 1.0 : 0.0;
    }
    return (fmi2Status)inst_set(inst, fn, type, refs, n, vals);
}

#define NULL_ARGS(fn) \
    if (n > 0 && (!vr || !value)) return (fmi2Status)inst_error(inst, fn ": NULL array")

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real value[])
{
    INSTANCE(c, "fmi2GetReal", MASK_GET);
    NULL_ARGS("fmi2GetReal");
    return get_values(inst, "fmi2GetReal", VAR_REAL, vr, n, value);
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Integer value[])
{
    INSTANCE(c, "fmi2GetInteger", MASK_GET);
    NULL_ARGS("fmi2GetInteger");
    return get_values(inst, "fmi2GetInteger", VAR_INT, vr, n, value);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          fmi2Boolean value[])
{
    INSTANCE(c, "fmi2GetBoolean", MASK_GET);
    NULL_ARGS("fmi2GetBoolean");
    return get_values(inst, "fmi2GetBoolean", VAR_BOOL, vr, n, value);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         fmi2String value[])
{
    (void)value;
    INSTANCE(c, "fmi2GetString", MASK_GET);
    if (n == 0) return fmi2OK;
    return (fmi2Status)inst_error(inst, "fmi2GetString: this FMU has no String variables "
                                        "(value reference %u)", vr ? (unsigned)vr[0] : 0u);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real value[])
{
    INSTANCE(c, "fmi2SetReal", MASK_SET);
    NULL_ARGS("fmi2SetReal");
    return set_values(inst, "fmi2SetReal", VAR_REAL, vr, n, value);
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Integer value[])
{
    INSTANCE(c, "fmi2SetInteger", MASK_SET);
    NULL_ARGS("fmi2SetInteger");
    return set_values(inst, "fmi2SetInteger", VAR_INT, vr, n, value);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                          const fmi2Boolean value[])
{
    INSTANCE(c, "fmi2SetBoolean", MASK_SET);
    NULL_ARGS("fmi2SetBoolean");
    return set_values(inst, "fmi2SetBoolean", VAR_BOOL, vr, n, value);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                         const fmi2String value[])
{
    (void)value;
    INSTANCE(c, "fmi2SetString", MASK_SET);
    if (n == 0) return fmi2OK;
    return (fmi2Status)inst_error(inst, "fmi2SetString: this FMU has no String variables "
                                        "(value reference %u)", vr ? (unsigned)vr[0] : 0u);
}

/* ------------------------------------------------------------------ FMU states */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    INSTANCE(c, "fmi2GetFMUstate", MASK_STATE);
    return (fmi2Status)inst_get_state(inst, (fmu_state **)state);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state)
{
    INSTANCE(c, "fmi2SetFMUstate", MASK_STATE);
    return (fmi2Status)inst_set_state(inst, state);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state)
{
    INSTANCE(c, "fmi2FreeFMUstate", MASK_STATE);
    return (fmi2Status)inst_free_state(inst, (fmu_state **)state);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size)
{
    INSTANCE(c, "fmi2SerializedFMUstateSize", MASK_STATE);
    (void)state;
    if (!size) return (fmi2Status)inst_error(inst, "fmi2SerializedFMUstateSize: NULL size");
    *size = inst_serialized_size(inst);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size)
{
    INSTANCE(c, "fmi2SerializeFMUstate", MASK_STATE);
    return (fmi2Status)inst_serialize(inst, state, (unsigned char *)bytes, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size,
                                   fmi2FMUstate *state)
{
    INSTANCE(c, "fmi2DeSerializeFMUstate", MASK_STATE);
    return (fmi2Status)inst_deserialize(inst, (const unsigned char *)bytes, size,
                                        (fmu_state **)state);
}

/* ------------------------------------------------------------------ what is not provided */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                        const fmi2ValueReference z[], size_t nz,
                                        const fmi2Real dv[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    INSTANCE(c, "fmi2GetDirectionalDerivative", MASK_GET);
    return (fmi2Status)inst_error(inst, "fmi2GetDirectionalDerivative: not provided "
                                        "(providesDirectionalDerivative = false)");
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    INSTANCE(c, "fmi2SetRealInputDerivatives", MASK_SET);
    return (fmi2Status)inst_error(inst, "fmi2SetRealInputDerivatives: not provided "
                                        "(canInterpolateInputs = false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer order[], fmi2Real value[])
{
    (void)vr; (void)n; (void)order; (void)value;
    INSTANCE(c, "fmi2GetRealOutputDerivatives", MASK_GET);
    return (fmi2Status)inst_error(inst, "fmi2GetRealOutputDerivatives: not provided "
                                        "(maxOutputDerivativeOrder = 0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior)
{
    (void)no_set_prior;
    INSTANCE(c, "fmi2DoStep", MASK_DO_STEP);
    return (fmi2Status)inst_do_step(inst, t, h);
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    hemo_instance *inst = c;
    if (!inst) return fmi2Error;
    return (fmi2Status)inst_error(inst, "fmi2CancelStep: fmi2DoStep never returns fmi2Pending "
                                        "here, so there is no step to cancel");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    INSTANCE(c, "fmi2GetStatus", MASK_STATUS);
    (void)s;
    (void)value;
    return (fmi2Status)inst_error(inst, "fmi2GetStatus: no asynchronous step (fmi2DoStep never "
                                        "returns fmi2Pending)");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    INSTANCE(c, "fmi2GetRealStatus", MASK_STATUS);
    if (s == fmi2LastSuccessfulTime && value) {
        *value = inst->t;
        return fmi2OK;
    }
    return (fmi2Status)inst_error(inst, "fmi2GetRealStatus: only fmi2LastSuccessfulTime");
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s;
    (void)value;
    INSTANCE(c, "fmi2GetIntegerStatus", MASK_STATUS);
    return (fmi2Status)inst_error(inst, "fmi2GetIntegerStatus: no Integer status is provided");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    INSTANCE(c, "fmi2GetBooleanStatus", MASK_STATUS);
    if (s == fmi2Terminated && value) {
        *value = fmi2False; /* the FMU never asks to end the simulation */
        return fmi2OK;
    }
    return (fmi2Status)inst_error(inst, "fmi2GetBooleanStatus: only fmi2Terminated");
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s;
    (void)value;
    INSTANCE(c, "fmi2GetStringStatus", MASK_STATUS);
    return (fmi2Status)inst_error(inst, "fmi2GetStringStatus: no String status is provided");
}

/* ------------------------------------------------------------------ model exchange: not provided */
#define NO_MODEL_EXCHANGE(c, fn)                                                               \
    return (c) ? (fmi2Status)inst_error((hemo_instance *)(c), fn ": this FMU is for "           \
                                        "co-simulation only (no ModelExchange element)")       \
               : fmi2Error

fmi2Status fmi2EnterEventMode(fmi2Component c) { NO_MODEL_EXCHANGE(c, "fmi2EnterEventMode"); }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *info)
{ (void)info; NO_MODEL_EXCHANGE(c, "fmi2NewDiscreteStates"); }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { NO_MODEL_EXCHANGE(c, "fmi2EnterContinuousTimeMode"); }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean no_set, fmi2Boolean *enter,
                                       fmi2Boolean *terminate)
{ (void)no_set; (void)enter; (void)terminate; NO_MODEL_EXCHANGE(c, "fmi2CompletedIntegratorStep"); }
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { (void)t; NO_MODEL_EXCHANGE(c, "fmi2SetTime"); }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{ (void)x; (void)n; NO_MODEL_EXCHANGE(c, "fmi2SetContinuousStates"); }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t n)
{ (void)d; (void)n; NO_MODEL_EXCHANGE(c, "fmi2GetDerivatives"); }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t n)
{ (void)e; (void)n; NO_MODEL_EXCHANGE(c, "fmi2GetEventIndicators"); }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{ (void)x; (void)n; NO_MODEL_EXCHANGE(c, "fmi2GetContinuousStates"); }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{ (void)x; (void)n; NO_MODEL_EXCHANGE(c, "fmi2GetNominalsOfContinuousStates"); }
