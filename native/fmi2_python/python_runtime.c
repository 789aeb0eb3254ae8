/* Finding, loading and starting CPython for the FMU (see python_runtime.h). */
#define _GNU_SOURCE
#include "python_runtime.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <dirent.h>
#include <sys/stat.h>

/* The oldest versions of glibc's loader functions: the binary then loads on any glibc
 * since 2.14 (the build machine's newer default versions would demand glibc 2.34). */
__asm__(".symver dlopen,dlopen@GLIBC_2.2.5");
__asm__(".symver dlsym,dlsym@GLIBC_2.2.5");
__asm__(".symver dlerror,dlerror@GLIBC_2.2.5");
__asm__(".symver dladdr,dladdr@GLIBC_2.2.5");

static pthread_mutex_t runtime_lock = PTHREAD_MUTEX_INITIALIZER;
static PythonApi api;
static int api_ready;
static int embedded;
static char loaded_libpython[4096]; /* the file of the libpython this library loaded, "" if none */

/* ------------------------------------------------------------ the recorded build Python */
static void strip_line(char *s)
{
    size_t n = strlen(s);
    while (n > 0 && (s[n - 1] == '\n' || s[n - 1] == '\r'))
        s[--n] = '\0';
}

static void copy_value(char *dest, size_t size, const char *value)
{
    snprintf(dest, size, "%s", value);
}

static void take_record(BuildPython *rt, const char *key, const char *value)
{
    if (strcmp(key, "version") == 0)
        copy_value(rt->version, sizeof rt->version, value);
    else if (strcmp(key, "libpython") == 0)
        copy_value(rt->libpython, sizeof rt->libpython, value);
    else if (strcmp(key, "home") == 0)
        copy_value(rt->home, sizeof rt->home, value);
    else if (strcmp(key, "executable") == 0)
        copy_value(rt->executable, sizeof rt->executable, value);
    else if (strcmp(key, "site") == 0 && rt->n_sites < 4)
        copy_value(rt->sites[rt->n_sites++], sizeof rt->sites[0], value);
}

int read_build_python(const char *resources, BuildPython *rt)
{
    memset(rt, 0, sizeof *rt);
    char path[4200];
    snprintf(path, sizeof path, "%s/python_runtime.txt", resources);
    FILE *f = fopen(path, "r");
    if (!f)
        return 0;
    char line[4200];
    while (fgets(line, sizeof line, f)) {
        strip_line(line);
        char *eq = strchr(line, '=');
        if (line[0] == '#' || !eq)
            continue;
        *eq = '\0';
        take_record(rt, line, eq + 1);
    }
    fclose(f);
    return 1;
}

/* ------------------------------------------------------------ symbol lookup */
static int resolve_all(void *handle, const char **missing)
{
#define NEED(field, name)                                   \
    do {                                                    \
        *(void **)(&api.field) = dlsym(handle, name);       \
        if (!api.field) {                                   \
            *missing = name;                                \
            return 0;                                       \
        }                                                   \
    } while (0)
#define MAY(field, name) (*(void **)(&api.field) = dlsym(handle, name))
    NEED(IsInitialized, "Py_IsInitialized");
    NEED(InitializeEx, "Py_InitializeEx");
    NEED(Eval_SaveThread, "PyEval_SaveThread");
    NEED(GILState_Ensure, "PyGILState_Ensure");
    NEED(GILState_Release, "PyGILState_Release");
    NEED(IncRef, "Py_IncRef");
    NEED(DecRef, "Py_DecRef");
    NEED(Err_Occurred, "PyErr_Occurred");
    NEED(Err_Fetch, "PyErr_Fetch");
    NEED(Err_NormalizeException, "PyErr_NormalizeException");
    NEED(Err_Clear, "PyErr_Clear");
    NEED(Err_SetInterrupt, "PyErr_SetInterrupt");
    NEED(Exception_SetTraceback, "PyException_SetTraceback");
    NEED(None, "_Py_NoneStruct");
    NEED(CompileString, "Py_CompileString");
    NEED(Eval_EvalCode, "PyEval_EvalCode");
    NEED(Import_ImportModule, "PyImport_ImportModule");
    NEED(Dict_New, "PyDict_New");
    NEED(Dict_SetItemString, "PyDict_SetItemString");
    NEED(Dict_GetItemString, "PyDict_GetItemString");
    NEED(Object_GetAttrString, "PyObject_GetAttrString");
    NEED(Object_CallMethod, "PyObject_CallMethod");
    NEED(Object_CallFunction, "PyObject_CallFunction");
    NEED(Object_IsTrue, "PyObject_IsTrue");
    NEED(Unicode_FromString, "PyUnicode_FromString");
    NEED(Unicode_DecodeFSDefault, "PyUnicode_DecodeFSDefault");
    NEED(Unicode_AsUTF8, "PyUnicode_AsUTF8");
    NEED(Long_FromLong, "PyLong_FromLong");
    NEED(Long_FromUnsignedLong, "PyLong_FromUnsignedLong");
    NEED(Long_AsLong, "PyLong_AsLong");
    NEED(Float_FromDouble, "PyFloat_FromDouble");
    NEED(Float_AsDouble, "PyFloat_AsDouble");
    NEED(Bool_FromLong, "PyBool_FromLong");
    NEED(List_New, "PyList_New");
    NEED(List_SetItem, "PyList_SetItem");
    NEED(Sequence_Size, "PySequence_Size");
    NEED(Sequence_GetItem, "PySequence_GetItem");
    NEED(Bytes_FromStringAndSize, "PyBytes_FromStringAndSize");
    NEED(Bytes_AsStringAndSize, "PyBytes_AsStringAndSize");
    if (!MAY(IsFinalizing, "Py_IsFinalizing"))
        MAY(IsFinalizing, "_Py_IsFinalizing");
    MAY(SetPythonHome, "Py_SetPythonHome");
    MAY(DecodeLocale, "Py_DecodeLocale");
    MAY(GetVersion, "Py_GetVersion");
#undef NEED
#undef MAY
    return 1;
}

