/* The layout fill (hemo_layout.h): the derived rows of a network's arrays from its primary
 * description and the parameters rho, mu, beta scales, Gamma values and area ratios.
 *
 * The one home of the formulas the rows hold: the tube laws' parameters, the friction
 * coefficient, the taper source's rest-state balance, the viscous wall's coefficients and
 * Young and Tsai's stenosis coefficients.  The Python package fills its layouts here
 * (src/hemo_fmu/network.py) and calls the formulas through ctypes (physics.py,
 * stenosis.py); a native FMU fills its layout here from the arrays in its resources.
 * The operations are in the order of the Python code they replaced (compiled with
 * -ffp-contract=off), so the rows are the same doubles (tests/test_layout_core.py). */
#include <inttypes.h>
#include <stdio.h>

#include "internal.h"

static const char *const law_names[N_LAWS] = {"elastic", "olufsen", "power"};

/* one line to msg (if any); returns HEMO_LAYOUT_INVALID */
static int layout_invalid(char *msg, size_t len, const char *what, int64_t k, const char *why) {
    if (msg != NULL && len > 0) {
        if (k >= 0)
            snprintf(msg, len, "%s %" PRId64 ": %s", what, k, why);
        else
            snprintf(msg, len, "%s: %s", what, why);
    }
    return HEMO_LAYOUT_INVALID;
}

/* The law of one vessel: its code and constants. */
typedef struct law_constants {
    int64_t law;
    double p0, k1, k2, k3, p_collapse;
} law_constants;

typedef struct law_values {
    double m, G, A0m, c0;
} law_values;

/* Olufsen's empirical wall stiffness Eh/r0 = k1 exp(k2 r0) + k3 [Pa] of a lumen radius r0 */
static double olufsen_stiffness(double r0, double k1, double k2, double k3) {
    return k1 * exp(k2 * r0) + k3;
}

/* (m, G, A0^m, c0) of a tube law at rest area A0 and elastic stiffness beta
 * (physics.law_parameters' formulas, docs/method.md "Tube laws"):
 *   elastic  m = 1/2, G = beta, c0^2 = beta sqrt(A0) / (2 rho)
 *   olufsen  m = -1/2, Eh/r0 = k1 exp(k2 r0) + k3, c0^2 = (2/3) (Eh/r0) / rho,
 *            G = (4/3) (Eh/r0) sqrt(A0)
 *   power    c0 from beta as elastic, m = rho c0^2 / (p0 - P_collapse), G = 2 rho c0^2 / A0^m */
static law_values tube_law_at(const law_constants *k, double A0, double beta, double rho) {
    law_values r;
    if (k->law == LAW_OLUFSEN) {
        double r0 = sqrt(A0 / HEMO_PI);
        double eh_r0 = olufsen_stiffness(r0, k->k1, k->k2, k->k3);
        r.m = -0.5;
        r.c0 = sqrt(2.0 / 3.0 * eh_r0 / rho);
        r.G = 4.0 / 3.0 * eh_r0 * sqrt(A0);
        r.A0m = 1.0 / sqrt(A0);
    } else if (k->law == LAW_POWER) {
        double c0 = sqrt(beta * sqrt(A0) / (2.0 * rho));
        r.c0 = c0;
        r.m = rho * c0 * c0 / (k->p0 - k->p_collapse);
        r.A0m = pow(A0, r.m);
        r.G = 2.0 * rho * c0 * c0 / r.A0m;
    } else {
        r.m = 0.5;
        r.G = beta;
        r.A0m = sqrt(A0);
        r.c0 = sqrt(beta * sqrt(A0) / (2.0 * rho));
    }
    return r;
}

/* a law's constants valid for the law (code, p0 above the collapse pressure) */
static int law_problem(const law_constants *k, char *msg, size_t len, const char *what,
                       int64_t i) {
    if (k->law < 0 || k->law >= N_LAWS)
        return layout_invalid(msg, len, what, i, "unknown tube law code (0 elastic, 1 olufsen, "
                              "2 power)");
    if (k->law == LAW_POWER && !(k->p0 > k->p_collapse))
        return layout_invalid(msg, len, what, i, "the power law needs p0 > P_collapse");
    return HEMO_LAYOUT_OK;
}

