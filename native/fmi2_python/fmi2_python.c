/* FMI 2.0 co-simulation entry points that run a pythonfmu slave (an Fmi2Slave subclass
 * named by resources/slavemodule.txt) in CPython.
 *
 * The rules this file keeps (each one a crash of the wrapper it replaces):
 *  - no exit-time hook: nothing runs at library unload or process exit, and the
 *    interpreter is never finalised by us (python_runtime.c);
 *  - a Python exception becomes fmi2Error with its message, once; the instance keeps its
 *    references until fmi2FreeInstance, which releases each exactly once;
 *  - the host's logger callback is copied into the instance, and queued messages are
 *    forwarded before the slave is released, so nothing logs through freed memory;
 *  - Python references are owned explicitly: every new reference is released once,
 *    borrowed ones never;
 *  - the resource URI is fully percent-decoded (resource_uri.c);
 *  - every failure before the slave exists returns NULL from fmi2Instantiate with a
 *    logged reason.
 */
#define _GNU_SOURCE
#include "fmi2_types.h"
#include "python_runtime.h"
#include "resource_uri.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EXPORT __attribute__((visibility("default")))

/* bootstrap.py, linked in verbatim as a NUL-terminated string */
extern const char fmi2_python_bootstrap[];
__asm__(".section .rodata\n"
        ".type fmi2_python_bootstrap, @object\n"
        "fmi2_python_bootstrap:\n"
        ".incbin \"bootstrap.py\"\n"
        ".byte 0\n"
        ".previous\n");

typedef enum { MODE_INSTANTIATED, MODE_INITIALIZING, MODE_STEPPING, MODE_TERMINATED, MODE_ERROR, MODE_FATAL } Mode;

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    char *name;
    char resources[4096];
    int visible;
    int logging_on;
    char **categories;
    size_t n_categories;
    Mode mode;
    Mode mode_before_error;
    const PythonApi *py;
    PyObject *slave_class;
    PyObject *slave;
    PyObject *queue;
    PyObject **strings; /* the str objects whose UTF-8 buffers fmi2GetString returned */
    size_t n_strings;
    double last_successful_time;
    int wants_to_terminate;
} Instance;

#define STATE_MAGIC 0x464d5553u

typedef struct {
    unsigned magic;
    PyObject *value; /* what the slave's _get_fmu_state returned */
    PyObject *bytes; /* its serialisation, cached between ...Size and Serialize... */
} State;

static PyObject *helpers; /* bootstrap.py's namespace, one per loaded copy */

/* ------------------------------------------------------------ logging */
static int category_enabled(const Instance *c, fmi2Status status, const char *category)
{
    if (status >= fmi2Error)
        return 1; /* errors reach the host even with logging off, as the FMI standard allows */
    if (!c->logging_on)
        return 0;
    if (c->n_categories == 0)
        return 1;
    for (size_t i = 0; i < c->n_categories; ++i)
        if (category && strcmp(c->categories[i], category) == 0)
            return 1;
    return 0;
}

/* The logger's message is a printf format for some hosts: every '%' is doubled, so a
 * path with '%' in it cannot be read as a conversion (a host that prints the text
 * as it is shows "%%"). */
static void escape_percent(const char *in, char *out, size_t size)
{
    size_t n = 0;
    for (; *in && n + 2 < size; ++in) {
        if (*in == '%')
            out[n++] = '%';
        out[n++] = *in;
    }
    out[n] = '\0';
}

static void emit_text(const Instance *c, fmi2Status status, const char *category, const char *text)
{
    if (!c->logger || !category_enabled(c, status, category))
        return;
    char escaped[8192];
    escape_percent(text, escaped, sizeof escaped);
    c->logger(c->environment, c->name, status, category, escaped);
}

static void emit(const Instance *c, fmi2Status status, const char *fmt, ...)
{
    char text[4096];
    va_list args;
    va_start(args, fmt);
    vsnprintf(text, sizeof text, fmt, args);
    va_end(args);
    static const char *categories[] = {"logAll", "logStatusWarning", "logStatusDiscard",
                                       "logStatusError", "logStatusFatal", "logAll"};
    emit_text(c, status, categories[status], text);
}

/* ------------------------------------------------------------ Python helpers */
static PyObject *helper(const Instance *c, const char *name)
{
    return helpers ? c->py->Dict_GetItemString(helpers, name) : NULL; /* borrowed */
}

