/* A plain C host of FMI 2.0 co-simulation FMUs, for the tests (Linux with gcc, Windows with
 * mingw-w64 under wine): no Python anywhere.
 *
 *   fmi2_host run LIBRARY RESOURCE_URI GUID STEPS H VR_IN VALUE_IN VR_OUT...
 *       instantiate, initialise, then STEPS steps of H with input VR_IN held at VALUE_IN
 *       (VR_IN < 0: none); after each step one line of the Real outputs VR_OUT (%.17g).
 *       Half-way it gets, serialises and de-serialises the state, steps 3 times, restores
 *       the de-serialised state and goes on: the printed run must equal an unbroken one.
 *   fmi2_host conformance LIBRARY RESOURCE_URI GUID VR_REAL_OUTPUT VR_FIXED_PARAMETER
 *       every call sequence FMI forbids, and the others a host must be able to rely on;
 *       prints "ok <what>" or "FAIL <what>" per check, exits 1 on any failure.
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define LOAD(p) ((void *)LoadLibraryA(p))
#define SYM(h, n) ((void *)GetProcAddress((HMODULE)(h), n))
#define CLOSE(h) FreeLibrary((HMODULE)(h))
#else
#include <dlfcn.h>
#define LOAD(p) dlopen(p, RTLD_NOW | RTLD_LOCAL)
#define SYM(h, n) dlsym(h, n)
#define CLOSE(h) dlclose(h)
#endif

#include "fmi2Functions.h"

static int quiet_errors = 0;
static int errors_logged = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    (void)env;
    if (status >= fmi2Error) errors_logged++;
    if (!quiet_errors) fprintf(stderr, "[%d] %s %s: %s\n", (int)status, name, category, message);
}

typedef struct api {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *ser_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2SetDebugLoggingTYPE *debug_logging;
} api;

static void *must(void *lib, const char *name)
{
    void *f = SYM(lib, name);
    if (!f) {
        fprintf(stderr, "fmi2_host: %s not exported\n", name);
        exit(2);
    }
    return f;
}

static void load(api *a, void *lib)
{
    a->instantiate = (fmi2InstantiateTYPE *)must(lib, "fmi2Instantiate");
    a->free_instance = (fmi2FreeInstanceTYPE *)must(lib, "fmi2FreeInstance");
    a->setup = (fmi2SetupExperimentTYPE *)must(lib, "fmi2SetupExperiment");
    a->enter = (fmi2EnterInitializationModeTYPE *)must(lib, "fmi2EnterInitializationMode");
    a->exit_init = (fmi2ExitInitializationModeTYPE *)must(lib, "fmi2ExitInitializationMode");
    a->terminate = (fmi2TerminateTYPE *)must(lib, "fmi2Terminate");
    a->reset = (fmi2ResetTYPE *)must(lib, "fmi2Reset");
    a->get_real = (fmi2GetRealTYPE *)must(lib, "fmi2GetReal");
    a->set_real = (fmi2SetRealTYPE *)must(lib, "fmi2SetReal");
    a->do_step = (fmi2DoStepTYPE *)must(lib, "fmi2DoStep");
    a->get_state = (fmi2GetFMUstateTYPE *)must(lib, "fmi2GetFMUstate");
    a->set_state = (fmi2SetFMUstateTYPE *)must(lib, "fmi2SetFMUstate");
    a->free_state = (fmi2FreeFMUstateTYPE *)must(lib, "fmi2FreeFMUstate");
    a->ser_size = (fmi2SerializedFMUstateSizeTYPE *)must(lib, "fmi2SerializedFMUstateSize");
    a->serialize = (fmi2SerializeFMUstateTYPE *)must(lib, "fmi2SerializeFMUstate");
    a->deserialize = (fmi2DeSerializeFMUstateTYPE *)must(lib, "fmi2DeSerializeFMUstate");
    a->debug_logging = (fmi2SetDebugLoggingTYPE *)must(lib, "fmi2SetDebugLogging");
}

static const fmi2CallbackFunctions CALLBACKS = {logger, calloc, free, NULL, NULL};

static int run(api *a, int argc, char **argv)
{
    const char *uri = argv[3], *guid = argv[4];
    int steps = atoi(argv[5]);
    double h = atof(argv[6]);
    long vr_in = atol(argv[7]);
    double value_in = atof(argv[8]);
    int n_out = argc - 9;
    fmi2ValueReference *out = calloc((size_t)n_out + 1, sizeof *out);
    double *val = calloc((size_t)n_out + 1, sizeof *val);
    for (int k = 0; k < n_out; k++) out[k] = (fmi2ValueReference)atol(argv[9 + k]);
    fmi2Component c = a->instantiate("host", fmi2CoSimulation, guid, uri, &CALLBACKS, fmi2False,
                                     fmi2False);
    if (!c) return 1;
    if (a->setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) || a->enter(c) || a->exit_init(c))
        return 1;
    double t = 0.0;
    for (int s = 0; s < steps; s++) {
        if (vr_in >= 0) {
            fmi2ValueReference r = (fmi2ValueReference)vr_in;
            if (a->set_real(c, &r, 1, &value_in)) return 1;
        }
        if (s == steps / 2) { /* the state through bytes and back, three steps rolled back */
            fmi2FMUstate st = NULL, back = NULL;
            size_t size = 0;
            if (a->get_state(c, &st) || a->ser_size(c, st, &size)) return 1;
            fmi2Byte *bytes = malloc(size);
            if (a->serialize(c, st, bytes, size) || a->deserialize(c, bytes, size, &back)) return 1;
            for (int k = 0; k < 3; k++)
                if (a->do_step(c, t + k * h, h, fmi2True)) return 1;
            if (a->set_state(c, back) || a->free_state(c, &back) || a->free_state(c, &st)) return 1;
            free(bytes);
        }
        if (a->do_step(c, t, h, fmi2True) != fmi2OK) return 1;
        t += h;
        if (a->get_real(c, out, (size_t)n_out, val)) return 1;
        for (int k = 0; k < n_out; k++) printf(k ? " %.17g" : "%.17g", val[k]);
        printf("\n");
    }
    a->terminate(c);
    a->free_instance(c);
    free(out);
    free(val);
    return 0;
}

