/* A bare FMI 2.0 co-simulation host in C (no Python in the process until the FMU starts
 * one): tests/test_native_fmu_c_host.py compiles it and runs it with a controlled
 * environment.
 *
 * Usage: c_fmu_host FMU_DIR [VR ...]
 * Loads FMU_DIR/binaries/linux64/<the one .so>, instantiates with logging on (every
 * message printed as "LOG|status|category|text"), initialises, does two steps of 1 ms,
 * prints "REAL|vr|value" for each value reference given, frees the instance and prints
 * "DONE".  Exit status: 0 all well, 2 fmi2Instantiate returned NULL, 3 a call failed,
 * 4 the library could not be loaded.
 */
#define _GNU_SOURCE
#include <dirent.h>
#include <dlfcn.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *fmi2Component;
typedef void (*Logger)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    Logger logger;
    void *allocate;
    void *free;
    void *step_finished;
    void *environment;
} Callbacks;

typedef fmi2Component (*InstantiateFn)(const char *, int, const char *, const char *, const Callbacks *, int, int);
typedef void (*FreeFn)(fmi2Component);
typedef int (*SetupFn)(fmi2Component, int, double, double, int, double);
typedef int (*ModeFn)(fmi2Component);
typedef int (*StepFn)(fmi2Component, double, double, int);
typedef int (*GetRealFn)(fmi2Component, const unsigned *, size_t, double *);

static void logger(void *env, const char *name, int status, const char *category, const char *message, ...)
{
    (void)env, (void)name;
    printf("LOG|%d|%s|%s\n", status, category ? category : "", message ? message : "");
    fflush(stdout);
}

static void *symbol(void *lib, const char *name)
{
    void *f = dlsym(lib, name);
    if (!f) {
        printf("NOSYMBOL|%s\n", name);
        exit(4);
    }
    return f;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s FMU_DIR [VR ...]\n", argv[0]);
        return 64;
    }
    char folder[PATH_MAX], library[PATH_MAX + 300] = "", uri[PATH_MAX + 32];
    if (!realpath(argv[1], folder)) {
        perror(argv[1]);
        return 4;
    }
    char binaries[PATH_MAX + 32];
    snprintf(binaries, sizeof binaries, "%s/binaries/linux64", folder);
    DIR *dir = opendir(binaries);
    for (struct dirent *e; dir && (e = readdir(dir));) {
        size_t n = strlen(e->d_name);
        if (n > 3 && strcmp(e->d_name + n - 3, ".so") == 0)
            snprintf(library, sizeof library, "%s/%s", binaries, e->d_name);
    }
    if (dir)
        closedir(dir);
    void *lib = library[0] ? dlopen(library, RTLD_NOW | RTLD_LOCAL) : NULL;
    if (!lib) {
        printf("NOLIBRARY|%s\n", library[0] ? dlerror() : binaries);
        return 4;
    }
    /* a plain path with no character that needs %-encoding in the tests' folders */
    snprintf(uri, sizeof uri, "file://%s/resources", folder);
    InstantiateFn instantiate = (InstantiateFn)symbol(lib, "fmi2Instantiate");
    FreeFn free_instance = (FreeFn)symbol(lib, "fmi2FreeInstance");
    SetupFn setup = (SetupFn)symbol(lib, "fmi2SetupExperiment");
    ModeFn enter = (ModeFn)symbol(lib, "fmi2EnterInitializationMode");
    ModeFn leave = (ModeFn)symbol(lib, "fmi2ExitInitializationMode");
    StepFn step = (StepFn)symbol(lib, "fmi2DoStep");
    GetRealFn get_real = (GetRealFn)symbol(lib, "fmi2GetReal");
    ModeFn terminate = (ModeFn)symbol(lib, "fmi2Terminate");

    Callbacks callbacks = {logger, NULL, NULL, NULL, NULL};
    fmi2Component c = instantiate("c-host", 1 /* fmi2CoSimulation */, "", uri, &callbacks, 0, 1);
    if (!c) {
        printf("INSTANTIATE|NULL\n");
        return 2;
    }
    printf("INSTANTIATE|OK\n");
    int status = setup(c, 0, 0.0, 0.0, 0, 0.0);
    status = status ? status : enter(c);
    status = status ? status : leave(c);
    status = status ? status : step(c, 0.0, 1e-3, 1);
    status = status ? status : step(c, 1e-3, 1e-3, 1);
    for (int i = 2; status == 0 && i < argc; ++i) {
        unsigned vr = (unsigned)strtoul(argv[i], NULL, 10);
        double value = 0.0;
        status = get_real(c, &vr, 1, &value);
        printf("REAL|%u|%.17g\n", vr, value);
    }
    status = status ? status : terminate(c);
    free_instance(c);
    printf("DONE|%d\n", status);
    return status ? 3 : 0;
}
