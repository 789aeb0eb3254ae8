/* The part of CPython's C API this library calls, resolved at run time.
 *
 * The library is not linked against libpython: a host without Python (a C++ master)
 * could not even load it then.  Every function is looked up with dlsym, either in the
 * process (a Python host, or a libpython loaded earlier) or in a libpython this library
 * loads itself.  Only functions of CPython's limited API are used, with PyObject kept
 * opaque, so one binary serves every CPython 3.8 - 3.13 the host or the build has. */
#ifndef FMI2_PYTHON_RUNTIME_H
#define FMI2_PYTHON_RUNTIME_H

#include <stddef.h>
#include <wchar.h>

typedef struct PyObjectOpaque PyObject;
typedef int PyGILState;

typedef struct {
    int (*IsInitialized)(void);
    void (*InitializeEx)(int);
    void *(*Eval_SaveThread)(void);
    PyGILState (*GILState_Ensure)(void);
    void (*GILState_Release)(PyGILState);
    void (*IncRef)(PyObject *);
    void (*DecRef)(PyObject *);
    PyObject *(*Err_Occurred)(void);
    void (*Err_Fetch)(PyObject **, PyObject **, PyObject **);
    void (*Err_NormalizeException)(PyObject **, PyObject **, PyObject **);
    void (*Err_Clear)(void);
    void (*Err_SetInterrupt)(void);
    int (*Exception_SetTraceback)(PyObject *, PyObject *);
    PyObject *None;
    PyObject *(*CompileString)(const char *, const char *, int);
    PyObject *(*Eval_EvalCode)(PyObject *, PyObject *, PyObject *);
    PyObject *(*Import_ImportModule)(const char *);
    PyObject *(*Dict_New)(void);
    int (*Dict_SetItemString)(PyObject *, const char *, PyObject *);
    PyObject *(*Dict_GetItemString)(PyObject *, const char *);
    PyObject *(*Object_GetAttrString)(PyObject *, const char *);
    PyObject *(*Object_CallMethod)(PyObject *, const char *, const char *, ...);
    PyObject *(*Object_CallFunction)(PyObject *, const char *, ...);
    int (*Object_IsTrue)(PyObject *);
    PyObject *(*Unicode_FromString)(const char *);
    PyObject *(*Unicode_DecodeFSDefault)(const char *);
    const char *(*Unicode_AsUTF8)(PyObject *);
    PyObject *(*Long_FromLong)(long);
    PyObject *(*Long_FromUnsignedLong)(unsigned long);
    long (*Long_AsLong)(PyObject *);
    PyObject *(*Float_FromDouble)(double);
    double (*Float_AsDouble)(PyObject *);
    PyObject *(*Bool_FromLong)(long);
    PyObject *(*List_New)(ptrdiff_t);
    int (*List_SetItem)(PyObject *, ptrdiff_t, PyObject *);
    ptrdiff_t (*Sequence_Size)(PyObject *);
    PyObject *(*Sequence_GetItem)(PyObject *, ptrdiff_t);
    PyObject *(*Bytes_FromStringAndSize)(const char *, ptrdiff_t);
    int (*Bytes_AsStringAndSize)(PyObject *, char **, ptrdiff_t *);
    /* optional: absent in some versions (NULL then) */
    int (*IsFinalizing)(void);
    void (*SetPythonHome)(const wchar_t *);
    wchar_t *(*DecodeLocale)(const char *, size_t *);
    const char *(*GetVersion)(void);
} PythonApi;

/* What the FMU's resources/python_runtime.txt recorded about the Python that built it. */
typedef struct {
    char version[16];       /* "3.11" */
    char libpython[4096];   /* absolute path of its shared libpython, "" if static */
    char home[4096];        /* sys.base_prefix */
    char executable[4096];  /* sys.executable */
    char sites[4][4096];    /* its site-packages directories */
    int n_sites;
} BuildPython;

/* Fills *rt from <resources>/python_runtime.txt; a missing file leaves it empty (returns 0). */
int read_build_python(const char *resources, BuildPython *rt);

/* Makes the API usable: finds the interpreter in the process or loads libpython, and
 * initialises it if nobody has.  On failure returns NULL and writes why (and the fix)
 * into why[why_size].  Thread-safe; the work is done once per loaded copy. */
const PythonApi *python_runtime(const BuildPython *rt, char *why, size_t why_size);

/* Whether this copy of the library initialised the interpreter (then the build's
 * site-packages belong on sys.path; a Python host has its own). */
int python_embedded_by_us(void);

/* Whether the interpreter can still run code (not finalised, not finalising). */
int python_alive(const PythonApi *api);

#endif