static int load_helpers(const PythonApi *py)
{
    if (helpers)
        return 1;
    PyObject *ns = py->Dict_New();
    PyObject *builtins = py->Import_ImportModule("builtins");
    PyObject *code = py->CompileString(fmi2_python_bootstrap, "<fmi2_python bootstrap>", 257 /* Py_file_input */);
    PyObject *done = NULL;
    if (ns && builtins && code && py->Dict_SetItemString(ns, "__builtins__", builtins) == 0)
        done = py->Eval_EvalCode(code, ns, ns);
    if (builtins)
        py->DecRef(builtins);
    if (code)
        py->DecRef(code);
    if (!done) {
        if (ns)
            py->DecRef(ns);
        return 0;
    }
    py->DecRef(done);
    if (helpers) /* another thread got here while the GIL was released during compilation */
        py->DecRef(ns);
    else
        helpers = ns;
    return 1;
}

/* Forwards the slave's queued messages (pythonfmu's log queue) to the host's logger. */
static void forward_queue(Instance *c)
{
    const PythonApi *py = c->py;
    if (!c->queue || py->Sequence_Size(c->queue) <= 0) {
        py->Err_Clear();
        return;
    }
    PyObject *items = py->Object_CallFunction(helper(c, "drain"), "(O)", c->queue);
    ptrdiff_t n = items ? py->Sequence_Size(items) : -1;
    for (ptrdiff_t i = 0; i < n; ++i) {
        PyObject *item = py->Sequence_GetItem(items, i);
        PyObject *status = item ? py->Sequence_GetItem(item, 0) : NULL;
        PyObject *category = item ? py->Sequence_GetItem(item, 1) : NULL;
        PyObject *text = item ? py->Sequence_GetItem(item, 2) : NULL;
        if (status && category && text) {
            long s = py->Long_AsLong(status);
            const char *cat = py->Unicode_AsUTF8(category);
            const char *msg = py->Unicode_AsUTF8(text);
            if (cat && msg && s >= fmi2OK && s <= fmi2Pending)
                emit_text(c, (fmi2Status)s, cat[0] ? cat : NULL, msg);
        }
        PyObject *owned[] = {item, status, category, text};
        for (int k = 0; k < 4; ++k)
            if (owned[k])
                py->DecRef(owned[k]);
    }
    if (items)
        py->DecRef(items);
    py->Err_Clear(); /* a message that could not be read is dropped, never an exception left set */
}

/* The pending Python exception as text (the GIL is held); kind as bootstrap.describe. */
static int take_exception(const Instance *c, char *text, size_t size)
{
    const PythonApi *py = c->py;
    PyObject *type = NULL, *value = NULL, *tb = NULL;
    py->Err_Fetch(&type, &value, &tb);
    if (!type) {
        snprintf(text, size, "the call returned no result and raised no exception");
        return 0;
    }
    py->Err_NormalizeException(&type, &value, &tb);
    if (value && tb && py->Exception_SetTraceback(value, tb) != 0)
        py->Err_Clear(); /* no traceback then, but no exception left set for the next call */
    PyObject *described = value ? py->Object_CallFunction(helper(c, "describe"), "(O)", value) : NULL;
    PyObject *kind = described ? py->Sequence_GetItem(described, 0) : NULL;
    PyObject *message = described ? py->Sequence_GetItem(described, 1) : NULL;
    const char *utf8 = message ? py->Unicode_AsUTF8(message) : NULL;
    snprintf(text, size, "%s", utf8 ? utf8 : "a Python exception that could not be described");
    int k = kind ? (int)py->Long_AsLong(kind) : 0;
    PyObject *owned[] = {type, value, tb, described, kind, message};
    for (int i = 0; i < 6; ++i)
        if (owned[i])
            py->DecRef(owned[i]);
    py->Err_Clear();
    return k;
}

/* A Python call of `function` failed: log why, move to the error (or fatal) state. */
static fmi2Status python_failed(Instance *c, const char *function)
{
    char text[4096];
    int kind = take_exception(c, text, sizeof text);
    fmi2Status status = kind == 1 ? fmi2Fatal : fmi2Error;
    if (c->mode != MODE_ERROR && c->mode != MODE_FATAL)
        c->mode_before_error = c->mode;
    c->mode = kind == 1 ? MODE_FATAL : MODE_ERROR;
    emit(c, status, "%s failed: %s", function, text);
    if (kind == 2 && !python_embedded_by_us())
        c->py->Err_SetInterrupt(); /* Ctrl-C inside the slave: the Python host gets its KeyboardInterrupt */
    return status;
}

/* The FMI state machine: after fmi2Fatal only fmi2FreeInstance; after fmi2Error only
 * inspection, state restore, reset and free.  Returns -1 when the call may go on. */