static int failures = 0;
static void check(int ok, const char *what)
{
    printf("%s %s\n", ok ? "ok" : "FAIL", what);
    if (!ok) failures++;
}

/* a call that must be refused with fmi2Error and a logged reason */
#define REFUSED(call, what)                                              \
    do {                                                                 \
        int before = errors_logged;                                      \
        fmi2Status s_ = (call);                                          \
        check(s_ == fmi2Error && errors_logged > before, what);          \
    } while (0)

static int conformance(api *a, char **argv)
{
    const char *uri = argv[3], *guid = argv[4];
    fmi2ValueReference out = (fmi2ValueReference)atol(argv[5]);
    fmi2ValueReference fixed = (fmi2ValueReference)atol(argv[6]);
    fmi2ValueReference unknown = 999999;
    double v = 0.0, one = 1.0;
    quiet_errors = 1;
    int before = errors_logged;
    check(a->instantiate("x", fmi2CoSimulation, "{wrong}", uri, &CALLBACKS, 0, 0) == NULL &&
              errors_logged > before, "a wrong GUID is refused at instantiate");
    check(a->instantiate("x", fmi2ModelExchange, guid, uri, &CALLBACKS, 0, 0) == NULL,
          "model exchange is refused");
    check(a->instantiate("x", fmi2CoSimulation, guid, "file:///no/such/folder", &CALLBACKS, 0,
                         0) == NULL, "a missing resources folder is refused");
    fmi2Component c = a->instantiate("x", fmi2CoSimulation, guid, uri, &CALLBACKS, 0, 0);
    check(c != NULL, "instantiate");
    if (!c) return 1;
    REFUSED(a->do_step(c, 0.0, 1e-3, 1), "fmi2DoStep before initialisation");
    REFUSED(a->get_real(c, &out, 1, &v), "fmi2GetReal in state instantiated");
    REFUSED(a->exit_init(c), "fmi2ExitInitializationMode before Enter");
    REFUSED(a->terminate(c), "fmi2Terminate before initialisation");
    const char *bad_cat[] = {"noSuchCategory"};
    REFUSED(a->debug_logging(c, 1, 1, bad_cat), "an unknown log category");
    const char *good_cat[] = {"logStatusError"};
    check(a->debug_logging(c, 1, 1, good_cat) == fmi2OK, "a declared log category");
    check(a->setup(c, 0, 0.0, 0.0, 0, 0.0) == fmi2OK, "fmi2SetupExperiment");
    check(a->enter(c) == fmi2OK, "fmi2EnterInitializationMode");
    REFUSED(a->setup(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment in initialization mode");
    REFUSED(a->do_step(c, 0.0, 1e-3, 1), "fmi2DoStep in initialization mode");
    check(a->get_real(c, &out, 1, &v) == fmi2OK, "fmi2GetReal in initialization mode");
    check(a->exit_init(c) == fmi2OK, "fmi2ExitInitializationMode");
    REFUSED(a->set_real(c, &out, 1, &one), "setting an output");
    REFUSED(a->set_real(c, &fixed, 1, &one), "setting a fixed parameter after initialisation");
    REFUSED(a->get_real(c, &unknown, 1, &v), "an unknown value reference");
    check(a->do_step(c, 0.0, 1e-3, 1) == fmi2OK,
          "the instance steps after refused calls (they did not poison it)");
    REFUSED(a->do_step(c, 0.5, 1e-3, 1), "fmi2DoStep at another time than the FMU's");
    fmi2FMUstate st = NULL, st2 = NULL;
    check(a->get_state(c, &st) == fmi2OK, "fmi2GetFMUstate");
    check(a->get_state(c, &st2) == fmi2OK, "a second FMU state (left for FreeInstance to free)");
    size_t size = 0;
    check(a->ser_size(c, st, &size) == fmi2OK && size > 40, "fmi2SerializedFMUstateSize");
    fmi2Byte *bytes = malloc(size);
    check(a->serialize(c, st, bytes, size) == fmi2OK, "fmi2SerializeFMUstate");
    bytes[size / 2] ^= 1;
    fmi2FMUstate bad = NULL;
    REFUSED(a->deserialize(c, bytes, size, &bad), "a damaged serialised state");
    REFUSED(a->deserialize(c, bytes, size - 8, &bad), "a truncated serialised state");
    bytes[size / 2] ^= 1;
    check(a->deserialize(c, bytes, size, &bad) == fmi2OK, "the intact serialised state");
    check(a->free_state(c, &bad) == fmi2OK && bad == NULL, "fmi2FreeFMUstate");
    free(bytes);
    check(a->terminate(c) == fmi2OK, "fmi2Terminate");
    REFUSED(a->do_step(c, 1e-3, 1e-3, 1), "fmi2DoStep after fmi2Terminate");
    check(a->set_state(c, st) == fmi2OK, "fmi2SetFMUstate after terminate");
    check(a->do_step(c, 1e-3, 1e-3, 1) == fmi2OK, "a step after restoring a state");
    check(a->reset(c) == fmi2OK, "fmi2Reset");
    REFUSED(a->do_step(c, 0.0, 1e-3, 1), "fmi2DoStep after fmi2Reset (instantiated again)");
    check(a->setup(c, 0, 0.0, 0.0, 0, 0.0) == fmi2OK && a->enter(c) == fmi2OK &&
              a->exit_init(c) == fmi2OK && a->do_step(c, 0.0, 1e-3, 1) == fmi2OK,
          "a second run after fmi2Reset");
    a->free_instance(c); /* st and st2 are still allocated: freed with the instance */
    fmi2Component d = a->instantiate("y", fmi2CoSimulation, guid, uri, &CALLBACKS, 0, 0);
    a->free_instance(d); /* freed right after instantiate */
    a->free_instance(NULL);
    return failures ? 1 : 0;
}

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: see the comment at the top of fmi2_host.c\n");
        return 2;
    }
    void *lib = LOAD(argv[2]);
    if (!lib) {
        fprintf(stderr, "fmi2_host: cannot load %s\n", argv[2]);
        return 2;
    }
    api a;
    load(&a, lib);
    int rc = 2;
    if (strcmp(argv[1], "run") == 0 && argc >= 9) rc = run(&a, argc, argv);
    else if (strcmp(argv[1], "conformance") == 0 && argc >= 7) rc = conformance(&a, argv);
    CLOSE(lib);
    return rc;
}
