/* The tree unit: a network (its layout written by hemo_fmu.fmu.unit_file from the same
 * arrays hemo_fmu.simulation hands the core) stepped by the core, with the tree FMU's
 * semantics of hemo_fmu.fmu.tree_unit.TreeUnit: inputs and tunable parameters written into
 * the end parameters at every step, step-mean port flows from the volume through each end,
 * port pressures at the end of the step, probes sampled at the end of the step. */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../core/hemo_core.h"
#include "../core/layout.h"
#include "instance.h"

enum { SZ_CELLS, SZ_FACES, SZ_ENDS, SZ_VESSELS, SZ_NODES, SZ_TASKS, SZ_WAVEFORMS, SZ_PROBES,
       N_SIZES };
/* the "controls" section (blood.rho is a variable: its value is the one advanced with) */
enum { CT_DT_PER_CFL, CT_SECONDS_PER_CELL_STEP, CT_MAX_STEP_SECONDS, CT_MAX_STEPS,
       CT_INTEGRATOR, N_CONTROLS };

/* where a variable acts: the end-parameter row it is written to, or what it reads */
typedef enum {
    T_NONE, T_EP, T_CFL, T_THREADS, T_PORT_Q, T_PORT_P, T_PORT_PE, T_WK_PC, T_WK_QVEN, T_PROBE_P,
    T_PROBE_Q, T_PROBE_PE, T_VOLUME, T_RHO, T_MU, T_BETA_SCALE, T_GAMMA, T_AREA_RATIO, T_FIELD_A, T_FIELD_Q,
    T_FIELD_P
} target_kind;

typedef struct target {
    target_kind kind;
    int row; /* E_* for T_EP */
    int64_t index; /* the end, probe or vessel */
} target;

typedef struct tree_unit {
    int64_t size[N_SIZES];
    double controls[N_CONTROLS];
    hemo_arrays a;
    /* what evolves (owned), and its initial values (the unit file's) */
    double *state; /* A, Q, PhiA_prev, PhiQ_prev | UbA, UbQ, vol | clock | pstate | ep */
    int64_t state_n;
    const double *initial[10];
    double *samples, *vol0, *ven0;
    const int64_t *group_ptr, *group_flat, *task_group_flat;
    int64_t n_thread_options;
    hemo_sim *sim;
    int64_t sim_option; /* the thread option the simulation was made for */
    target *targets;
    int64_t k_cfl, k_threads, k_rho, k_mu;
    /* the layout fill (hemo_layout.h): the primary description (the unit file's pr_*), the
     * variables of its parameters, the rows it writes (owned) */
    hemo_primary primary;
    int64_t n_stenoses, *k_beta, *k_gamma, *k_area;
    double *beta_scale, *gamma, *area_ratio;
    double *cp, *fp, *probe_par, *end_visc_rows;
    double rest_dt_built; /* min dz / c0 of the built rows: the cost estimate's reference */
    int fill_needed;
    const double *end_visc, *z_cells;
    const char **vessel_names, **node_names, **port_names;
    char *vessel_text, *node_text, *port_text;
} tree_unit;

static const char *const STATE_ARRAYS[] = {"A", "Q", "PhiA_prev", "PhiQ_prev", "UbA", "UbQ",
                                           "vol", "clock", "pstate", "ep"};

static int64_t state_count(const tree_unit *u, int k)
{
    int64_t nc = u->size[SZ_CELLS], ne = u->size[SZ_ENDS];
    switch (k) {
    case 0: case 1: case 2: case 3: return nc;
    case 4: case 5: case 6: return ne;
    case 7: return N_CLOCK;
    case 8: return (int64_t)N_PORT_STATE * ne;
    default: return (int64_t)N_END_PARAMS * ne;
    }
}

static tree_unit *unit_of(hemo_instance *inst) { return inst->unit; }

static const void *need(hemo_instance *inst, const char *name, int type, int64_t count)
{
    const uf_section *s = inst_section(inst, name, type, count);
    return s ? s->data : NULL;
}

static int lines(hemo_instance *inst, const char *name, int64_t n, char **text, const char ***out)
{
    const uf_section *s = inst_section(inst, name, UF_TEXT, 0);
    if (!s) return -1;
    *text = malloc((size_t)s->count + 1);
    *out = calloc((size_t)(n > 0 ? n : 1), sizeof **out);
    if (!*text || !*out) return -1;
    memcpy(*text, s->data, (size_t)s->count);
    (*text)[s->count] = '\0';
    char *p = *text;
    for (int64_t k = 0; k < n; k++) {
        (*out)[k] = p;
        char *nl = strchr(p, '\n');
        if (!nl) return k == n - 1 ? 0 : -1;
        *nl = '\0';
        p = nl + 1;
    }
    return 0;
}

/* every index the core follows stays inside its array (a crafted file must not make the
 * core read or write outside them) */
static int in_range(const int64_t *v, int64_t n, int64_t lo, int64_t hi)
{
    for (int64_t i = 0; i < n; i++)
        if (v[i] < lo || v[i] > hi) return 0;
    return 1;
}

