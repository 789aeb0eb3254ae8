/* One FMU instance, whatever the FMI version: the unit file, the variables' values, the
 * state machine's state, the log, and the unit (tree, heart, Windkessel, venous return)
 * behind a table of functions.  fmi2.c and fmi3.c translate their API onto this. */
#ifndef HEMO_INSTANCE_H
#define HEMO_INSTANCE_H

#include <stddef.h>
#include <stdint.h>

#include "unit_file.h"

/* statuses, in FMI's order (fmi2Status and fmi3Status share it) */
typedef enum { ST_OK, ST_WARNING, ST_DISCARD, ST_ERROR, ST_FATAL,
               /* a unit's step refused before it changed anything: ST_ERROR to the host,
                * and the instance stays where it was */
               ST_REFUSED } hemo_status;

/* the variables' types, causalities and variabilities (the unit file's var_* sections) */
enum { VAR_REAL, VAR_INT, VAR_BOOL };
enum { CA_PARAMETER, CA_INPUT, CA_OUTPUT, CA_LOCAL, CA_INDEPENDENT /* FMI 3.0's time */ };
enum { VA_FIXED, VA_TUNABLE, VA_CONTINUOUS, VA_DISCRETE, VA_CONSTANT };
/* var_flags bits: the bound is exclusive (FMI's min/max are inclusive; 0 < cfl) */
enum { VF_MIN_EXCLUSIVE = 1, VF_MAX_EXCLUSIVE = 2 };

/* the state machine (FMI 2.0 co-simulation's states; FMI 3.0 maps onto the same) */
typedef enum {
    M_INSTANTIATED = 1 << 0,
    M_INITIALIZATION = 1 << 1,
    M_STEP_COMPLETE = 1 << 2,
    M_STEP_FAILED = 1 << 3, /* the last step was discarded: restore a state, or terminate */
    M_TERMINATED = 1 << 4,
    M_FATAL = 1 << 5,
    M_ERROR = 1 << 6 /* a call failed: only getters, FMU states, Reset and Free */
} hemo_mode;
#define M_LIVE (M_INSTANTIATED | M_INITIALIZATION | M_STEP_COMPLETE | M_STEP_FAILED | \
                M_TERMINATED | M_ERROR)

/* log categories, as declared in the model description */
enum { LOG_EVENTS = 1, LOG_WARNING = 2, LOG_DISCARD = 4, LOG_ERROR = 8, LOG_FATAL = 16,
       LOG_ALL = 31 };

typedef struct hemo_instance hemo_instance;
typedef struct fmu_state fmu_state;

typedef void (*hemo_log_fn)(hemo_instance *inst, hemo_status status, const char *category,
                            const char *message);

typedef struct unit_ops {
    const char *kind; /* the unit file's "kind" */
    /* read the unit's own sections, allocate its data (inst->unit) */
    hemo_status (*create)(hemo_instance *inst);
    void (*release)(hemo_instance *inst);
    /* the initial state from the values set so far (exit initialisation, reset) */
    hemo_status (*start)(hemo_instance *inst);
    /* the elements of array variable k (var_count[k] of them; NULL: the unit has none) */
    void (*get_array)(hemo_instance *inst, int64_t k, double *out);
    /* a value set to variable k passed the generic checks: the unit's own (NULL: none) */
    hemo_status (*check)(hemo_instance *inst, int64_t k, double value);
    /* an input or parameter was set after initialisation: the outputs that follow it at
     * once (NULL: none does) */
    void (*inputs_changed)(hemo_instance *inst);
    /* over [t, t + h] with the inputs held; the outputs into inst->values */
    hemo_status (*step)(hemo_instance *inst, double t, double h);
    /* the unit's evolving state as doubles (its size fixed for the instance) */
    int64_t (*state_size)(hemo_instance *inst);
    void (*get_state)(hemo_instance *inst, double *out);
    hemo_status (*set_state)(hemo_instance *inst, const double *in);
} unit_ops;

struct fmu_state {
    hemo_instance *owner;
    fmu_state *next; /* the instance's list: every state is freed with its instance */
    int64_t n;
    double *data; /* [mode, t, failed, values..., unit state...] */
};

