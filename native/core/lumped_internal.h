/* What the lumped models' files (lumped.c, heart.c, windkessel.c, venous_return.c) share. */
#ifndef HEMO_LUMPED_INTERNAL_H
#define HEMO_LUMPED_INTERNAL_H

#include <stddef.h>
#include <stdint.h>

#include "hemo_lumped.h"
#include "internal.h" /* relaxed_capacitor_pressure (ports.c) */

#if defined(__GNUC__) || defined(__clang__)
#define LUMPED_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define LUMPED_PRINTF(f, a)
#endif

/* Numbers as Python writes them, so the messages keep the Python wording: repr(x), and
 * format(x, ".<prec>g") (C's %g but nan/inf as Python spells them).  buf: LUMPED_NUM_LEN. */
#define LUMPED_NUM_LEN 40
typedef struct lumped_num { char s[LUMPED_NUM_LEN]; } lumped_num;
lumped_num lumped_repr(double x);
lumped_num lumped_g(int prec, double x);

/* writes the message (printf format) into msg and returns status */
int lumped_fail(char *msg, size_t msg_len, int status, const char *fmt, ...) LUMPED_PRINTF(4, 5);

/* Python's "plausible" check (hemo_fmu.checks.implausible) of a period [s] or an elastance
 * [Pa/m^3]: 0 when plausible, else 1 with the problem in problem[len]. */
enum { LUMPED_PERIOD, LUMPED_ELASTANCE };
int lumped_implausible(double value, int quantity, char *problem, size_t len);

/* the sum of x[0 .. n-1] correctly rounded (CPython's math.fsum, its messages and special
 * values): OK, BAD_INPUT ("-inf + inf in fsum") or OVERFLOW */
int lumped_fsum(const double *x, int64_t n, double *sum, char *msg, size_t msg_len);

/* the normalised activation at t of a periodic double-Hill; cache: HEMO_ACT_N doubles */
double lumped_activation(double t, double period, double m1, double m2, double tau1,
                         double tau2, double *cache);

/* the sub-steps of a step h with sub-steps of at most dt_max: max(1, ceil(h/dt_max - 1e-9));
 * TOO_MANY_SUBSTEPS above max_substeps (> 0) or 2^53 */
int lumped_substeps(double h, double dt_max, int64_t max_substeps, int64_t *n, char *msg,
                    size_t msg_len);

/* the step-size message of every model: OK for a finite h >= 0 */
int lumped_check_step(double h, char *msg, size_t msg_len);

#endif