/* pointers p[0..n]: from 0, never decreasing, ending at most at limit */
static int monotone(const int64_t *p, int64_t n, int64_t limit)
{
    if (p[0] != 0 || p[n] > limit) return 0;
    for (int64_t i = 0; i < n; i++)
        if (p[i + 1] < p[i]) return 0;
    return 1;
}

static hemo_status check_layout(hemo_instance *inst, tree_unit *u, const int64_t *node_ptr_n,
                                const int64_t *wf_counts)
{
    const hemo_arrays *a = &u->a;
    int64_t nc = a->n_cells, ne = a->n_ends, nv = a->n_vessels;
    int ok = nv >= 1 && ne == 2 * nv && a->n_faces == nc + nv;
    for (int64_t v = 0; ok && v < nv; v++)
        ok = a->vn[v] >= 2 && a->vstart[v] == (v ? a->vstart[v - 1] + a->vn[v - 1] : 0);
    ok = ok && a->vstart[nv - 1] + a->vn[nv - 1] == nc;
    ok = ok && in_range(a->ekind, ne, K_JUNCTION, K_WINDKESSEL);
    ok = ok && monotone(a->node_ptr, a->n_nodes, node_ptr_n[1]) &&
         in_range(a->node_end, a->node_ptr[a->n_nodes], 0, ne - 1);
    ok = ok && monotone(a->task_ptr, a->n_tasks, ne) && a->task_ptr[a->n_tasks] == ne &&
         in_range(a->task_end, ne, 0, ne - 1) &&
         in_range(a->task_node, a->n_tasks, -1, a->n_nodes - 1);
    ok = ok && monotone(a->wf_ptr, a->n_waveforms, wf_counts[0]) &&
         in_range(a->wf_kind, a->n_waveforms, WF_TABLE, WF_CONSTANT);
    ok = ok && in_range(a->probe_cells, 2 * a->n_probes, -ne, nc - 1);
    for (int64_t e = 0; ok && e < ne; e++) {
        double w = a->ep[E_WF * ne + e];
        ok = w == -1.0 || (w >= 0.0 && w < (double)a->n_waveforms && w == floor(w));
    }
    for (int64_t o = 0; ok && o < u->n_thread_options; o++) {
        int64_t g0 = u->group_ptr[o], g1 = u->group_ptr[o + 1];
        ok = g1 - g0 >= 2 && u->group_flat[g0] == 0 && u->group_flat[g1 - 1] == nv &&
             u->task_group_flat[g0] == 0 && u->task_group_flat[g1 - 1] == a->n_tasks &&
             in_range(u->group_flat + g0, g1 - g0, 0, nv) &&
             in_range(u->task_group_flat + g0, g1 - g0, 0, a->n_tasks);
    }
    if (!ok)
        return inst_error(inst, "unit file: the network's arrays are inconsistent (an index "
                                "outside its array). Fix: rebuild the FMU with hemo-fmu build");
    return ST_OK;
}

static double rest_time_step(const tree_unit *u, const double *cp)
{
    int64_t nc = u->a.n_cells;
    double dt = INFINITY;
    for (int64_t i = 0; i < nc; i++) dt = fmin(dt, cp[C_DZ * nc + i] / cp[C_C0 * nc + i]);
    return dt;
}

/* the primary description (the unit file's pr_* sections, network.PrimaryLayout) and the
 * rows the fill writes, owned by the unit (the file's cp, fp, probe_par, end_visc are the
 * rows as built) */