/* the point's rest area and (for the laws that use it) stiffness are usable */
static int point_problem(int64_t law, double A0, double beta, char *msg, size_t len,
                         const char *what, int64_t i) {
    if (!(A0 > 0.0 && isfinite(A0)))
        return layout_invalid(msg, len, what, i, "its rest area A0 is not a positive number");
    if (law != LAW_OLUFSEN && !(beta > 0.0 && isfinite(beta)))
        return layout_invalid(msg, len, what, i, "its stiffness beta (times its beta scale) is "
                              "not a positive number");
    return HEMO_LAYOUT_OK;
}

static double friction_coefficient(double gamma, double mu, double rho) {
    return 2.0 * HEMO_PI * (gamma + 2.0) * mu / rho;
}

static void young_tsai_coefficients(double A0, double A_s, double length, double mu,
                                    double rho, double Kv, double Kt, double *Rv, double *Rt) {
    double r0 = sqrt(A0 / HEMO_PI);
    if (isnan(Kv)) Kv = 32.0 * length / (2.0 * r0) * pow(A0 / A_s, 2.0);
    *Rv = Kv * mu / (2.0 * HEMO_PI * pow(r0, 3.0));
    *Rt = Kt * rho / (2.0 * A0 * A0) * pow(A0 / A_s - 1.0, 2.0);
}

static double young_tsai_inertance(double A0, double length, double rho, double Ku) {
    return Ku * rho * length / A0;
}

/* The wall of vessel v under the parameters: its term (VISC_NONE when the Gamma parameter is
 * 0) and the factor on its sampled Gamma(z) (or, when it has none, the uniform Gamma). */
typedef struct wall {
    double term;
    double scale;    /* Gamma(z) = scale * sampled Gamma(z) ... */
    double uniform;  /* ... + uniform */
} wall;

static wall wall_of(const hemo_primary *p, const hemo_layout_params *par, int64_t v) {
    wall w = {VISC_NONE, 0.0, 0.0};
    double g = par->Gamma[v], mid = p->gamma_mid[v];
    if (g == 0.0) return w;
    w.term = (double)p->visc_term[v];
    if (mid > 0.0)
        w.scale = g / mid;
    else
        w.uniform = g;
    return w;
}

static inline double wall_gamma(const wall *w, double sampled) {
    return w->uniform != 0.0 ? w->uniform : w->scale * sampled;
}

/* the viscous part's coefficient at a point: Gamma / A0 (Kelvin-Voigt), Gamma / sqrt(A0)
 * (openBF's: C_v rho) */
static double wall_coefficient(const wall *w, double A0, double sampled) {
    if (w->term == VISC_KELVIN_VOIGT) return wall_gamma(w, sampled) / A0;
    if (w->term == VISC_OPENBF) return wall_gamma(w, sampled) / sqrt(A0);
    return 0.0;
}

static law_constants constants_of(const hemo_primary *p, int64_t v) {
    law_constants k = {p->law[v], p->p0[v], p->k1[v], p->k2[v], p->k3[v], p->p_collapse[v]};
    return k;
}

