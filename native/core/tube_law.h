/* The tube-law family and the Riemann invariants of 1D blood flow in (A, Q).
 *
 * One family with exponent m and stiffness G [Pa m^(-2m)]:
 *     P = p0 + (G / (2m)) (A^m - A0^m),    c^2 = G A^m / (2 rho),
 * the elastic law is m = 1/2 (G = beta, A0^m = sqrt(A0)), Olufsen's m = -1/2, the power
 * law any m (docs/method.md, "Tube laws").  The elastic exponent takes square roots, so
 * the elastic law costs what it did before the family.  SI units throughout.
 *
 * The operations are written in the order of the reference (numba) kernel they replace,
 * so that the core reproduces its results to the bit (compiled with -ffp-contract=off). */
#ifndef HEMO_TUBE_LAW_H
#define HEMO_TUBE_LAW_H

#include <math.h>

/* pi as a double (Python's math.pi; M_PI is not standard C) */
#define HEMO_PI 3.141592653589793

/* Python's max(a, b) and min(a, b): b only when it is strictly larger (smaller) */
static inline double py_max(double a, double b) { return b > a ? b : a; }
static inline double py_min(double a, double b) { return b < a ? b : a; }

/* A^m, by a square root for the elastic exponent */
static inline double area_power(double A, double m) {
    return m == 0.5 ? sqrt(A) : pow(A, m);
}

/* A^(m/2): the area dependence of the wave speed */
static inline double speed_power(double A, double m) {
    return m == 0.5 ? sqrt(sqrt(A)) : pow(A, 0.5 * m);
}

/* P(A) = p0 + (G / (2m)) (A^m - A0^m) [Pa] */
static inline double pressure(double A, double G, double A0m, double p0, double m) {
    return p0 + G / (2.0 * m) * (area_power(A, m) - A0m);
}

/* dP/dA = G A^(m-1) / 2 = rho c^2 / A */
static inline double pressure_slope(double A, double G, double m) {
    if (m == 0.5) return G / (2.0 * sqrt(A));
    return G * area_power(A, m) / (2.0 * A);
}

/* A(P), or -1 when the law has no area for P */
static inline double area_from_pressure(double P, double G, double A0m, double p0, double m) {
    double s = A0m + (2.0 * m) * (P - p0) / G;  /* = A^m */
    if (s <= 0.0) return -1.0;
    if (m == 0.5) return s * s;
    return pow(s, 1.0 / m);
}

/* c = sqrt(G A^m / (2 rho)) [m/s] */
static inline double wave_speed(double A, double G, double rho, double m) {
    return sqrt(G * area_power(A, m) / (2.0 * rho));
}

/* 2/m: the invariants are u +- (2/m) c */
static inline double invariant_factor(double m) { return 2.0 / m; }

/* the area of wave speed c, from c = k A^(m/2), k = sqrt(G / (2 rho)) */
static inline double area_from_wave_speed(double c, double k, double m) {
    if (m == 0.5) {
        double r = c / k, r2 = r * r;
        return r2 * r2;
    }
    return pow(c / k, 2.0 / m);
}

/* the exact inverse of the invariants for the area: c = m (w_out - w_in) / 4 */
static inline double area_from_invariants(double w_out, double w_in, double G, double rho,
                                          double m) {
    double d = w_out - w_in;
    if (m == 0.5) {
        double r = rho / G;
        return d * d * d * d / 1024.0 * r * r;
    }
    return area_from_wave_speed(0.25 * m * d, sqrt(G / (2.0 * rho)), m);
}

/* (1/rho) int_0^A a dP/da da = G A^(m+1) / (2 rho (m+1)): the momentum flux's pressure part */
static inline double pressure_flux(double A, double G, double rho, double m) {
    return G * A * area_power(A, m) * (1.0 / (2.0 * (m + 1.0) * rho));
}

/* F2 = Q^2/A + the pressure flux */
static inline double momentum_flux(double A, double Q, double G, double rho, double m) {
    return Q * Q / A + pressure_flux(A, G, rho, m);
}

/* the flow out of a vessel end at area a whose outgoing invariant is w, k = sqrt(G/(2 rho)) */
static inline double outward_flow(double a, double w, double k, double m) {
    return a * (w - invariant_factor(m) * k * speed_power(a, m));
}

/* (q, H, dq/dA, dH/dA) of a vessel end at area a, outgoing invariant w (outward
 * orientation): u = w - (2/m) c(a), q = a u, H = P + rho u^2 / 2 */
typedef struct { double q, H, dq, dH; } end_terms;

static inline end_terms end_state(double a, double w, double G, double A0m, double p0,
                                  double m, double rho) {
    double k = sqrt(G / (2.0 * rho));
    double c = k * speed_power(a, m);
    double u = w - invariant_factor(m) * c;
    end_terms r;
    r.q = a * u;
    r.H = pressure(a, G, A0m, p0, m) + 0.5 * rho * u * u;
    r.dq = u - c;
    r.dH = rho * c * (c - u) / a;
    return r;
}

#endif