static hemo_status read_primary(hemo_instance *inst, tree_unit *u)
{
    hemo_primary *p = &u->primary;
    int64_t nv = u->a.n_vessels, nc = u->a.n_cells, nf = u->a.n_faces;
    const uf_section *sa = inst_section(inst, "pr_sten_A0", UF_F64, 0),
                     *pv = inst_section(inst, "pr_probe_vessel", UF_I64, 0);
    if (!sa || !pv) return ST_ERROR;
    int64_t ns = sa->count, np = pv->count;
    if (np != u->a.n_probes)
        return inst_error(inst, "unit file: the primary's probes are not the network's. Fix: rebuild");
    p->n_vessels = nv;
    p->n_cells = nc;
    p->n_stenoses = u->n_stenoses = ns;
    p->n_probes = np;
    p->vstart = need(inst, "pr_vstart", UF_I64, nv);
    p->vn = need(inst, "pr_vn", UF_I64, nv);
    p->law = need(inst, "pr_law", UF_I64, nv);
    p->tapered = need(inst, "pr_tapered", UF_I64, nv);
    p->visc_term = need(inst, "pr_visc_term", UF_I64, nv);
    p->p0 = need(inst, "pr_p0", UF_F64, nv);
    p->k1 = need(inst, "pr_k1", UF_F64, nv);
    p->k2 = need(inst, "pr_k2", UF_F64, nv);
    p->k3 = need(inst, "pr_k3", UF_F64, nv);
    p->p_collapse = need(inst, "pr_p_collapse", UF_F64, nv);
    p->profile = need(inst, "pr_profile", UF_F64, nv);
    p->dz = need(inst, "pr_dz", UF_F64, nv);
    p->gamma_mid = need(inst, "pr_gamma_mid", UF_F64, nv);
    p->cell_A0 = need(inst, "pr_cell_A0", UF_F64, nc);
    p->cell_beta = need(inst, "pr_cell_beta", UF_F64, nc);
    p->cell_Gamma = need(inst, "pr_cell_Gamma", UF_F64, nc);
    p->cell_A0_15 = need(inst, "pr_cell_A0_15", UF_F64, nc);
    p->face_A0 = need(inst, "pr_face_A0", UF_F64, nf);
    p->face_beta = need(inst, "pr_face_beta", UF_F64, nf);
    p->face_Gamma = need(inst, "pr_face_Gamma", UF_F64, nf);
    p->face_A0_15 = need(inst, "pr_face_A0_15", UF_F64, nf);
    p->sten_end = need(inst, "pr_sten_end", UF_I64, ns);
    p->sten_A0 = sa->data;
    p->sten_length = need(inst, "pr_sten_length", UF_F64, ns);
    p->sten_Kv = need(inst, "pr_sten_Kv", UF_F64, ns);
    p->sten_Kt = need(inst, "pr_sten_Kt", UF_F64, ns);
    p->sten_Ku = need(inst, "pr_sten_Ku", UF_F64, ns);
    p->probe_vessel = pv->data;
    p->probe_A0 = need(inst, "pr_probe_A0", UF_F64, np);
    p->probe_beta = need(inst, "pr_probe_beta", UF_F64, np);
    p->probe_Gamma = need(inst, "pr_probe_Gamma", UF_F64, np);
    if (!p->vstart || !p->vn || !p->law || !p->tapered || !p->visc_term || !p->p0 || !p->k1 ||
        !p->k2 || !p->k3 || !p->p_collapse || !p->profile || !p->dz || !p->gamma_mid ||
        !p->cell_A0 || !p->cell_beta || !p->cell_Gamma || !p->cell_A0_15 || !p->face_A0 ||
        !p->face_beta || !p->face_Gamma || !p->face_A0_15 || !p->sten_end || !p->sten_length ||
        !p->sten_Kv || !p->sten_Kt || !p->sten_Ku || !p->probe_A0 || !p->probe_beta ||
        !p->probe_Gamma)
        return ST_ERROR;
    for (int64_t v = 0; v < nv; v++)
        if (p->vstart[v] != u->a.vstart[v] || p->vn[v] != u->a.vn[v])
            return inst_error(inst, "unit file: the primary's vessels are not the network's. Fix: rebuild");
    if (!in_range(p->sten_end, ns, 0, u->a.n_ends - 1) || !in_range(p->probe_vessel, np, 0, nv - 1))
        return inst_error(inst, "unit file: the primary points outside the network. Fix: rebuild");
    u->cp = malloc((size_t)N_CELL_PARAMS * (size_t)nc * sizeof(double));
    u->fp = malloc((size_t)N_FACE_PARAMS * (size_t)nf * sizeof(double));
    u->probe_par = malloc((size_t)(np > 0 ? np : 1) * N_PROBE_PAR * sizeof(double));
    u->end_visc_rows = malloc((size_t)2 * (size_t)u->a.n_ends * sizeof(double));
    u->k_beta = malloc((size_t)nv * sizeof(int64_t));
    u->k_gamma = malloc((size_t)nv * sizeof(int64_t));
    u->k_area = malloc((size_t)(ns > 0 ? ns : 1) * sizeof(int64_t));
    u->beta_scale = malloc((size_t)nv * sizeof(double));
    u->gamma = malloc((size_t)nv * sizeof(double));
    u->area_ratio = malloc((size_t)(ns > 0 ? ns : 1) * sizeof(double));
    if (!u->cp || !u->fp || !u->probe_par || !u->end_visc_rows || !u->k_beta || !u->k_gamma ||
        !u->k_area || !u->beta_scale || !u->gamma || !u->area_ratio)
        return inst_error(inst, "out of memory");
    for (int64_t v = 0; v < nv; v++) u->k_beta[v] = u->k_gamma[v] = -1;
    for (int64_t j = 0; j < ns; j++) u->k_area[j] = -1;
    u->rest_dt_built = rest_time_step(u, u->a.cp);
    memcpy(u->cp, u->a.cp, (size_t)N_CELL_PARAMS * (size_t)nc * sizeof(double));
    memcpy(u->fp, u->a.fp, (size_t)N_FACE_PARAMS * (size_t)nf * sizeof(double));
    memcpy(u->probe_par, u->a.probe_par, (size_t)np * N_PROBE_PAR * sizeof(double));
    memcpy(u->end_visc_rows, u->end_visc, (size_t)2 * (size_t)u->a.n_ends * sizeof(double));
    u->a.cp = u->cp;
    u->a.fp = u->fp;
    u->a.probe_par = u->probe_par;
    u->end_visc = u->end_visc_rows;
    u->fill_needed = 1;
    return ST_OK;
}

/* the derived rows from the primary and the parameters now (blood, beta scales, walls,
 * throats): what TreeUnit's rebuild and its tunable walls and stenoses do */