static int refused(Instance *c, const char *function, int allowed_after_error)
{
    if (c->mode == MODE_FATAL) {
        emit(c, fmi2Fatal, "%s refused: an earlier call returned fmi2Fatal; only fmi2FreeInstance is allowed", function);
        return fmi2Fatal;
    }
    if (c->mode == MODE_ERROR && !allowed_after_error) {
        emit(c, fmi2Error, "%s refused: an earlier call returned fmi2Error. Fix: restore a state with "
             "fmi2SetFMUstate, or call fmi2Reset", function);
        return fmi2Error;
    }
    if (!python_alive(c->py)) {
        c->mode = MODE_FATAL;
        emit(c, fmi2Fatal, "%s refused: the Python interpreter has been finalised", function);
        return fmi2Fatal;
    }
    return -1;
}

#define ENTER(function, allowed_after_error)                                   \
    Instance *c = (Instance *)component;                                       \
    if (!c)                                                                    \
        return fmi2Error;                                                      \
    {                                                                          \
        int refusal = refused(c, function, allowed_after_error);               \
        if (refusal >= 0)                                                      \
            return (fmi2Status)refusal;                                        \
    }                                                                          \
    const PythonApi *py = c->py;                                               \
    PyGILState gil = py->GILState_Ensure()

/* Ends a call: the status of `result` (NULL: the exception), its release, the log. */
static fmi2Status leave(Instance *c, PyGILState gil, PyObject *result, const char *function)
{
    fmi2Status status = result ? fmi2OK : python_failed(c, function);
    if (result)
        c->py->DecRef(result);
    forward_queue(c);
    c->py->GILState_Release(gil);
    return status;
}

static fmi2Status leave_with(Instance *c, PyGILState gil, fmi2Status status)
{
    forward_queue(c);
    c->py->GILState_Release(gil);
    return status;
}

/* ------------------------------------------------------------ instances */
static char *copy_string(const char *s)
{
    return strdup(s ? s : "");
}

static void release_strings(Instance *c)
{
    for (size_t i = 0; i < c->n_strings; ++i)
        c->py->DecRef(c->strings[i]);
    free(c->strings);
    c->strings = NULL;
    c->n_strings = 0;
}

static void clear_categories(Instance *c)
{
    for (size_t i = 0; i < c->n_categories; ++i)
        free(c->categories[i]);
    free(c->categories);
    c->categories = NULL;
    c->n_categories = 0;
}

/* Releases the Python objects (queue first forwarded), then the C memory. */
static void destroy(Instance *c)
{
    if (c->py && python_alive(c->py)) {
        PyGILState gil = c->py->GILState_Ensure();
        forward_queue(c);
        release_strings(c);
        PyObject *owned[] = {c->slave, c->queue, c->slave_class};
        for (int i = 0; i < 3; ++i)
            if (owned[i])
                c->py->DecRef(owned[i]);
        c->slave = c->queue = c->slave_class = NULL;
        c->py->GILState_Release(gil);
    } else {
        free(c->strings); /* a finalised interpreter: its objects are gone or unreachable */
    }
    clear_categories(c);
    free(c->name);
    free(c);
}

static int read_module_name(const Instance *c, char *module, size_t size, char *why, size_t why_size)
{
    char path[4200];
    snprintf(path, sizeof path, "%s/slavemodule.txt", c->resources);
    FILE *f = fopen(path, "r");
    int ok = f && fgets(module, (int)size, f);
    if (f)
        fclose(f);
    module[ok ? strcspn(module, "\r\n \t") : 0] = '\0';
    if (!ok || !module[0])
        snprintf(why, why_size, "%s: missing or empty (it names the slave module). "
                 "Fix: rebuild the FMU with hemo-fmu build", path);
    return ok && module[0];
}

static PyObject *site_list(const PythonApi *py, const BuildPython *rt)
{
    PyObject *list = py->List_New(rt->n_sites);
    for (int i = 0; list && i < rt->n_sites; ++i) {
        PyObject *folder = py->Unicode_DecodeFSDefault(rt->sites[i]);
        if (!folder || py->List_SetItem(list, i, folder) != 0) {
            py->DecRef(list);
            return NULL;
        }
    }
    return list;
}

/* A new slave object and its log queue from the class (the GIL is held). */
static int new_slave(Instance *c)
{
    const PythonApi *py = c->py;
    PyObject *resources = py->Unicode_DecodeFSDefault(c->resources);
    PyObject *pair = resources ? py->Object_CallFunction(helper(c, "new_slave"), "(OsOi)", c->slave_class,
                                                          c->name, resources, c->visible)
                               : NULL;
    if (resources)
        py->DecRef(resources);
    PyObject *slave = pair ? py->Sequence_GetItem(pair, 0) : NULL;
    PyObject *queue = slave ? py->Sequence_GetItem(pair, 1) : NULL;
    if (pair)
        py->DecRef(pair);
    if (!queue) {
        if (slave)
            py->DecRef(slave);
        return 0;
    }
    c->slave = slave;
    c->queue = queue;
    return 1;
}

