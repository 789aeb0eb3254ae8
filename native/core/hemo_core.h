/* hemo-fmu's solver core: the 1D blood-flow equations on one flat array of all cells.
 *
 * C11 with libc, libm and the platform's threads; no Python.  The same library serves the
 * Python package (through ctypes, src/hemo_fmu/core.py) and the native FMUs.
 *
 * The caller owns every array (the layout of src/hemo_fmu/network.py, rows in layout.h):
 * hemo_create keeps pointers to them, allocates the core's own scratch, and
 * hemo_advance steps the arrays in place.  Arrays are C-ordered, double or int64_t. */
#ifndef HEMO_CORE_H
#define HEMO_CORE_H

#include <stdint.h>

/* exported from the core's own library; a native FMU, which compiles the core into its
 * binary, defines HEMO_API as empty (only its fmi2* / fmi3* functions are exported) */
#ifndef HEMO_API
#ifdef _WIN32
#define HEMO_API __declspec(dllexport)
#else
#define HEMO_API __attribute__((visibility("default")))
#endif
#endif

/* the layout fill: the arrays' derived rows from a network's primary description */
#include "hemo_layout.h"

#define HEMO_CORE_ABI 9  /* raised whenever hemo_arrays or a signature changes */

typedef struct hemo_arrays {
    /* sizes */
    int64_t n_cells, n_faces, n_ends, n_vessels, n_nodes, n_tasks, n_waveforms, n_probes,
        n_field_cells, n_groups;
    /* what evolves: the cells, the boundary states, AB2's last rates, the clock
     * (CLK_*), the volume through each end, the ports' own state (S_* rows x ends) */
    double *A, *Q, *UbA, *UbQ, *PhiA_prev, *PhiQ_prev, *clock, *vol, *pstate;
    /* fixed by the layout: cell and face parameters (C_*, F_* rows), vessel cell ranges */
    const double *cp, *fp;
    const int64_t *vstart, *vn;
    /* how threads share the work: vessel groups and boundary task groups (pointers,
     * n_groups + 1 each) */
    const int64_t *groups, *task_groups;
    /* the ends: parameters and port inputs (E_* rows x ends), port kinds, junction
     * nodes (node_end[node_ptr[k] .. node_ptr[k+1]]) and boundary tasks (task k solves
     * the ends task_end[task_ptr[k] ..]: one port end if task_node[k] < 0, else that node) */
    double *ep;
    const int64_t *ekind, *node_ptr, *node_end, *task_ptr, *task_end, *task_node;
    /* waveform tables: kind, table pointers (n_waveforms + 1), times, values, parameters
     * (n_waveforms x WP_*) */
    const int64_t *wf_kind, *wf_ptr;
    const double *wf_t, *wf_v, *wf_par;
    /* probes: two points each (>= 0 a cell, < 0 the boundary state of end -p-1), the
     * weight of the second, the probe's parameters (PR_* columns of layout.h: the tube
     * law there and its wall's viscous part); the cells whose (A, Q) a field records */
    const int64_t *probe_cells;
    const double *probe_weights, *probe_par;
    const int64_t *field_cells;
} hemo_arrays;

typedef struct hemo_sim hemo_sim;

/* The core's ABI version (HEMO_CORE_ABI), so a caller can refuse a mismatched library. */
HEMO_API int hemo_core_abi(void);

/* A simulation over the caller's arrays, or NULL when memory runs out.  Threads
 * (n_groups > 1) start on the first threaded hemo_advance and end in hemo_free. */
HEMO_API hemo_sim *hemo_create(const hemo_arrays *arrays);
HEMO_API void hemo_free(hemo_sim *sim);

/* Advance from clock[CLK_T] to exactly t_end with the integrator (INT_HANCOCK, INT_AB2)
 * at Courant number cfl; rho the blood density [kg/m^3].  Probe samples at
 * sample_t0 + k sample_dt (k < n_samples) go to samples[k][probe][SMP_*: P (total:
 * elastic + the wall's viscous part), Q, A, u, P_elastic]; field
 * rows (at most n_field_rows) to field_A, field_Q [k][field cell].  Returns OK or a
 * status code, with info = [where (cell, end or node), status, Newton iterations] and
 * *residual the failed Newton solve's last residual. */
HEMO_API int hemo_advance(hemo_sim *sim, double t_end, double sample_t0, double sample_dt,
                          int64_t n_samples, int64_t max_steps, double cfl, double rho,
                          int integrator, double *samples, double *field_A, double *field_Q,
                          int64_t n_field_rows, int64_t *info, double *residual);

/* The threads a simulation runs on now (its vessel groups, 1 when serial). */
HEMO_API int hemo_threads(const hemo_sim *sim);

/* A Windkessel capacitor over h with the inflow q held (for tests and lumped callers):
 * C dP/dt = q - (P - P_out)/R2 solved exactly. */
HEMO_API double hemo_relaxed_capacitor_pressure(double p_c, double q_in, double h, double R2,
                                                double C, double p_out);

/* The blood in the vessels [m^3]: the sum over the n cells of A dz (compensated). */
HEMO_API double hemo_vessel_volume(int64_t n, const double *A, const double *dz);

/* The lumped (0D) models: the left heart, the 3-element Windkessel, the venous return. */
#include "hemo_lumped.h"

/* The method's pointwise formulas (tube_law.h, ports.c, waveforms.c, fluxes.c), for callers
 * outside the time loop and for tests: the tube law P(A) and its inverse, the wave speed,
 * the inverse of the invariants, the momentum flux's pressure part, the flow out of an end,
 * the two Newton solves of the ports, a waveform's value, a vessel's face health. */
HEMO_API double hemo_pressure(double A, double G, double A0m, double p0, double m);
HEMO_API double hemo_area_from_pressure(double P, double G, double A0m, double p0, double m);
HEMO_API double hemo_wave_speed(double A, double G, double rho, double m);
HEMO_API double hemo_area_from_invariants(double w_out, double w_in, double G, double rho,
                                          double m);
HEMO_API double hemo_pressure_flux(double A, double G, double rho, double m);
HEMO_API double hemo_outward_flow(double a, double w, double k, double m);
HEMO_API double hemo_area_for_outward_flow(double q_out, double w, double k, double a_guess,
                                           double m);
HEMO_API double hemo_area_for_thevenin(double p_src, double R, double w, double k, double G,
                                       double A0m, double p0, double a_guess, double m);
HEMO_API double hemo_waveform_value(const int64_t *wf_kind, const int64_t *wf_ptr,
                                    const double *wf_t, const double *wf_v, const double *wf_par,
                                    int64_t w, double t);
HEMO_API double hemo_faces_health(int64_t f0, int64_t n, const double *LAM, const double *SUB);
/* the wall's viscous part of the pressure (term VISC_*, coefficient k) at area A, dA/dt */
HEMO_API double hemo_viscous_pressure(double term, double k, double area, double dadt);
/* openBF's viscous operator over n cells (Q in place; scratch: 2 n doubles) */
HEMO_API void hemo_openbf_viscous_step(int64_t n, const double *Cv, double dt, double dz,
                                       double *Q, double *scratch);

#endif