static hemo_status fill_layout(hemo_instance *inst, tree_unit *u)
{
    if (!u->fill_needed) return ST_OK;
    for (int64_t v = 0; v < u->a.n_vessels; v++) {
        u->beta_scale[v] = inst->values[u->k_beta[v]];
        u->gamma[v] = inst->values[u->k_gamma[v]];
    }
    for (int64_t j = 0; j < u->n_stenoses; j++) u->area_ratio[j] = inst->values[u->k_area[j]];
    hemo_layout_params par = {inst->values[u->k_rho], inst->values[u->k_mu], u->beta_scale,
                              u->gamma, u->area_ratio};
    char msg[512];
    if (hemo_layout_fill(&u->primary, &par, u->cp, u->fp, u->a.ep, u->probe_par,
                         u->end_visc_rows, msg, sizeof msg) != HEMO_LAYOUT_OK)
        return inst_error(inst, "%s instance '%s': the network's parameters are refused: %s",
                          inst->model_identifier, inst->name, msg);
    u->fill_needed = 0;
    return ST_OK;
}

static hemo_status parse_targets(hemo_instance *inst, tree_unit *u)
{
    static const struct { const char *name; target_kind kind; int row; } TABLE[] = {
        {"port.P_src", T_EP, E_PS}, {"port.R", T_EP, E_R}, {"port.open", T_EP, E_OPEN},
        {"port.Q_set", T_EP, E_VALUE}, {"port.P_set", T_EP, E_VALUE},
        {"wk.R1", T_EP, E_R}, {"wk.R2", T_EP, E_R2}, {"wk.C", T_EP, E_C},
        {"wk.P_out", T_EP, E_POUT}, {"cfl", T_CFL, 0}, {"threads", T_THREADS, 0},
        {"port.Q", T_PORT_Q, 0}, {"port.P", T_PORT_P, 0}, {"port.P_elastic", T_PORT_PE, 0},
        {"probe.P_elastic", T_PROBE_PE, 0}, {"wk.P_C", T_WK_PC, 0},
        {"wk.Q_ven", T_WK_QVEN, 0}, {"probe.P", T_PROBE_P, 0}, {"probe.Q", T_PROBE_Q, 0},
        {"V_vessels", T_VOLUME, 0}, {"blood.rho", T_RHO, 0}, {"blood.mu", T_MU, 0},
        {"vessel.beta_scale", T_BETA_SCALE, 0}, {"vessel.Gamma", T_GAMMA, 0},
        {"stenosis.area_ratio", T_AREA_RATIO, 0},
        {"time", T_NONE, 0}, {"field.A", T_FIELD_A, 0}, {"field.Q", T_FIELD_Q, 0}, {"field.P", T_FIELD_P, 0}};
    u->targets = calloc((size_t)(inst->n_vars > 0 ? inst->n_vars : 1), sizeof *u->targets);
    if (!u->targets) return inst_error(inst, "out of memory");
    u->k_cfl = u->k_threads = u->k_rho = u->k_mu = -1;
    int64_t ne = u->size[SZ_ENDS];
    for (int64_t k = 0; k < inst->n_vars; k++) {
        size_t t;
        for (t = 0; t < sizeof TABLE / sizeof *TABLE; t++)
            if (strcmp(inst->vtargets[k], TABLE[t].name) == 0) break;
        if (t == sizeof TABLE / sizeof *TABLE)
            return inst_error(inst, "unit file: variable '%s' has the unknown target '%s'. "
                                    "Fix: rebuild the FMU with hemo-fmu build",
                              inst->vnames[k], inst->vtargets[k]);
        target *g = &u->targets[k];
        g->kind = TABLE[t].kind;
        g->row = TABLE[t].row;
        g->index = inst->vindex[k];
        int64_t limit = (g->kind == T_PROBE_P || g->kind == T_PROBE_Q || g->kind == T_PROBE_PE)
                            ? u->size[SZ_PROBES]
                        : (g->kind == T_EP || g->kind == T_PORT_Q || g->kind == T_PORT_P ||
                           g->kind == T_PORT_PE ||
                           g->kind == T_WK_PC || g->kind == T_WK_QVEN) ? ne
                                                                       : INT64_MAX;
        int field = g->kind == T_FIELD_A || g->kind == T_FIELD_Q || g->kind == T_FIELD_P;
        if (field && !(g->index >= 0 && g->index < u->a.n_vessels &&
                       inst->vcount[k] == u->a.vn[g->index]))
            return inst_error(inst, "unit file: the array '%s' does not match its vessel. Fix: "
                                    "rebuild the FMU with hemo-fmu build", inst->vnames[k]);
        if (g->index < -1 || g->index >= limit)
            return inst_error(inst, "unit file: variable '%s' points outside the network. "
                                    "Fix: rebuild the FMU with hemo-fmu build", inst->vnames[k]);
        if (g->kind == T_CFL) u->k_cfl = k;
        if (g->kind == T_THREADS) u->k_threads = k;
        if (g->kind == T_RHO) u->k_rho = k;
        if (g->kind == T_MU) u->k_mu = k;
        int64_t *slot = g->kind == T_BETA_SCALE ? u->k_beta : g->kind == T_GAMMA ? u->k_gamma
                        : g->kind == T_AREA_RATIO ? u->k_area : NULL;
        int64_t n = g->kind == T_AREA_RATIO ? u->n_stenoses : u->a.n_vessels;
        if (slot) {
            if (g->index < 0 || g->index >= n)
                return inst_error(inst, "unit file: variable '%s' points outside the network. "
                                        "Fix: rebuild the FMU", inst->vnames[k]);
            slot[g->index] = k;
        }
    }
    int complete = u->k_cfl >= 0 && u->k_threads >= 0 && u->k_rho >= 0 && u->k_mu >= 0;
    for (int64_t v = 0; v < u->a.n_vessels; v++) complete &= u->k_beta[v] >= 0 && u->k_gamma[v] >= 0;
    for (int64_t j = 0; j < u->n_stenoses; j++) complete &= u->k_area[j] >= 0;
    if (!complete)
        return inst_error(inst, "unit file: a parameter of the network is missing (cfl, "
                                "threads, blood, a vessel's or stenosis's). Fix: rebuild the FMU");
    return ST_OK;
}