/* The build's site-packages (an interpreter we started), the slave class and the slave
 * (the GIL is held); 0 with the exception set.  sys.path is left as it was found, except
 * for those site-packages in an interpreter this library started. */
static int create_slave(Instance *c, const BuildPython *rt, const char *module)
{
    const PythonApi *py = c->py;
    if (!load_helpers(py))
        return 0;
    PyObject *sites = site_list(py, rt);
    PyObject *done = sites ? py->Object_CallFunction(helper(c, "prepare"), "(Ossi)", sites, rt->executable,
                                                     rt->version, python_embedded_by_us())
                           : NULL;
    const char *where = done ? py->Unicode_AsUTF8(done) : NULL;
    if (where)
        emit(c, fmi2OK, "%s", where);
    PyObject *owned[] = {sites, done};
    for (int i = 0; i < 2; ++i)
        if (owned[i])
            py->DecRef(owned[i]);
    if (!done)
        return 0;
    py->Err_Clear(); /* a description that was not text is no failure */
    PyObject *resources = py->Unicode_DecodeFSDefault(c->resources);
    c->slave_class = resources ? py->Object_CallFunction(helper(c, "slave_class"), "(sO)", module, resources) : NULL;
    if (resources)
        py->DecRef(resources);
    return c->slave_class && new_slave(c);
}

static Instance *new_instance(fmi2String name, const fmi2CallbackFunctions *functions, fmi2Boolean visible,
                              fmi2Boolean logging_on)
{
    Instance *c = calloc(1, sizeof *c);
    if (!c)
        return NULL;
    if (functions) {
        c->logger = functions->logger;
        c->environment = functions->componentEnvironment;
    }
    c->name = copy_string(name);
    c->visible = visible == fmi2True;
    c->logging_on = logging_on == fmi2True;
    c->mode = MODE_INSTANTIATED;
    return c;
}

/* ------------------------------------------------------------ FMI: general */
EXPORT const char *fmi2GetTypesPlatform(void)
{
    return "default";
}

EXPORT const char *fmi2GetVersion(void)
{
    return "2.0";
}

EXPORT fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                                     fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                                     fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuGUID;
    Instance *c = new_instance(instanceName, functions, visible, loggingOn);
    if (!c || !c->name)
        return NULL;
    char why[4096], module[256];
    BuildPython rt;
    if (fmuType != fmi2CoSimulation)
        snprintf(why, sizeof why, "this FMU implements co-simulation only. Fix: instantiate it as fmi2CoSimulation");
    int ok = fmuType == fmi2CoSimulation
             && resource_path(fmuResourceLocation, c->resources, sizeof c->resources, why, sizeof why)
             && read_module_name(c, module, sizeof module, why, sizeof why);
    if (ok) {
        read_build_python(c->resources, &rt);
        c->py = python_runtime(&rt, why, sizeof why);
        ok = c->py != NULL;
    }
    if (!ok) {
        emit(c, fmi2Error, "fmi2Instantiate failed: %s", why);
        destroy(c);
        return NULL;
    }
    PyGILState gil = c->py->GILState_Ensure();
    ok = create_slave(c, &rt, module);
    if (!ok) {
        char text[4096];
        take_exception(c, text, sizeof text);
        emit(c, fmi2Error, "fmi2Instantiate failed: %s", text);
    }
    forward_queue(c);
    c->py->GILState_Release(gil);
    if (!ok) {
        destroy(c);
        return NULL;
    }
    return c;
}

EXPORT void fmi2FreeInstance(fmi2Component component)
{
    if (component)
        destroy((Instance *)component);
}

EXPORT fmi2Status fmi2SetDebugLogging(fmi2Component component, fmi2Boolean loggingOn, size_t nCategories,
                                      const fmi2String categories[])
{
    Instance *c = (Instance *)component;
    if (!c)
        return fmi2Error;
    clear_categories(c);
    c->logging_on = loggingOn == fmi2True;
    if (nCategories > 0 && categories) {
        c->categories = calloc(nCategories, sizeof *c->categories);
        for (size_t i = 0; c->categories && i < nCategories; ++i)
            if (categories[i])
                c->categories[c->n_categories++] = copy_string(categories[i]);
    }
    return fmi2OK;
}

EXPORT fmi2Status fmi2SetupExperiment(fmi2Component component, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                                      fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER("fmi2SetupExperiment", 0);
    PyObject *stop = stopTimeDefined ? py->Float_FromDouble(stopTime) : (py->IncRef(py->None), py->None);
    PyObject *tol = toleranceDefined ? py->Float_FromDouble(tolerance) : (py->IncRef(py->None), py->None);
    PyObject *result = stop && tol ? py->Object_CallMethod(c->slave, "setup_experiment", "(dOO)", startTime, stop, tol)
                                   : NULL;
    if (stop)
        py->DecRef(stop);
    if (tol)
        py->DecRef(tol);
    c->last_successful_time = startTime;
    return leave(c, gil, result, "fmi2SetupExperiment");
}

