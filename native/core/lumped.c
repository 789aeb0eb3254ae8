/* What the lumped models share: the double-Hill activation, the exact sum of the venous
 * inflows, the sub-step count, and numbers written as Python writes them (the messages are
 * the Python package's, word for word). */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lumped_internal.h"

/* ------------------------------------------------------------------ numbers as text */

/* printf's decimal point may be the locale's: written as Python's "." */
static void point_as_dot(char *s) {
    for (; *s; s++)
        if (*s == ',') *s = '.';
}

lumped_num lumped_repr(double x) {
    lumped_num out;
    if (isnan(x)) {
        snprintf(out.s, sizeof out.s, "nan");
        return out;
    }
    if (isinf(x)) {
        snprintf(out.s, sizeof out.s, x > 0 ? "inf" : "-inf");
        return out;
    }
    if (x == 0.0) {
        snprintf(out.s, sizeof out.s, signbit(x) ? "-0.0" : "0.0");
        return out;
    }
    /* the shortest digits that read back to x (correctly rounded printf: the nearest of them) */
    char tmp[LUMPED_NUM_LEN];
    int prec;
    for (prec = 1; prec < 17; prec++) {
        snprintf(tmp, sizeof tmp, "%.*e", prec - 1, x);
        point_as_dot(tmp);
        if (strtod(tmp, NULL) == x) break;
    }
    if (prec == 17) {
        snprintf(tmp, sizeof tmp, "%.16e", x);
        point_as_dot(tmp);
    }
    /* tmp = [-]d[.ddd]e(+|-)xx: its digits and decimal exponent */
    char digits[24];
    int nd = 0;
    const char *c = tmp;
    int negative = *c == '-';
    if (negative) c++;
    for (; *c && *c != 'e'; c++)
        if (*c >= '0' && *c <= '9' && nd < (int)sizeof digits - 1) digits[nd++] = *c;
    while (nd > 1 && digits[nd - 1] == '0') nd--;
    digits[nd] = '\0';
    int exp10 = *c == 'e' ? atoi(c + 1) : 0;
    /* Python's repr: positional for 1e-4 <= |x| < 1e16 (with ".0" on whole numbers), else
     * d.ddde+XX */
    char *o = out.s;
    size_t room = sizeof out.s;
    int n = 0;
    if (negative) n += snprintf(o + n, room - n, "-");
    int decpt = exp10 + 1;
    if (exp10 < -4 || exp10 >= 16) {
        n += snprintf(o + n, room - n, "%c", digits[0]);
        if (nd > 1) n += snprintf(o + n, room - n, ".%s", digits + 1);
        snprintf(o + n, room - n, "e%c%02d", exp10 < 0 ? '-' : '+', abs(exp10));
    } else if (decpt <= 0) {
        n += snprintf(o + n, room - n, "0.");
        for (int k = 0; k < -decpt; k++) n += snprintf(o + n, room - n, "0");
        snprintf(o + n, room - n, "%s", digits);
    } else if (decpt < nd) {
        n += snprintf(o + n, room - n, "%.*s", decpt, digits);
        snprintf(o + n, room - n, ".%s", digits + decpt);
    } else {
        n += snprintf(o + n, room - n, "%s", digits);
        for (int k = nd; k < decpt; k++) n += snprintf(o + n, room - n, "0");
        snprintf(o + n, room - n, ".0");
    }
    return out;
}

lumped_num lumped_g(int prec, double x) {
    lumped_num out;
    if (isnan(x))
        snprintf(out.s, sizeof out.s, "nan");
    else if (isinf(x))
        snprintf(out.s, sizeof out.s, x > 0 ? "inf" : "-inf");
    else {
        snprintf(out.s, sizeof out.s, "%.*g", prec, x);
        point_as_dot(out.s);
    }
    return out;
}

int lumped_fail(char *msg, size_t msg_len, int status, const char *fmt, ...) {
    if (msg && msg_len > 0) {
        va_list args;
        va_start(args, fmt);
        vsnprintf(msg, msg_len, fmt, args);
        va_end(args);
    }
    return status;
}

/* ------------------------------------------------------------------ plausibility
 * hemo_fmu.checks.RANGES of the two quantities the heart's parameters are checked against
 * (tests/test_lumped_core.py holds these to the Python table). */