static hemo_status tree_create(hemo_instance *inst)
{
    tree_unit *u = calloc(1, sizeof *u);
    if (!u) return inst_error(inst, "out of memory");
    inst->unit = u;
    const int64_t *size = need(inst, "sizes", UF_I64, N_SIZES);
    const double *controls = need(inst, "controls", UF_F64, N_CONTROLS);
    if (!size || !controls) return ST_ERROR;
    memcpy(u->size, size, sizeof u->size);
    memcpy(u->controls, controls, sizeof u->controls);
    int64_t nc = size[SZ_CELLS], nf = size[SZ_FACES], ne = size[SZ_ENDS], nv = size[SZ_VESSELS],
            nn = size[SZ_NODES], nt = size[SZ_TASKS], nw = size[SZ_WAVEFORMS],
            np = size[SZ_PROBES];
    if (nc < 2 || nc > 100000000 || nf < 0 || ne < 2 || nv < 1 || nn < 0 || nt < 1 || nw < 0 ||
        np < 0 || nf > 2 * nc || ne > 2 * nc || nn > ne || nt > ne || np > 1000000 ||
        nw > 1000000)
        return inst_error(inst, "unit file: impossible network sizes. Fix: rebuild the FMU");
    hemo_arrays *a = &u->a;
    a->n_cells = nc; a->n_faces = nf; a->n_ends = ne; a->n_vessels = nv; a->n_nodes = nn;
    a->n_tasks = nt; a->n_waveforms = nw; a->n_probes = np; a->n_field_cells = 0;
    const uf_section *ne_s = inst_section(inst, "node_end", UF_I64, 1),
                     *wt = inst_section(inst, "wf_t", UF_F64, 1),
                     *wv = inst_section(inst, "wf_v", UF_F64, 1);
    if (!ne_s || !wt || !wv || wv->count < wt->count) return ST_ERROR;
    a->cp = need(inst, "cp", UF_F64, (int64_t)N_CELL_PARAMS * nc);
    a->fp = need(inst, "fp", UF_F64, (int64_t)N_FACE_PARAMS * nf);
    a->vstart = need(inst, "vstart", UF_I64, nv);
    a->vn = need(inst, "vn", UF_I64, nv);
    a->ekind = need(inst, "ekind", UF_I64, ne);
    a->node_ptr = need(inst, "node_ptr", UF_I64, nn + 1);
    a->node_end = ne_s->data;
    a->task_ptr = need(inst, "task_ptr", UF_I64, nt + 1);
    a->task_end = need(inst, "task_end", UF_I64, ne);
    a->task_node = need(inst, "task_node", UF_I64, nt);
    a->wf_kind = need(inst, "wf_kind", UF_I64, nw);
    a->wf_ptr = need(inst, "wf_ptr", UF_I64, nw + 1);
    a->wf_t = wt->data;
    a->wf_v = wv->data;
    a->wf_par = need(inst, "wf_par", UF_F64, (int64_t)N_WF_PAR * nw);
    a->probe_cells = need(inst, "probe_cells", UF_I64, 2 * np);
    a->probe_weights = need(inst, "probe_weights", UF_F64, np);
    a->probe_par = need(inst, "probe_par", UF_F64, (int64_t)N_PROBE_PAR * np);
    static const int64_t none = 0;
    a->field_cells = &none;
    u->end_visc = need(inst, "end_visc", UF_F64, 2 * ne);
    u->z_cells = need(inst, "z_cells", UF_F64, nc);
    const uf_section *gp = inst_section(inst, "group_ptr", UF_I64, 2);
    if (!a->cp || !a->fp || !a->vstart || !a->vn || !a->ekind || !a->node_ptr || !a->task_ptr ||
        !a->task_end || !a->task_node || !a->wf_kind || !a->wf_ptr || !a->wf_par ||
        !a->probe_cells || !a->probe_weights || !a->probe_par || !u->end_visc || !u->z_cells ||
        !gp)
        return ST_ERROR;
    u->n_thread_options = gp->count - 1;
    u->group_ptr = gp->data;
    if (!monotone(u->group_ptr, u->n_thread_options, u->group_ptr[u->n_thread_options]))
        return inst_error(inst, "unit file: bad thread groups. Fix: rebuild the FMU");
    int64_t ng = u->group_ptr[u->n_thread_options];
    u->group_flat = need(inst, "group_flat", UF_I64, ng);
    u->task_group_flat = need(inst, "task_group_flat", UF_I64, ng);
    if (!u->group_flat || !u->task_group_flat) return ST_ERROR;
    /* the evolving arrays, one block; their initial values */
    u->state_n = 0;
    for (int k = 0; k < 10; k++) {
        u->initial[k] = need(inst, STATE_ARRAYS[k], UF_F64, state_count(u, k));
        if (!u->initial[k]) return ST_ERROR;
        u->state_n += state_count(u, k);
    }
    u->state = malloc((size_t)u->state_n * sizeof(double));
    u->samples = malloc((size_t)(np > 0 ? np : 1) * N_SAMPLE_VALUES * sizeof(double));
    u->vol0 = malloc((size_t)ne * sizeof(double));
    u->ven0 = malloc((size_t)ne * sizeof(double));
    if (!u->state || !u->samples || !u->vol0 || !u->ven0) return inst_error(inst, "out of memory");
    double *p = u->state;
    double **slots[10] = {&a->A, &a->Q, &a->PhiA_prev, &a->PhiQ_prev, &a->UbA, &a->UbQ, &a->vol,
                          &a->clock, &a->pstate, &a->ep};
    for (int k = 0; k < 10; k++) {
        *slots[k] = p;
        memcpy(p, u->initial[k], (size_t)state_count(u, k) * sizeof(double));
        p += state_count(u, k);
    }
    int64_t counts[1] = {wt->count};
    int64_t node_n[2] = {0, ne_s->count};
    if (check_layout(inst, u, node_n, counts) != ST_OK) return ST_ERROR;
    if (lines(inst, "vessel_names", nv, &u->vessel_text, &u->vessel_names) != 0 ||
        lines(inst, "node_names", nn, &u->node_text, &u->node_names) != 0 ||
        lines(inst, "port_names", ne, &u->port_text, &u->port_names) != 0)
        return inst_error(inst, "unit file: the names do not match the network. Fix: rebuild");
    u->sim_option = -1;
    if (read_primary(inst, u) != ST_OK) return ST_ERROR;
    return parse_targets(inst, u);
}