static int params_problem(const hemo_primary *p, const hemo_layout_params *par, char *msg,
                          size_t len) {
    if (!(par->rho > 0.0 && isfinite(par->rho)))
        return layout_invalid(msg, len, "blood.rho", -1, "must be a positive number");
    if (!(par->mu >= 0.0 && isfinite(par->mu)))
        return layout_invalid(msg, len, "blood.mu", -1, "must be a number >= 0");
    for (int64_t v = 0; v < p->n_vessels; v++) {
        double s = par->beta_scale[v], g = par->Gamma[v];
        if (!(s > 0.0 && isfinite(s)))
            return layout_invalid(msg, len, "vessel", v, "its beta scale must be a positive "
                                  "number");
        if (!(g >= 0.0 && isfinite(g)))
            return layout_invalid(msg, len, "vessel", v, "its Gamma must be a number >= 0 Pa s m");
        if (g != 0.0 && p->visc_term[v] != VISC_KELVIN_VOIGT && p->visc_term[v] != VISC_OPENBF)
            return layout_invalid(msg, len, "vessel", v, "unknown viscous term code (1 "
                                  "Kelvin-Voigt, 2 openBF)");
        law_constants k = constants_of(p, v);
        if (law_problem(&k, msg, len, "vessel", v)) return HEMO_LAYOUT_INVALID;
    }
    for (int64_t s = 0; s < p->n_stenoses; s++) {
        double r = par->area_ratio[s];
        if (!(r > 0.0 && r <= 1.0))
            return layout_invalid(msg, len, "stenosis", s, "its area ratio A_s / A0 must be in "
                                  "(0, 1]");
    }
    return HEMO_LAYOUT_OK;
}

/* One vessel's cells, faces and ends. */
static int fill_vessel(const hemo_primary *p, const hemo_layout_params *par, int64_t v,
                       double *cp, double *fp, double *ep, double *end_visc, char *msg,
                       size_t len) {
    int64_t nc = p->n_cells, nf = p->n_cells + p->n_vessels, ne = 2 * p->n_vessels;
    int64_t s = p->vstart[v], n = p->vn[v], f0 = s + v;
    double rho = par->rho, scale = par->beta_scale[v], dz = p->dz[v];
    law_constants k = constants_of(p, v);
    int tapered = p->tapered[v] != 0;
    if (n < 1 || s < 0 || s + n > nc)
        return layout_invalid(msg, len, "vessel", v, "its cell range is outside the cells");
    if (!(dz > 0.0 && isfinite(dz)))
        return layout_invalid(msg, len, "vessel", v, "its cell length dz is not a positive "
                              "number");
    if (tapered && k.law != LAW_ELASTIC) {
        char why[320];
        snprintf(why, sizeof why, "a tapered vessel with the '%s' tube law is not supported "
                 "(the well-balanced taper source is the elastic law's). Fix: give the vessel "
                 "one radius (and stiffness), or split it into uniform vessels",
                 law_names[k.law]);
        return layout_invalid(msg, len, "vessel", v, why);
    }
    wall w = wall_of(p, par, v);
    double kr = friction_coefficient(p->profile[v], par->mu, rho);
    /* faces (the ends' law is their faces') */
    for (int64_t j = 0; j <= n; j++) {
        int64_t f = f0 + j;
        double A0 = p->face_A0[f], beta = scale * p->face_beta[f];
        if (point_problem(k.law, A0, beta, msg, len, "vessel", v)) return HEMO_LAYOUT_INVALID;
        law_values l = tube_law_at(&k, A0, beta, rho);
        ROW(fp, F_BETA, nf)[f] = l.G;
        ROW(fp, F_A0, nf)[f] = A0;
        ROW(fp, F_VISC, nf)[f] = w.term == VISC_KELVIN_VOIGT ? wall_coefficient(&w, A0, p->face_Gamma[f])
                                                             : 0.0;
        if (j == 0 || j == n) {
            int64_t e = 2 * v + (j == n ? 1 : 0);
            ROW(ep, E_M, ne)[e] = l.m;
            ROW(ep, E_BETA, ne)[e] = l.G;
            ROW(ep, E_A0, ne)[e] = A0;
            ROW(ep, E_SQRTA0, ne)[e] = l.A0m;
            ROW(ep, E_P0, ne)[e] = k.p0;
            ROW(ep, E_C0, ne)[e] = l.c0;
            if (end_visc != NULL) {
                end_visc[e] = w.term;
                end_visc[ne + e] = wall_coefficient(&w, A0, p->face_Gamma[f]);
            }
        }
    }
    for (int64_t i = 0; i < n; i++) {
        int64_t c = s + i;
        double A0 = p->cell_A0[c], beta = scale * p->cell_beta[c];
        if (point_problem(k.law, A0, beta, msg, len, "vessel", v)) return HEMO_LAYOUT_INVALID;
        law_values l = tube_law_at(&k, A0, beta, rho);
        ROW(cp, C_BETA, nc)[c] = l.G;
        ROW(cp, C_A0, nc)[c] = A0;
        ROW(cp, C_SQRTA0, nc)[c] = l.A0m;
        ROW(cp, C_M, nc)[c] = l.m;
        ROW(cp, C_P0, nc)[c] = k.p0;
        ROW(cp, C_KR, nc)[c] = kr;
        ROW(cp, C_DZ, nc)[c] = dz;
        ROW(cp, C_C0, nc)[c] = l.c0;
        double dbeta = 0.0, dsqrt = 0.0, bal = 0.0;
        if (tapered) {
            /* the taper source's slopes and the rest-state balance: the face flux
             * difference of beta A0^(3/2) / (3 rho) minus the continuous source at A = A0,
             * so that the rest state stays at rest (O(dz^2) for a smooth taper) */
            int64_t f = f0 + i;
            double b0 = scale * p->face_beta[f], b1 = scale * p->face_beta[f + 1];
            double a0 = p->face_A0[f], a1 = p->face_A0[f + 1];
            dbeta = (b1 - b0) / dz;
            dsqrt = (sqrt(a1) - sqrt(a0)) / dz;
            double g0 = b0 * p->face_A0_15[f] / (3.0 * rho);
            double g1 = b1 * p->face_A0_15[f + 1] / (3.0 * rho);
            double src_rest = -(dbeta * (2.0 / 3.0 * p->cell_A0_15[c] - A0 * sqrt(A0))
                                - beta * A0 * dsqrt) / rho;
            bal = (g1 - g0) / dz - src_rest;
        }
        ROW(cp, C_DBETA, nc)[c] = dbeta;
        ROW(cp, C_DSQRTA0, nc)[c] = dsqrt;
        ROW(cp, C_BAL, nc)[c] = bal;
        ROW(cp, C_TAPER, nc)[c] = tapered ? 1.0 : 0.0;
        ROW(cp, C_VISC, nc)[c] = w.term;
        /* openBF's C_v = Gamma / (rho sqrt(A0)) */
        ROW(cp, C_CV, nc)[c] = w.term == VISC_OPENBF ? wall_gamma(&w, p->cell_Gamma[c])
                                                           / (rho * sqrt(A0))
                                                     : 0.0;
    }
    return HEMO_LAYOUT_OK;
}