typedef struct lumped_range {
    double low, typical, high;
    const char *unit;
    const char *mistake_unit;
    double mistake_factor;
} lumped_range;

static const lumped_range LUMPED_RANGES[] = {
    [LUMPED_PERIOD] = {0.01, 1.0, 60.0, "s", "ms", 1e-3},
    [LUMPED_ELASTANCE] = {1e5, 3e8, 1e11, "Pa/m^3", "mmHg/mL", 133.322 / 1e-6},
};

int lumped_implausible(double value, int quantity, char *problem, size_t len) {
    const lumped_range *r = &LUMPED_RANGES[quantity];
    double size = value; /* neither quantity is signed */
    if (!isfinite(value) || value == 0.0 || size < 0.0 || (r->low <= size && size <= r->high))
        return 0;
    int n = snprintf(problem, len, "%s %s is far %s the plausible %s to %s %s",
                     lumped_g(6, value).s, r->unit, size < r->low ? "below" : "above",
                     lumped_g(6, r->low).s, lumped_g(6, r->high).s, r->unit);
    double f = r->mistake_factor, fitted = size * f;
    if (n > 0 && (size_t)n < len && r->low <= fitted && fitted <= r->high &&
        (f < 1.0) == (size > r->high))
        snprintf(problem + n, len - (size_t)n, ": is this in %s? (%s %s = %s %s)",
                 r->mistake_unit, lumped_g(6, value).s, r->mistake_unit,
                 lumped_g(4, value * f).s, r->unit);
    return 1;
}

/* ------------------------------------------------------------------ the exact sum
 * CPython's math_fsum (Shewchuk's partials, its half-even fix-up across partials).  The
 * partials are non-overlapping doubles, so there are at most as many as bit positions of a
 * double (2098), and at most as many as summands. */
#define LUMPED_FSUM_PARTIALS 2100

int lumped_fsum(const double *xs, int64_t n_x, double *sum, char *msg, size_t msg_len) {
    double p[LUMPED_FSUM_PARTIALS];
    int64_t i, j, n = 0;
    double x, y, t, xsave, special_sum = 0.0, inf_sum = 0.0;
    volatile double hi, yr, lo = 0.0;
    for (int64_t k = 0; k < n_x; k++) {
        x = xs[k];
        xsave = x;
        for (i = j = 0; j < n; j++) {
            y = p[j];
            if (fabs(x) < fabs(y)) {
                t = x;
                x = y;
                y = t;
            }
            hi = x + y;
            yr = hi - x;
            lo = y - yr;
            if (lo != 0.0) p[i++] = lo;
            x = hi;
        }
        n = i;
        if (x != 0.0) {
            if (!isfinite(x)) {
                if (isfinite(xsave))
                    return lumped_fail(msg, msg_len, HEMO_LUMPED_OVERFLOW,
                                       "intermediate overflow in fsum");
                if (isinf(xsave)) inf_sum += xsave;
                special_sum += xsave;
                n = 0;
            } else if (n < LUMPED_FSUM_PARTIALS) {
                p[n++] = x;
            }
        }
    }
    if (special_sum != 0.0) {
        if (isnan(inf_sum))
            return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_INPUT, "-inf + inf in fsum");
        *sum = special_sum;
        return HEMO_LUMPED_OK;
    }
    hi = 0.0;
    if (n > 0) {
        hi = p[--n];
        while (n > 0) {
            x = hi;
            y = p[--n];
            hi = x + y;
            yr = hi - x;
            lo = y - yr;
            if (lo != 0.0) break;
        }
        if (n > 0 && ((lo < 0.0 && p[n - 1] < 0.0) || (lo > 0.0 && p[n - 1] > 0.0))) {
            y = lo * 2.0;
            x = hi + y;
            yr = x - hi;
            if (y == yr) hi = x;
        }
    }
    *sum = hi;
    return HEMO_LUMPED_OK;
}

/* ------------------------------------------------------------------ the activation */

HEMO_API double hemo_double_hill(double x, double m1, double m2, double tau1, double tau2) {
    double g1 = pow(x / tau1, m1);
    double g2 = pow(x / tau2, m2);
    return g1 / (1.0 + g1) / (1.0 + g2);
}