static void tree_release(hemo_instance *inst)
{
    tree_unit *u = unit_of(inst);
    if (!u) return;
    if (u->sim) hemo_free(u->sim);
    free(u->state);
    free(u->samples);
    free(u->vol0);
    free(u->ven0);
    free(u->targets);
    free(u->cp);
    free(u->fp);
    free(u->probe_par);
    free(u->end_visc_rows);
    free(u->k_beta);
    free(u->k_gamma);
    free(u->k_area);
    free(u->beta_scale);
    free(u->gamma);
    free(u->area_ratio);
    free(u->vessel_names);
    free(u->vessel_text);
    free(u->node_names);
    free(u->node_text);
    free(u->port_names);
    free(u->port_text);
    free(u);
    inst->unit = NULL;
}

/* the core's simulation for the thread count asked for (a new team when it changes) */
static hemo_status simulation(hemo_instance *inst, tree_unit *u)
{
    int64_t threads = (int64_t)inst->values[u->k_threads];
    int64_t option = (threads < 1 ? 1 : threads > u->n_thread_options ? u->n_thread_options
                                                                       : threads) - 1;
    if (u->sim && option == u->sim_option) return ST_OK;
    if (u->sim) hemo_free(u->sim);
    int64_t g0 = u->group_ptr[option];
    u->a.n_groups = u->group_ptr[option + 1] - g0 - 1;
    u->a.groups = u->group_flat + g0;
    u->a.task_groups = u->task_group_flat + g0;
    u->sim = hemo_create(&u->a);
    u->sim_option = option;
    if (!u->sim) return inst_error(inst, "out of memory creating the solver");
    return ST_OK;
}

/* inputs and parameters into the end parameters (TreeUnit._apply_inputs, set_*) */
static void apply_values(hemo_instance *inst, tree_unit *u)
{
    int64_t ne = u->size[SZ_ENDS];
    for (int64_t k = 0; k < inst->n_vars; k++)
        if (u->targets[k].kind == T_EP)
            u->a.ep[u->targets[k].row * ne + u->targets[k].index] = inst->values[k];
}

/* the elastic pressure P(A) of end e's boundary state (what its port law couples with) */
static double port_pressure_elastic(const tree_unit *u, int64_t e)
{
    int64_t ne = u->size[SZ_ENDS];
    const double *ep = u->a.ep;
    return hemo_pressure(u->a.UbA[e], ep[E_BETA * ne + e], ep[E_SQRTA0 * ne + e],
                         ep[E_P0 * ne + e], ep[E_M * ne + e]);
}

/* the port's pressure: elastic plus a viscous wall's part (Simulation.port_pressure) */
static double port_pressure(const tree_unit *u, int64_t e)
{
    int64_t ne = u->size[SZ_ENDS];
    double p = port_pressure_elastic(u, e);
    double term = u->end_visc[e], k = u->end_visc[ne + e];
    if (k == 0.0) return p;
    return p + hemo_viscous_pressure(term, k, u->a.UbA[e], u->a.pstate[S_DADT * ne + e]);
}

static double vessel_volume(const tree_unit *u)
{
    return hemo_vessel_volume(u->a.n_cells, u->a.A, u->a.cp + C_DZ * u->a.n_cells);
}