EXPORT fmi2Status fmi2EnterInitializationMode(fmi2Component component)
{
    ENTER("fmi2EnterInitializationMode", 0);
    PyObject *result = py->Object_CallMethod(c->slave, "enter_initialization_mode", NULL);
    if (result)
        c->mode = MODE_INITIALIZING;
    return leave(c, gil, result, "fmi2EnterInitializationMode");
}

EXPORT fmi2Status fmi2ExitInitializationMode(fmi2Component component)
{
    ENTER("fmi2ExitInitializationMode", 0);
    PyObject *result = py->Object_CallMethod(c->slave, "exit_initialization_mode", NULL);
    if (result)
        c->mode = MODE_STEPPING;
    return leave(c, gil, result, "fmi2ExitInitializationMode");
}

EXPORT fmi2Status fmi2Terminate(fmi2Component component)
{
    ENTER("fmi2Terminate", 0);
    PyObject *result = py->Object_CallMethod(c->slave, "terminate", NULL);
    if (result)
        c->mode = MODE_TERMINATED;
    return leave(c, gil, result, "fmi2Terminate");
}

/* A fresh slave object replaces the old one (pythonfmu has no reset of its own). */
EXPORT fmi2Status fmi2Reset(fmi2Component component)
{
    ENTER("fmi2Reset", 1);
    forward_queue(c);
    PyObject *old_slave = c->slave, *old_queue = c->queue;
    if (!new_slave(c))
        return leave(c, gil, NULL, "fmi2Reset");
    py->DecRef(old_slave);
    py->DecRef(old_queue);
    c->mode = MODE_INSTANTIATED;
    c->wants_to_terminate = 0;
    return leave_with(c, gil, fmi2OK);
}

/* ------------------------------------------------------------ FMI: values */
static int arguments_missing(Instance *c, const char *function, size_t nvr, const void *vr, const void *values)
{
    if (nvr == 0 || (vr && values))
        return 0;
    emit(c, fmi2Error, "%s: NULL value reference or value array for %zu values", function, nvr);
    return 1;
}

static PyObject *reference_list(const PythonApi *py, const fmi2ValueReference vr[], size_t nvr)
{
    PyObject *list = py->List_New((ptrdiff_t)nvr);
    for (size_t i = 0; list && i < nvr; ++i) {
        PyObject *item = py->Long_FromUnsignedLong(vr[i]);
        if (!item || py->List_SetItem(list, (ptrdiff_t)i, item) != 0) {
            py->DecRef(list);
            return NULL;
        }
    }
    return list;
}

typedef enum { KIND_REAL, KIND_INTEGER, KIND_BOOLEAN, KIND_STRING } ValueKind;

static PyObject *python_value(const PythonApi *py, ValueKind kind, const void *values, size_t i)
{
    switch (kind) {
    case KIND_REAL: return py->Float_FromDouble(((const fmi2Real *)values)[i]);
    case KIND_INTEGER: return py->Long_FromLong(((const fmi2Integer *)values)[i]);
    case KIND_BOOLEAN: return py->Bool_FromLong(((const fmi2Boolean *)values)[i] != fmi2False);
    default: {
        fmi2String s = ((const fmi2String *)values)[i];
        return py->Unicode_FromString(s ? s : "");
    }
    }
}

static PyObject *value_list(const PythonApi *py, ValueKind kind, const void *values, size_t nvr)
{
    PyObject *list = py->List_New((ptrdiff_t)nvr);
    for (size_t i = 0; list && i < nvr; ++i) {
        PyObject *item = python_value(py, kind, values, i);
        if (!item || py->List_SetItem(list, (ptrdiff_t)i, item) != 0) {
            py->DecRef(list);
            return NULL;
        }
    }
    return list;
}

static const char *const SETTERS[] = {"set_real", "set_integer", "set_boolean", "set_string"};
static const char *const GETTERS[] = {"get_real", "get_integer", "get_boolean", "get_string"};

static fmi2Status set_values(fmi2Component component, const char *function, ValueKind kind,
                             const fmi2ValueReference vr[], size_t nvr, const void *values)
{
    ENTER(function, 0);
    if (arguments_missing(c, function, nvr, vr, values))
        return leave_with(c, gil, fmi2Error);
    PyObject *refs = reference_list(py, vr, nvr);
    PyObject *list = refs ? value_list(py, kind, values, nvr) : NULL;
    PyObject *result = list ? py->Object_CallMethod(c->slave, SETTERS[kind], "(OO)", refs, list) : NULL;
    if (refs)
        py->DecRef(refs);
    if (list)
        py->DecRef(list);
    return leave(c, gil, result, function);
}