HEMO_API void hemo_double_hill_n(int64_t n, const double *x, double m1, double m2, double tau1,
                                 double tau2, double *out) {
    for (int64_t k = 0; k < n; k++) out[k] = hemo_double_hill(x[k], m1, m2, tau1, tau2);
}

#define PEAK_GRID 20001

HEMO_API double hemo_double_hill_peak(double m1, double m2, double tau1, double tau2) {
    /* the grid of numpy.linspace(0, 1, PEAK_GRID): k * step, the last point exactly 1 */
    const double step = 1.0 / (double)(PEAK_GRID - 1);
    int64_t best = 0;
    double y_best = hemo_double_hill(0.0, m1, m2, tau1, tau2);
    for (int64_t k = 1; k < PEAK_GRID; k++) { /* the first largest, as numpy.argmax */
        double x = k == PEAK_GRID - 1 ? 1.0 : (double)k * step;
        double y = hemo_double_hill(x, m1, m2, tau1, tau2);
        if (y > y_best) {
            y_best = y;
            best = k;
        }
    }
    int64_t k_lo = best > 0 ? best - 1 : 0;
    int64_t k_hi = best + 1 < PEAK_GRID ? best + 1 : PEAK_GRID - 1;
    double lo = k_lo == PEAK_GRID - 1 ? 1.0 : (double)k_lo * step;
    double hi = k_hi == PEAK_GRID - 1 ? 1.0 : (double)k_hi * step;
    const double invphi = (sqrt(5.0) - 1.0) / 2.0;
    for (int it = 0; it < 80; it++) {
        double a = hi - invphi * (hi - lo);
        double b = lo + invphi * (hi - lo);
        if (hemo_double_hill(a, m1, m2, tau1, tau2) > hemo_double_hill(b, m1, m2, tau1, tau2))
            hi = b;
        else
            lo = a;
    }
    double y_mid = hemo_double_hill(0.5 * (lo + hi), m1, m2, tau1, tau2);
    return y_mid > y_best ? y_mid : y_best; /* Python's max(y_best, y_mid) */
}

double lumped_activation(double t, double period, double m1, double m2, double tau1,
                         double tau2, double *cache) {
    if (!(cache[HEMO_ACT_M1] == m1 && cache[HEMO_ACT_M2] == m2 && cache[HEMO_ACT_TAU1] == tau1 &&
          cache[HEMO_ACT_TAU2] == tau2)) {
        cache[HEMO_ACT_PEAK] = hemo_double_hill_peak(m1, m2, tau1, tau2);
        cache[HEMO_ACT_M1] = m1;
        cache[HEMO_ACT_M2] = m2;
        cache[HEMO_ACT_TAU1] = tau1;
        cache[HEMO_ACT_TAU2] = tau2;
    }
    double x = t / period;
    x -= floor(x);
    return hemo_double_hill(x, m1, m2, tau1, tau2) / cache[HEMO_ACT_PEAK];
}

/* ------------------------------------------------------------------ stepping */

int lumped_check_step(double h, char *msg, size_t msg_len) {
    if (h >= 0.0 && isfinite(h)) return HEMO_LUMPED_OK;
    return lumped_fail(msg, msg_len, HEMO_LUMPED_BAD_INPUT,
                       "step size h = %s must be a finite number >= 0", lumped_repr(h).s);
}

int lumped_substeps(double h, double dt_max, int64_t max_substeps, int64_t *n, char *msg,
                    size_t msg_len) {
    double steps = ceil(h / dt_max - 1e-9);
    if (!(steps >= 1.0)) steps = 1.0; /* max(1, ...) */
    if (steps > 9007199254740992.0 || (max_substeps > 0 && steps > (double)max_substeps))
        return lumped_fail(msg, msg_len, HEMO_LUMPED_TOO_MANY_SUBSTEPS,
                           "the step h = %s s needs %s sub-steps of dt_max = %s s, above the "
                           "limit of %s per step. Fix: take shorter communication steps",
                           lumped_g(6, h).s, lumped_g(3, steps).s, lumped_g(3, dt_max).s,
                           lumped_g(6, max_substeps > 0 ? (double)max_substeps : 9007199254740992.0).s);
    *n = (int64_t)steps;
    return HEMO_LUMPED_OK;
}