/* the outputs after a step of h (h = 0: at the start, flows are the boundary states') */
static void outputs(hemo_instance *inst, tree_unit *u, double h, int sampled)
{
    int64_t ne = u->size[SZ_ENDS];
    for (int64_t k = 0; k < inst->n_vars; k++) {
        const target *g = &u->targets[k];
        int64_t e = g->index;
        switch (g->kind) {
        case T_PORT_Q:
            inst->values[k] = h > 0.0 ? (u->a.vol[e] - u->vol0[e]) / h : u->a.UbQ[e];
            break;
        case T_PORT_P: inst->values[k] = port_pressure(u, e); break;
        case T_PORT_PE: inst->values[k] = port_pressure_elastic(u, e); break;
        case T_WK_PC: inst->values[k] = u->a.pstate[S_PC * ne + e]; break;
        case T_WK_QVEN:
            if (h > 0.0) inst->values[k] = (u->a.pstate[S_VOUT * ne + e] - u->ven0[e]) / h;
            break;
        case T_PROBE_P:
            if (sampled) inst->values[k] = u->samples[e * N_SAMPLE_VALUES + SMP_P];
            break;
        case T_PROBE_Q:
            if (sampled) inst->values[k] = u->samples[e * N_SAMPLE_VALUES + SMP_Q];
            break;
        case T_PROBE_PE:
            if (sampled) inst->values[k] = u->samples[e * N_SAMPLE_VALUES + SMP_P_ELASTIC];
            break;
        case T_VOLUME: inst->values[k] = vessel_volume(u); break;
        default: break;
        }
    }
}

static int has_probe_outputs(hemo_instance *inst, const tree_unit *u)
{
    for (int64_t k = 0; k < inst->n_vars; k++)
        if (u->targets[k].kind == T_PROBE_P || u->targets[k].kind == T_PROBE_Q ||
            u->targets[k].kind == T_PROBE_PE)
            return 1;
    return 0;
}

static hemo_status core_failure(hemo_instance *inst, tree_unit *u, int status,
                                const int64_t *info, double residual, double t, double h);

/* advance to t_end, sampling the probes there when the FMU has probe outputs */
static int advance(hemo_instance *inst, tree_unit *u, double t_end, int64_t *info,
                   double *residual)
{
    int64_t n = has_probe_outputs(inst, u) ? 1 : 0;
    for (int64_t i = 0; i < u->a.n_probes * N_SAMPLE_VALUES; i++) u->samples[i] = NAN;
    return hemo_advance(u->sim, t_end, t_end, 1.0, n, (int64_t)u->controls[CT_MAX_STEPS],
                        inst->values[u->k_cfl], inst->values[u->k_rho],
                        (int)u->controls[CT_INTEGRATOR], u->samples, NULL, NULL, 0, info,
                        residual);
}

static hemo_status tree_start(hemo_instance *inst)
{
    tree_unit *u = unit_of(inst);
    double *p = u->state;
    for (int k = 0; k < 10; k++) {
        memcpy(p, u->initial[k], (size_t)state_count(u, k) * sizeof(double));
        p += state_count(u, k);
    }
    u->a.clock[CLK_T] = inst->start_time;
    u->fill_needed = 1;
    if (fill_layout(inst, u) != ST_OK) return ST_ERROR;
    apply_values(inst, u);
    if (simulation(inst, u) != ST_OK) return ST_ERROR;
    int64_t info[4] = {0, 0, 0, 0};
    double residual = 0.0;
    int status = advance(inst, u, inst->start_time, info, &residual);
    if (status != OK) return core_failure(inst, u, status, info, residual, inst->start_time, 0.0);
    outputs(inst, u, 0.0, 1);
    return ST_OK;
}

/* a whole-vessel field at the cells: area, flow, elastic pressure P(A) */
static void tree_get_array(hemo_instance *inst, int64_t k, double *out)
{
    tree_unit *u = unit_of(inst);
    fill_layout(inst, u); /* the rows of the values now (after a restored state) */
    const target *g = &u->targets[k];
    int64_t s = u->a.vstart[g->index], n = u->a.vn[g->index], nc = u->a.n_cells;
    const double *cp = u->a.cp;
    for (int64_t i = s; i < s + n; i++) {
        if (g->kind == T_FIELD_A) out[i - s] = u->a.A[i];
        else if (g->kind == T_FIELD_Q) out[i - s] = u->a.Q[i];
        else
            out[i - s] = hemo_pressure(u->a.A[i], cp[C_BETA * nc + i], cp[C_SQRTA0 * nc + i],
                                       cp[C_P0 * nc + i], cp[C_M * nc + i]);
    }
}

static hemo_status tree_check(hemo_instance *inst, int64_t k, double value)
{
    tree_unit *u = unit_of(inst);
    const target *g = &u->targets[k];
    if (g->kind == T_THREADS && value != floor(value))
        return inst_error(inst, "'threads' = %g: give an integer in 1..256", value);
    if (g->kind >= T_RHO && g->kind <= T_AREA_RATIO) u->fill_needed = 1;
    return ST_OK;
}