/* ------------------------------------------------------------ loading libpython */
static void add_candidate(const char **list, int *n, const char *path)
{
    if (path && path[0] && *n < 24)
        list[(*n)++] = path;
}

/* The libraries to try, most specific first: an explicit override, the build's
 * libpython, the build's version by soname, then any CPython 3 the loader finds. */
static int libpython_candidates(const BuildPython *rt, const char **list, char names[][40])
{
    int n = 0;
    add_candidate(list, &n, getenv("HEMO_FMU_LIBPYTHON"));
    add_candidate(list, &n, rt->libpython);
    int k = 0;
    if (rt->version[0]) {
        snprintf(names[k], 40, "libpython%s.so.1.0", rt->version);
        add_candidate(list, &n, names[k++]);
        snprintf(names[k], 40, "libpython%s.so", rt->version);
        add_candidate(list, &n, names[k++]);
    }
    for (int minor = 13; minor >= 8; --minor) {
        snprintf(names[k], 40, "libpython3.%d.so.1.0", minor);
        add_candidate(list, &n, names[k++]);
    }
    add_candidate(list, &n, "libpython3.so");
    return n;
}

/* Loads libpython with RTLD_GLOBAL: extension modules (numpy, numba) resolve the C API
 * against the global scope, so a local load would break their import. */
static void *load_libpython(const BuildPython *rt, char *why, size_t why_size)
{
    const char *list[24];
    char names[12][40];
    int n = libpython_candidates(rt, list, names);
    char first_error[512] = "";
    for (int i = 0; i < n; ++i) {
        void *handle = dlopen(list[i], RTLD_NOW | RTLD_GLOBAL);
        if (handle) {
            /* the file really loaded (a soname is found on the loader's path): dladdr of
             * one of its symbols names it */
            Dl_info info;
            void *symbol = dlsym(handle, "Py_IsInitialized");
            const char *file = symbol && dladdr(symbol, &info) && info.dli_fname ? info.dli_fname : list[i];
            snprintf(loaded_libpython, sizeof loaded_libpython, "%s", file);
            return handle;
        }
        if (!first_error[0])
            snprintf(first_error, sizeof first_error, "%s", dlerror());
    }
    snprintf(why, why_size,
             "no Python runtime: the host has not loaded Python and no libpython could be loaded "
             "(first tried '%s': %s). Fix: set HEMO_FMU_LIBPYTHON to the path of a shared "
             "libpython%s (e.g. from `python3 -c \"import sysconfig as s; print(s.get_config_var('LIBDIR'))\"`)",
             n ? list[0] : "?", first_error[0] ? first_error : "not found",
             rt->version[0] ? rt->version : "3.x");
    return NULL;
}

/* ------------------------------------------------------------ starting the interpreter */
static int is_directory(const char *path)
{
    DIR *dir = path[0] ? opendir(path) : NULL;
    if (dir)
        closedir(dir);
    return dir != NULL;
}

/* Whether two paths name one file (a symlink, another spelling): compared as files,
 * never as pointers or strings. */
static int same_file(const char *a, const char *b)
{
    struct stat sa, sb;
    return a[0] && b[0] && stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev
           && sa.st_ino == sb.st_ino;
}