struct hemo_instance {
    char *name;
    const char *api; /* "fmi2" or "fmi3": the prefix of the functions messages name */
    char *resources; /* the resources folder, a plain path */
    hemo_log_fn log;
    void *host; /* the FMI layer's (callbacks, environment) */
    int logging_on;
    int categories; /* LOG_* enabled by SetDebugLogging */
    hemo_mode mode;
    unit_file file;
    const char *guid;
    int64_t guid_len;
    const char *model_identifier;
    char *guid_copy, *identifier_copy; /* owned, NUL-ended */
    /* variables: n_vars, each of the sections var_* (k = value reference) */
    int64_t n_vars;
    const int64_t *vtype, *causality, *variability, *vflags;
    const double *vstart, *vmin, *vmax;
    const char **vnames; /* n_vars pointers into vname_text */
    char *vname_text;
    const char **vtargets; /* what the unit does with each variable */
    char *vtarget_text;
    const int64_t *vindex;
    const int64_t *vcount; /* elements: 1 for a scalar, more for an array (FMI 3.0) */
    double *values; /* the current value of every variable (Integer and Boolean too) */
    double start_time, stop_time;
    int stop_time_defined;
    double t; /* the communication point reached */
    const unit_ops *ops;
    void *unit;
    fmu_state *states;
};

/* printf-style checks (mingw's C99 printf with __USE_MINGW_ANSI_STDIO is gnu_printf) */
#if defined(__MINGW32__)
#define HEMO_PRINTF(f, a) __attribute__((format(gnu_printf, f, a)))
#elif defined(__GNUC__)
#define HEMO_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define HEMO_PRINTF(f, a)
#endif

/* messages: one line, to the host's logger (errors always; others when enabled) */
void inst_log(hemo_instance *inst, hemo_status status, const char *category,
              const char *fmt, ...) HEMO_PRINTF(4, 5);
hemo_status inst_error(hemo_instance *inst, const char *fmt, ...) HEMO_PRINTF(2, 3);

/* lifecycle */
hemo_instance *inst_create(const char *name, const char *guid, const char *resources,
                           hemo_log_fn log, void *host, int logging_on, const char *api);
void inst_free(hemo_instance *inst);
hemo_status inst_reset(hemo_instance *inst);
hemo_status inst_set_debug_logging(hemo_instance *inst, int on, size_t n,
                                   const char *const categories[]);

/* the state machine: ST_OK when the call is allowed in the current mode (mask of
 * hemo_mode), else ST_ERROR with the reason logged */
hemo_status inst_allowed(hemo_instance *inst, const char *function, int modes);

hemo_status inst_setup_experiment(hemo_instance *inst, double start, int stop_defined,
                                  double stop);
hemo_status inst_enter_initialization(hemo_instance *inst);
hemo_status inst_exit_initialization(hemo_instance *inst);
hemo_status inst_do_step(hemo_instance *inst, double t, double h);
hemo_status inst_terminate(hemo_instance *inst);

/* values by value reference; type VT_*; the checks of FMI and of the variable */
hemo_status inst_get(hemo_instance *inst, const char *function, int type, const uint64_t *vr,
                     size_t n, double *out);
hemo_status inst_set(hemo_instance *inst, const char *function, int type, const uint64_t *vr,
                     size_t n, const double *in);
/* FMI 3.0's getter: n_vr references whose elements (arrays whole) fill n_values values */
hemo_status inst_get_values(hemo_instance *inst, const char *function, int type,
                            const uint64_t *vr, size_t n_vr, double *out, size_t n_values);

/* FMU states */
hemo_status inst_get_state(hemo_instance *inst, fmu_state **state);
hemo_status inst_set_state(hemo_instance *inst, const fmu_state *state);
hemo_status inst_free_state(hemo_instance *inst, fmu_state **state);
size_t inst_serialized_size(hemo_instance *inst);
hemo_status inst_serialize(hemo_instance *inst, const fmu_state *state, unsigned char *out,
                           size_t size);
hemo_status inst_deserialize(hemo_instance *inst, const unsigned char *in, size_t size,
                             fmu_state **state);

/* for the units: ST_OK when a step estimated at `seconds` of CPU is within `limit`, else
 * ST_REFUSED with the estimate logged (hemo_fmu.cost's words; `what` the estimate's parts) */
hemo_status inst_step_cost(hemo_instance *inst, double t, double h, double seconds,
                           double limit, const char *what);
/* for the units: a section of the instance's unit file (NULL: logged) */
const uf_section *inst_section(hemo_instance *inst, const char *name, int type,
                               int64_t min_count);
/* the variable of a target (and index), -1 if the unit has none */
int64_t inst_find(const hemo_instance *inst, const char *target, int64_t index);

extern const unit_ops tree_ops, heart_ops, windkessel_ops, venous_return_ops;

#endif