static int probe_rows(const hemo_primary *p, const hemo_layout_params *par, int64_t n,
                      const int64_t *vessel, const double *A0, const double *beta,
                      const double *Gamma, double *probe_par, char *msg, size_t len) {
    for (int64_t k = 0; k < n; k++) {
        int64_t v = vessel[k];
        if (v < 0 || v >= p->n_vessels)
            return layout_invalid(msg, len, "probe point", k, "its vessel is not in the network");
        law_constants c = constants_of(p, v);
        double b = par->beta_scale[v] * beta[k];
        if (point_problem(c.law, A0[k], b, msg, len, "probe point", k)) return HEMO_LAYOUT_INVALID;
        law_values l = tube_law_at(&c, A0[k], b, par->rho);
        wall w = wall_of(p, par, v);
        double *row = probe_par + k * N_PROBE_PAR;
        row[PR_G] = l.G;
        row[PR_A0M] = l.A0m;
        row[PR_P0] = c.p0;
        row[PR_M] = l.m;
        row[PR_VISC_K] = wall_coefficient(&w, A0[k], Gamma[k]);
        row[PR_VISC_TERM] = w.term;
    }
    return HEMO_LAYOUT_OK;
}

HEMO_API int hemo_layout_probe_rows(const hemo_primary *p, const hemo_layout_params *par,
                                    int64_t n, const int64_t *vessel, const double *A0,
                                    const double *beta, const double *Gamma, double *probe_par,
                                    char *msg, size_t len) {
    if (params_problem(p, par, msg, len)) return HEMO_LAYOUT_INVALID;
    return probe_rows(p, par, n, vessel, A0, beta, Gamma, probe_par, msg, len);
}