/* "3.11" of the loaded libpython (Py_GetVersion may be called before initialisation). */
static void loaded_version(char *out, size_t size)
{
    out[0] = '\0';
    const char *v = api.GetVersion ? api.GetVersion() : NULL;
    int major = 0, minor = 0;
    if (v && sscanf(v, "%d.%d", &major, &minor) == 2)
        snprintf(out, size, "%d.%d", major, minor);
}

/* Whether folder is the home of a Python `version`: it holds lib/python<version>/os.py. */
static int is_home_of(const char *folder, const char *version)
{
    char landmark[4200];
    struct stat st;
    snprintf(landmark, sizeof landmark, "%s/lib/python%s/os.py", folder, version);
    return folder[0] && version[0] && stat(landmark, &st) == 0 && S_ISREG(st.st_mode);
}

/* The installation the loaded libpython belongs to: the nearest folder above the
 * library's that holds lib/python<version>/os.py (<home>/lib/libpython3.11.so.1.0,
 * Debian's /usr/lib/x86_64-linux-gnu/libpython3.11.so.1.0 with home /usr). */
static int home_of_library(const char *library, const char *version, char *home, size_t size)
{
    snprintf(home, size, "%s", library);
    for (char *slash = strrchr(home, '/'); slash; slash = strrchr(home, '/')) {
        *slash = '\0';
        if (home[0] && is_home_of(home, version))
            return 1;
    }
    return 0;
}

/* The home of an interpreter we start, unless the user chose one (PYTHONHOME): the
 * recorded sys.base_prefix when the loaded libpython is the recorded file (whatever path
 * named it: HEMO_FMU_LIBPYTHON, a symlink, the soname), else the installation the loaded
 * libpython sits in.  Without a home CPython derives one from the first `python3` on
 * PATH, and a wrong one makes Py_InitializeEx abort the process (or find a foreign
 * standard library).  Python keeps the pointer, so the decoded string lives for the
 * process. */
static void set_home(const BuildPython *rt)
{
    if (getenv("PYTHONHOME") || !loaded_libpython[0] || !api.SetPythonHome || !api.DecodeLocale)
        return;
    char version[16], derived[4096];
    loaded_version(version, sizeof version);
    const char *home = NULL;
    if (same_file(loaded_libpython, rt->libpython) && is_directory(rt->home))
        home = rt->home;
    else if (home_of_library(loaded_libpython, version, derived, sizeof derived))
        home = derived;
    wchar_t *wide = home ? api.DecodeLocale(home, NULL) : NULL;
    if (wide)
        api.SetPythonHome(wide);
}

/* Starts CPython without its signal handlers (the host owns SIGINT) and releases the
 * GIL, so that every later call, from any thread, takes it with PyGILState_Ensure.
 * The interpreter is never finalised: see README.md in this folder. */
static int start_interpreter(const BuildPython *rt, char *why, size_t why_size)
{
    set_home(rt);
    api.InitializeEx(0);
    if (!api.IsInitialized()) {
        snprintf(why, why_size, "Py_InitializeEx failed. Fix: check PYTHONHOME/PYTHONPATH");
        return 0;
    }
    api.Eval_SaveThread();
    embedded = 1;
    return 1;
}

static int bind_api(const BuildPython *rt, char *why, size_t why_size)
{
    void *handle = RTLD_DEFAULT;
    if (!dlsym(RTLD_DEFAULT, "Py_IsInitialized")) {
        handle = load_libpython(rt, why, why_size);
        if (!handle)
            return 0;
    }
    const char *missing = NULL;
    if (!resolve_all(handle, &missing)) {
        snprintf(why, why_size, "the Python runtime lacks %s (not CPython >= 3.8?). "
                 "Fix: set HEMO_FMU_LIBPYTHON to a CPython 3.8+ libpython", missing);
        return 0;
    }
    return 1;
}

const PythonApi *python_runtime(const BuildPython *rt, char *why, size_t why_size)
{
    pthread_mutex_lock(&runtime_lock);
    int ok = api_ready;
    if (!ok) {
        ok = bind_api(rt, why, why_size);
        if (ok && !api.IsInitialized())
            ok = start_interpreter(rt, why, why_size);
        api_ready = ok;
    }
    pthread_mutex_unlock(&runtime_lock);
    return ok ? &api : NULL;
}

int python_embedded_by_us(void)
{
    return embedded;
}

int python_alive(const PythonApi *a)
{
    return a && a->IsInitialized() && !(a->IsFinalizing && a->IsFinalizing());
}