/* Stores item i of the slave's answer; 0 with a Python exception set on a wrong type. */
static int store_value(Instance *c, ValueKind kind, PyObject *item, void *values, size_t i)
{
    const PythonApi *py = c->py;
    switch (kind) {
    case KIND_REAL: ((fmi2Real *)values)[i] = py->Float_AsDouble(item); break;
    case KIND_INTEGER: ((fmi2Integer *)values)[i] = (fmi2Integer)py->Long_AsLong(item); break;
    case KIND_BOOLEAN: {
        int truth = py->Object_IsTrue(item);
        ((fmi2Boolean *)values)[i] = truth > 0 ? fmi2True : fmi2False;
        break;
    }
    default: {
        const char *text = py->Unicode_AsUTF8(item); /* lives as long as the str object */
        ((fmi2String *)values)[i] = text;
        if (text) {
            py->IncRef(item);
            c->strings[c->n_strings++] = item;
        }
    }
    }
    return py->Err_Occurred() == NULL;
}

static fmi2Status copy_answer(Instance *c, PyGILState gil, const char *function, ValueKind kind,
                              PyObject *answer, void *values, size_t nvr)
{
    const PythonApi *py = c->py;
    ptrdiff_t n = py->Sequence_Size(answer);
    if (n < 0) {
        py->DecRef(answer);
        return leave(c, gil, NULL, function);
    }
    if ((size_t)n != nvr) {
        py->DecRef(answer);
        emit(c, fmi2Error, "%s failed: %s returned %td values for %zu references", function, GETTERS[kind], n, nvr);
        return leave_with(c, gil, fmi2Error);
    }
    int ok = 1;
    for (size_t i = 0; ok && i < nvr; ++i) {
        PyObject *item = py->Sequence_GetItem(answer, (ptrdiff_t)i);
        ok = item && store_value(c, kind, item, values, i);
        if (item)
            py->DecRef(item);
    }
    if (!ok) {
        py->DecRef(answer);
        return leave(c, gil, NULL, function);
    }
    return leave(c, gil, answer, function);
}

static fmi2Status get_values(fmi2Component component, const char *function, ValueKind kind,
                             const fmi2ValueReference vr[], size_t nvr, void *values)
{
    ENTER(function, 1);
    if (arguments_missing(c, function, nvr, vr, values))
        return leave_with(c, gil, fmi2Error);
    if (kind == KIND_STRING) {
        release_strings(c); /* the strings of the previous call may go now */
        c->strings = calloc(nvr ? nvr : 1, sizeof *c->strings);
        if (!c->strings) {
            emit(c, fmi2Error, "%s: out of memory", function);
            return leave_with(c, gil, fmi2Error);
        }
    }
    PyObject *refs = reference_list(py, vr, nvr);
    PyObject *answer = refs ? py->Object_CallMethod(c->slave, GETTERS[kind], "(O)", refs) : NULL;
    if (refs)
        py->DecRef(refs);
    if (!answer)
        return leave(c, gil, NULL, function);
    return copy_answer(c, gil, function, kind, answer, values, nvr);
}

EXPORT fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    return get_values(c, "fmi2GetReal", KIND_REAL, vr, nvr, value);
}

EXPORT fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    return get_values(c, "fmi2GetInteger", KIND_INTEGER, vr, nvr, value);
}

EXPORT fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    return get_values(c, "fmi2GetBoolean", KIND_BOOLEAN, vr, nvr, value);
}

EXPORT fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    return get_values(c, "fmi2GetString", KIND_STRING, vr, nvr, value);
}

EXPORT fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    return set_values(c, "fmi2SetReal", KIND_REAL, vr, nvr, value);
}

EXPORT fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Integer value[])
{
    return set_values(c, "fmi2SetInteger", KIND_INTEGER, vr, nvr, value);
}

EXPORT fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                 const fmi2Boolean value[])
{
    return set_values(c, "fmi2SetBoolean", KIND_BOOLEAN, vr, nvr, value);
}

EXPORT fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    return set_values(c, "fmi2SetString", KIND_STRING, vr, nvr, value);
}

/* ------------------------------------------------------------ FMI: FMU state */
static State *valid_state(Instance *c, const char *function, fmi2FMUstate state)
{
    State *s = (State *)state;
    if (s && s->magic == STATE_MAGIC)
        return s;
    emit(c, fmi2Error, "%s: the FMU state is NULL or not one this FMU returned", function);
    return NULL;
}

static void drop_bytes(const PythonApi *py, State *s)
{
    if (s->bytes)
        py->DecRef(s->bytes);
    s->bytes = NULL;
}