HEMO_API int hemo_layout_fill(const hemo_primary *p, const hemo_layout_params *par, double *cp,
                              double *fp, double *ep, double *probe_par, double *end_visc,
                              char *msg, size_t len) {
    if (params_problem(p, par, msg, len)) return HEMO_LAYOUT_INVALID;
    int64_t ne = 2 * p->n_vessels;
    for (int64_t v = 0; v < p->n_vessels; v++)
        if (fill_vessel(p, par, v, cp, fp, ep, end_visc, msg, len)) return HEMO_LAYOUT_INVALID;
    for (int64_t e = 0; e < ne; e++) {
        ROW(ep, E_STEN, ne)[e] = 0.0;
        ROW(ep, E_STEN_RV, ne)[e] = 0.0;
        ROW(ep, E_STEN_RT, ne)[e] = 0.0;
        ROW(ep, E_STEN_L, ne)[e] = 0.0;
    }
    for (int64_t s = 0; s < p->n_stenoses; s++) {
        int64_t e = p->sten_end[s];
        double A0 = p->sten_A0[s], length = p->sten_length[s], Rv, Rt;
        if (e < 0 || e >= ne)
            return layout_invalid(msg, len, "stenosis", s, "its upstream end is not in the "
                                  "network");
        if (!(A0 > 0.0 && isfinite(A0) && length > 0.0 && isfinite(length)))
            return layout_invalid(msg, len, "stenosis", s, "its A0 and length must be positive "
                                  "numbers");
        double A_s = par->area_ratio[s] * A0;
        young_tsai_coefficients(A0, A_s, length, par->mu, par->rho, p->sten_Kv[s],
                                p->sten_Kt[s], &Rv, &Rt);
        ROW(ep, E_STEN, ne)[e] = 1.0;
        ROW(ep, E_STEN_RV, ne)[e] = Rv;
        ROW(ep, E_STEN_RT, ne)[e] = Rt;
        ROW(ep, E_STEN_L, ne)[e] = young_tsai_inertance(A0, length, par->rho, p->sten_Ku[s]);
    }
    if (p->n_probes > 0)
        return probe_rows(p, par, p->n_probes, p->probe_vessel, p->probe_A0, p->probe_beta,
                          p->probe_Gamma, probe_par, msg, len);
    return HEMO_LAYOUT_OK;
}

HEMO_API int hemo_law_parameters(int64_t law, int64_t n, const double *A0, const double *beta,
                                 double rho, double p0, double k1, double k2, double k3,
                                 double p_collapse, double *m, double *G, double *A0m,
                                 double *c0, char *msg, size_t len) {
    law_constants k = {law, p0, k1, k2, k3, p_collapse};
    if (law_problem(&k, msg, len, "tube law", -1)) return HEMO_LAYOUT_INVALID;
    if (law != LAW_OLUFSEN && beta == NULL)
        return layout_invalid(msg, len, "tube law", -1, "the elastic and power laws need beta");
    for (int64_t i = 0; i < n; i++) {
        law_values l = tube_law_at(&k, A0[i], law == LAW_OLUFSEN ? 0.0 : beta[i], rho);
        m[i] = l.m;
        G[i] = l.G;
        A0m[i] = l.A0m;
        c0[i] = l.c0;
    }
    return HEMO_LAYOUT_OK;
}

HEMO_API double hemo_olufsen_stiffness(double r0, double k1, double k2, double k3) {
    return olufsen_stiffness(r0, k1, k2, k3);
}

HEMO_API double hemo_friction_coefficient(double gamma, double mu, double rho) {
    return friction_coefficient(gamma, mu, rho);
}

HEMO_API void hemo_young_tsai_coefficients(double A0, double A_s, double length, double mu,
                                           double rho, double Kv, double Kt, double *Rv,
                                           double *Rt) {
    young_tsai_coefficients(A0, A_s, length, mu, rho, Kv, Kt, Rv, Rt);
}

HEMO_API double hemo_young_tsai_inertance(double A0, double length, double rho, double Ku) {
    return young_tsai_inertance(A0, length, rho, Ku);
}