static hemo_status tree_step(hemo_instance *inst, double t, double h)
{
    tree_unit *u = unit_of(inst);
    int64_t ne = u->size[SZ_ENDS];
    if (fill_layout(inst, u) != ST_OK) return ST_ERROR;
    double cfl = inst->values[u->k_cfl];
    double dt = u->controls[CT_DT_PER_CFL] * cfl * rest_time_step(u, u->cp) / u->rest_dt_built;
    double steps = dt > 0.0 ? h / dt : INFINITY;
    double seconds = (double)u->a.n_cells * steps * u->controls[CT_SECONDS_PER_CELL_STEP];
    char what[160];
    snprintf(what, sizeof what, "%lld cells x %.3g time steps of %.2g s", (long long)u->a.n_cells,
             steps, dt);
    hemo_status cost = inst_step_cost(inst, t, h, seconds, u->controls[CT_MAX_STEP_SECONDS], what);
    if (cost != ST_OK) return cost;
    apply_values(inst, u);
    if (simulation(inst, u) != ST_OK) return ST_ERROR;
    memcpy(u->vol0, u->a.vol, (size_t)ne * sizeof(double));
    memcpy(u->ven0, u->a.pstate + S_VOUT * ne, (size_t)ne * sizeof(double));
    int64_t info[4] = {0, 0, 0, 0};
    double residual = 0.0;
    int status = advance(inst, u, t + h, info, &residual);
    if (status != OK) return core_failure(inst, u, status, info, residual, t, h);
    outputs(inst, u, h, 1);
    return ST_OK;
}

static int64_t tree_state_size(hemo_instance *inst) { return unit_of(inst)->state_n; }

static void tree_get_state(hemo_instance *inst, double *out)
{
    tree_unit *u = unit_of(inst);
    memcpy(out, u->state, (size_t)u->state_n * sizeof(double));
}

static hemo_status tree_set_state(hemo_instance *inst, const double *in)
{
    tree_unit *u = unit_of(inst);
    memcpy(u->state, in, (size_t)u->state_n * sizeof(double));
    u->fill_needed = 1; /* the values it was taken with are restored after this */
    return ST_OK;
}

/* ------------------------------------------------------------------ failures */
static const char *end_label(const tree_unit *u, int64_t e, char *buf, size_t len)
{
    snprintf(buf, len, "%.280s:%s", u->vessel_names[e / 2], e % 2 ? "distal" : "proximal");
    return buf;
}

static hemo_status core_failure(hemo_instance *inst, tree_unit *u, int status,
                                const int64_t *info, double residual, double t, double h)
{
    char where[1200], label[300];
    double now = u->a.clock[CLK_T];
    int64_t i = info[0];
    if ((status == ERR_NONFINITE || status == ERR_SUPERSONIC) && i >= 0 && i < u->a.n_cells) {
        int64_t v = 0;
        while (v + 1 < u->a.n_vessels && u->a.vstart[v + 1] <= i) v++;
        snprintf(where, sizeof where, "vessel '%.400s' at z = %.4g m (cell %lld)",
                 u->vessel_names[v], u->z_cells[i], (long long)(i - u->a.vstart[v]));
    } else if (status == ERR_PORT && i >= 0 && i < u->a.n_ends) {
        end_label(u, i, label, sizeof label);
        snprintf(where, sizeof where, "port '%.400s' (%s)",
                 u->port_names[i][0] ? u->port_names[i] : label, label);
    } else if (status == ERR_JUNCTION && i >= 0 && i < u->a.n_nodes) {
        int sten = u->a.ep[E_STEN * u->a.n_ends + u->a.node_end[u->a.node_ptr[i]]] != 0.0;
        snprintf(where, sizeof where, "%s '%.400s' (residual %.3g after %lld Newton iterations)",
                 sten ? "stenosis" : "junction", u->node_names[i], residual, (long long)info[2]);
    } else {
        snprintf(where, sizeof where, "the network");
    }
    static const char *const WHAT[] = {
        "", "the state turned NaN or its area non-positive",
        "the flow became supersonic (|u| >= c)", "a junction or stenosis did not converge",
        "a port has no subsonic solution", "the run exceeded its step limit in one call",
        "the solver core refused its arguments (a bug in hemo-fmu: please report it)"};
    static const char *const FIX[] = {
        "", "lower cfl, or check that the inputs and port parameters are physiological",
        "lower the inflow, or raise the wave speed (stiffer or wider vessels)",
        "check the vessels' areas and stiffness at this node, or lower cfl",
        "lower the prescribed flow, raise the prescribed pressure, or stiffen the vessel",
        "take shorter communication steps", "report it"};
    int s = status >= 1 && status <= ERR_ARGUMENT ? status : ERR_ARGUMENT;
    inst_error(inst, "%sDoStep failed: %s instance '%s': step t = %.9g s, h = %g s failed at t = %.6g s: %s in "
                     "%s. Fix: %s. The instance takes no step until a state is restored "
                     "(SetFMUState) or it is reset",
               inst->api, inst->model_identifier, inst->name, t, h, now, WHAT[s], where, FIX[s]);
    return ST_ERROR;
}

const unit_ops tree_ops = {"tree", tree_create, tree_release, tree_start, tree_get_array, tree_check, NULL,
                           tree_step, tree_state_size, tree_get_state, tree_set_state};