EXPORT fmi2Status fmi2GetFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    ENTER("fmi2GetFMUstate", 1);
    if (!state) {
        emit(c, fmi2Error, "fmi2GetFMUstate: NULL pointer for the state");
        return leave_with(c, gil, fmi2Error);
    }
    PyObject *value = py->Object_CallMethod(c->slave, "_get_fmu_state", NULL);
    if (!value)
        return leave(c, gil, NULL, "fmi2GetFMUstate");
    State *s = *state ? (State *)*state : NULL;
    if (s && s->magic == STATE_MAGIC) { /* FMI: a non-NULL *state is one of ours to overwrite */
        py->DecRef(s->value);
        drop_bytes(py, s);
    } else {
        s = calloc(1, sizeof *s);
        if (!s) {
            py->DecRef(value);
            emit(c, fmi2Error, "fmi2GetFMUstate: out of memory");
            return leave_with(c, gil, fmi2Error);
        }
        s->magic = STATE_MAGIC;
    }
    s->value = value;
    *state = s;
    return leave_with(c, gil, fmi2OK);
}

EXPORT fmi2Status fmi2SetFMUstate(fmi2Component component, fmi2FMUstate state)
{
    ENTER("fmi2SetFMUstate", 1);
    State *s = valid_state(c, "fmi2SetFMUstate", state);
    if (!s)
        return leave_with(c, gil, fmi2Error);
    PyObject *result = py->Object_CallMethod(c->slave, "_set_fmu_state", "(O)", s->value);
    if (result && c->mode == MODE_ERROR)
        c->mode = c->mode_before_error; /* a restored state ends the error state (FMI 2.0) */
    if (result)
        c->wants_to_terminate = 0;
    return leave(c, gil, result, "fmi2SetFMUstate");
}

EXPORT fmi2Status fmi2FreeFMUstate(fmi2Component component, fmi2FMUstate *state)
{
    Instance *c = (Instance *)component;
    if (!c || !state || !*state)
        return c ? fmi2OK : fmi2Error;
    State *s = valid_state(c, "fmi2FreeFMUstate", *state);
    if (!s)
        return fmi2Error;
    if (python_alive(c->py)) {
        PyGILState gil = c->py->GILState_Ensure();
        drop_bytes(c->py, s);
        c->py->DecRef(s->value);
        c->py->GILState_Release(gil);
    }
    s->magic = 0;
    free(s);
    *state = NULL;
    return fmi2OK;
}

/* The state's serialisation (cached in the state); NULL with the exception set. */
static PyObject *state_bytes(Instance *c, State *s)
{
    if (!s->bytes) {
        s->bytes = c->py->Object_CallMethod(c->slave, "_fmu_state_to_bytes", "(O)", s->value);
        char *data;
        ptrdiff_t n;
        if (s->bytes && c->py->Bytes_AsStringAndSize(s->bytes, &data, &n) != 0)
            drop_bytes(c->py, s); /* not bytes: the TypeError stays set */
    }
    return s->bytes;
}

EXPORT fmi2Status fmi2SerializedFMUstateSize(fmi2Component component, fmi2FMUstate state, size_t *size)
{
    ENTER("fmi2SerializedFMUstateSize", 1);
    State *s = valid_state(c, "fmi2SerializedFMUstateSize", state);
    if (!s || !size)
        return leave_with(c, gil, fmi2Error);
    PyObject *bytes = state_bytes(c, s);
    if (!bytes)
        return leave(c, gil, NULL, "fmi2SerializedFMUstateSize");
    char *data;
    ptrdiff_t n;
    py->Bytes_AsStringAndSize(bytes, &data, &n);
    *size = (size_t)n;
    return leave_with(c, gil, fmi2OK);
}

EXPORT fmi2Status fmi2SerializeFMUstate(fmi2Component component, fmi2FMUstate state, fmi2Byte serializedState[],
                                        size_t size)
{
    ENTER("fmi2SerializeFMUstate", 1);
    State *s = valid_state(c, "fmi2SerializeFMUstate", state);
    if (!s || !serializedState)
        return leave_with(c, gil, fmi2Error);
    PyObject *bytes = state_bytes(c, s);
    if (!bytes)
        return leave(c, gil, NULL, "fmi2SerializeFMUstate");
    char *data;
    ptrdiff_t n;
    py->Bytes_AsStringAndSize(bytes, &data, &n);
    if ((size_t)n > size) {
        emit(c, fmi2Error, "fmi2SerializeFMUstate: the buffer holds %zu bytes, the state needs %td. "
             "Fix: ask fmi2SerializedFMUstateSize first", size, n);
        return leave_with(c, gil, fmi2Error);
    }
    memcpy(serializedState, data, (size_t)n);
    return leave_with(c, gil, fmi2OK);
}

EXPORT fmi2Status fmi2DeSerializeFMUstate(fmi2Component component, const fmi2Byte serializedState[], size_t size,
                                          fmi2FMUstate *state)
{
    ENTER("fmi2DeSerializeFMUstate", 1);
    if (!state || (!serializedState && size > 0)) {
        emit(c, fmi2Error, "fmi2DeSerializeFMUstate: NULL pointer for the bytes or the state");
        return leave_with(c, gil, fmi2Error);
    }
    PyObject *bytes = py->Bytes_FromStringAndSize(serializedState ? serializedState : "", (ptrdiff_t)size);
    PyObject *value = bytes ? py->Object_CallMethod(c->slave, "_fmu_state_from_bytes", "(O)", bytes) : NULL;
    if (bytes)
        py->DecRef(bytes);
    State *s = value ? calloc(1, sizeof *s) : NULL;
    if (!s) {
        if (value) {
            py->DecRef(value);
            emit(c, fmi2Error, "fmi2DeSerializeFMUstate: out of memory");
            return leave_with(c, gil, fmi2Error);
        }
        return leave(c, gil, NULL, "fmi2DeSerializeFMUstate");
    }
    s->magic = STATE_MAGIC;
    s->value = value;
    *state = s;
    return leave_with(c, gil, fmi2OK);
}

/* ------------------------------------------------------------ FMI: stepping */
EXPORT fmi2Status fmi2DoStep(fmi2Component component, fmi2Real currentCommunicationPoint,
                             fmi2Real communicationStepSize, fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER("fmi2DoStep", 0);
    PyObject *result = py->Object_CallMethod(c->slave, "do_step", "(dd)", currentCommunicationPoint,
                                             communicationStepSize);
    if (!result)
        return leave(c, gil, NULL, "fmi2DoStep");
    int accepted = py->Object_IsTrue(result);
    py->DecRef(result);
    if (accepted < 0)
        return leave(c, gil, NULL, "fmi2DoStep");
    if (accepted) {
        c->last_successful_time = currentCommunicationPoint + communicationStepSize;
        return leave_with(c, gil, fmi2OK);
    }
    /* the slave declined the step (pythonfmu: do_step returned False); it logged why */
    c->last_successful_time = currentCommunicationPoint;
    c->wants_to_terminate = 1;
    return leave_with(c, gil, fmi2Discard);
}

static fmi2Status not_supported(fmi2Component component, const char *function)
{
    Instance *c = (Instance *)component;
    if (c)
        emit(c, fmi2Error, "%s is not supported by this FMU (see its modelDescription.xml)", function);
    return fmi2Error;
}

EXPORT fmi2Status fmi2CancelStep(fmi2Component c)
{
    return not_supported(c, "fmi2CancelStep");
}

EXPORT fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
                                               const fmi2ValueReference z[], size_t nz, const fmi2Real du[],
                                               fmi2Real dz[])
{
    (void)u, (void)nu, (void)z, (void)nz, (void)du, (void)dz;
    return not_supported(c, "fmi2GetDirectionalDerivative");
}

EXPORT fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                              const fmi2Integer order[], const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return not_supported(c, "fmi2SetRealInputDerivatives");
}

EXPORT fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                               const fmi2Integer order[], fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    return not_supported(c, "fmi2GetRealOutputDerivatives");
}

static fmi2Status no_such_status(fmi2Component component, const char *function)
{
    Instance *c = (Instance *)component;
    if (c)
        emit(c, fmi2Discard, "%s: this status kind is not provided (no asynchronous steps)", function);
    return fmi2Discard;
}

EXPORT fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)s, (void)value;
    return no_such_status(c, "fmi2GetStatus");
}

EXPORT fmi2Status fmi2GetRealStatus(fmi2Component component, const fmi2StatusKind s, fmi2Real *value)
{
    Instance *c = (Instance *)component;
    if (!c || s != fmi2LastSuccessfulTime || !value)
        return no_such_status(component, "fmi2GetRealStatus");
    *value = c->last_successful_time;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    (void)s, (void)value;
    return no_such_status(c, "fmi2GetIntegerStatus");
}

EXPORT fmi2Status fmi2GetBooleanStatus(fmi2Component component, const fmi2StatusKind s, fmi2Boolean *value)
{
    Instance *c = (Instance *)component;
    if (!c || s != fmi2Terminated || !value)
        return no_such_status(component, "fmi2GetBooleanStatus");
    *value = c->wants_to_terminate ? fmi2True : fmi2False;
    return fmi2OK;
}

EXPORT fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    (void)s, (void)value;
    return no_such_status(c, "fmi2GetStringStatus");
}
