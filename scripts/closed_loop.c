/* closed_loop.c: plain-C yardstick for the composed loop of rths.blocks.compose (plant servo_hydraulic or
 * silva2020, controller proposed).
 *
 * The same loop and equations as the numba kernels (model-spec sections 0-3), written in
 * the same floating-point operation order, so the measured displacement matches the numba
 * kernel bit for bit when neither side fuses multiply-adds (build with -ffp-contract=off;
 * numba does not contract without fastmath).
 *
 * Two cases, chosen by the parameter file: prescribed-displacement tracking (ns_active = 0),
 * and virtual RTHS (ns_active = 1, model-spec 4.4) when the optional frame section is present:
 * d_k is then the numerical-substructure (NS) floor-1 displacement, and after the plant tick
 * the NS is advanced with the ground acceleration a_g,k and the damper force measured at t_k:
 * y_{k+1} = Phi y_k + Psi y_{k-1} + ga a_g,k + gf f_k (rths.blocks.kernels.frame.frame_step).
 *
 * usage: closed_loop PARAMS.bin IN.bin FS N_SUB REPEATS DM_OUT.bin [FLOORS_OUT.bin]
 *
 *   IN.bin      tracking: desired displacement d_k [m]; vRTHS: ground acceleration a_g,k at
 *               t_k [m/s^2]; float64, N values (N = the number of ticks).
 *   PARAMS.bin  float64 values, in this order (scripts/bench.py writes it):
 *                 20 plant constants in rths.plant.PlantConsts field order, or, for the RTHS
 *                 benchmark's plant (silva2020), -2020 and its 10 constants in
 *                 rths.blocks.kernels.silva2020.Silva2020Consts field order,
 *                 stroke_limit,
 *                 code, L, q, R, regressor, kp, ki, integral_step   (CtrlConsts order),
 *                 nw, w[nw]                   inverse-model weights (spec 3.1),
 *                 n, An[n*n] (row-major), Bn[n], Cn[n]   ZOH nominal model (spec 3.2),
 *                 xhat0[q], P0[q*q] (row-major)           KF initial state (spec 3.3),
 *               and, for vRTHS only, the frame section (rths.blocks.builtin.substructures.FrameState):
 *                 1 (the flag), m, n_floors, ns_bound,
 *                 Phi[m*m] (row-major), Psi[m*m] (row-major), ga[m], gf[m], y0[m], y_prev0[m].
 *   DM_OUT.bin  written: d^m_k [m], float64, N values (NaN after a divergence).
 *   FLOORS_OUT.bin  vRTHS only, written: NS floor displacements at t_k [m], float64, N x n_floors
 *               row-major (NaN after a divergence).
 *
 * Prints "status k_stop best_s": the status code (0 ok, 1 non-finite, 2 stroke, 3 NS bound),
 * the ticks completed, and the best wall time of REPEATS runs of the loop alone
 * (CLOCK_MONOTONIC; the state and histories are reset outside the timed region).
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { CTRL_NONE = 0, CTRL_IM = 1, CTRL_AEM_AC = 2, CTRL_PROPOSED = 3 };
enum { REGRESSOR_AHEAD = 0, REGRESSOR_CAUSAL = 1 };
enum { STATUS_OK = 0, STATUS_NONFINITE = 1, STATUS_STROKE = 2, STATUS_BOUND = 3 };
#define MAXN 8 /* nominal order, IM taps and FIR length are all <= 5 */
#define MAXM 16 /* NS state length: n floors (CDM) or 2n (exact ZOH) */

typedef struct { /* PlantConsts, same field order */
    double gp_cf, gd_cf, x_vmax, K_vp, tau_vp, A_v, K3, K_v, p_s, C_l, K_a, A, m, c_p;
    double C_bw, beta, gamma, n_bw, zeta, lam;
} Plant;

typedef struct { /* CtrlConsts + the constant part of CtrlArrays */
    int code, L, q, regressor, nw, n;
    double R, kp, ki, integral_step;
    double w[MAXN], An[MAXN][MAXN], Bn[MAXN], Cn[MAXN];
} Ctrl;

typedef struct { /* controller state and histories (CtrlArrays) */
    double z[MAXN], z_next[MAXN], xhat[MAXN], P[MAXN][MAXN], h[MAXN], Ph[MAXN], S;
    double *dc, *dff, *r, *da, *dfb, *xhat_hist;
} CtrlState;

/* ---- plant: eqs. A1-A7 and spec 2.1 ---------------------------------------------------- */

static double bouc_wen_rate(double v, double E, const Plant *P)
{   /* dE/dt = C v - beta v |E|^n - gamma |v| |E|^(n-1) E  (spec 2.1) */
    double aE = fabs(E);
    double aEn1 = (P->n_bw == 2.0) ? aE : pow(aE, P->n_bw - 1.0); /* n = 2: skip pow() */
    return P->C_bw * v - P->beta * v * aEn1 * aE - P->gamma * fabs(v) * aEn1 * E;
}

static void plant_derivs(const double s[6], double xc, const Plant *P, double ds[6])
{   /* s = (q_p, x_v, p_L, x, v, E_v); the command xc is held over the tick */
    double qp = s[0], xv = s[1], pL = s[2], x = s[3], v = s[4], E = s[5];
    double u_sv = P->gp_cf * (xc - x) - P->gd_cf * v;              /* A1 (d/dt xc = 0) */
    double dqp = (P->K_vp * (u_sv - P->K3 * xv) - qp) / P->tau_vp; /* A2 */
    double dxv = qp / P->A_v;                                      /* A3 + hard stops */
    if ((xv >= P->x_vmax && dxv > 0.0) || (xv <= -P->x_vmax && dxv < 0.0))
        dxv = 0.0;
    double sg = xv > 0.0 ? 1.0 : (xv < 0.0 ? -1.0 : 0.0);         /* A4 orifice */
    double arg = 1.0 - sg * pL / P->p_s;
    if (arg < 0.0)
        arg = 0.0;
    double QL = P->K_v * (xv / P->x_vmax) * sqrt(arg);
    double dpL = (QL - P->A * v - P->C_l * pL) / P->K_a;           /* A5 */
    double f = P->zeta * E + P->lam * v;                           /* A7 */
    ds[0] = dqp;
    ds[1] = dxv;
    ds[2] = dpL;
    ds[3] = v;                                                     /* A6 */
    ds[4] = (P->A * pL - f - P->c_p * v) / P->m;
    ds[5] = bouc_wen_rate(v, E, P);
}

static void plant_advance(double s[6], double xc, int n_sub, double h, const Plant *P)
{   /* n_sub classical RK4 steps of h seconds, spool clamped to its stops after each */
    double hh = 0.5 * h, h6 = h / 6.0, a[6], b[6], c[6], d[6], t[6];
    for (int it = 0; it < n_sub; it++) {
        plant_derivs(s, xc, P, a);
        for (int i = 0; i < 6; i++) t[i] = s[i] + hh * a[i];
        plant_derivs(t, xc, P, b);
        for (int i = 0; i < 6; i++) t[i] = s[i] + hh * b[i];
        plant_derivs(t, xc, P, c);
        for (int i = 0; i < 6; i++) t[i] = s[i] + h * c[i];
        plant_derivs(t, xc, P, d);
        for (int i = 0; i < 6; i++) s[i] += h6 * (a[i] + 2.0 * b[i] + 2.0 * c[i] + d[i]);
        if (s[1] > P->x_vmax) s[1] = P->x_vmax;
        else if (s[1] < -P->x_vmax) s[1] = -P->x_vmax;
    }
}

/* ---- the RTHS benchmark's plant (silva2020): rths.blocks.kernels.silva2020 ----------------- */

typedef struct { /* Silva2020Consts, same field order */
    double gain, a1b0, a2, b1, b2, a3, m_e, c_e, k_e, f_max;
} Silva;

static double silva_sat(double F, const Silva *P)
{   /* min(max(F, -f_max), f_max), as Python's max and min pick (the first unless the second is beyond it) */
    double t = (-P->f_max > F) ? -P->f_max : F;
    return (P->f_max < t) ? P->f_max : t;
}

static void silva_rhs(const double s[5], double u, const Silva *P, double ds[5])
{   /* s = (xv, xv', F, x, x') */
    double e = P->gain * u - s[3];
    double acc = (silva_sat(s[2], P) - P->c_e * s[4] - P->k_e * s[3]) / P->m_e;
    ds[0] = s[1];
    ds[1] = P->a1b0 * e - P->b1 * s[1] - P->b2 * s[0];
    ds[2] = s[0] - P->a3 * s[2] - P->a2 * s[4];
    ds[3] = s[4];
    ds[4] = acc;
}

static void silva_advance(double s[5], double u, int n_sub, double h, const Silva *P)
{   /* n_sub classical RK4 steps of h seconds with u held (silva2020_tick) */
    double a[5], b[5], c[5], d[5], t[5], k = h / 6.0;
    for (int it = 0; it < n_sub; it++) {
        silva_rhs(s, u, P, a);
        for (int i = 0; i < 5; i++) t[i] = s[i] + 0.5 * h * a[i];
        silva_rhs(t, u, P, b);
        for (int i = 0; i < 5; i++) t[i] = s[i] + 0.5 * h * b[i];
        silva_rhs(t, u, P, c);
        for (int i = 0; i < 5; i++) t[i] = s[i] + h * c[i];
        silva_rhs(t, u, P, d);
        for (int i = 0; i < 5; i++) s[i] += k * (a[i] + 2.0 * b[i] + 2.0 * c[i] + d[i]);
    }
}

static double silva_force(const double s[5], const Silva *P)
{   /* m_e x'' + c_e x' + k_e x from the plant's own states (specimen_force) */
    double acc = (silva_sat(s[2], P) - P->c_e * s[4] - P->k_e * s[3]) / P->m_e;
    return P->m_e * acc + P->c_e * s[4] + P->k_e * s[3];
}

typedef struct { /* the NS recursion (FrameArrays): constants and state */
    int m, n_floors;
    double bound, Phi[MAXM][MAXM], Psi[MAXM][MAXM], ga[MAXM], gf[MAXM];
    double y[MAXM], y_prev[MAXM], y_next[MAXM];
} Frame;

/* ---- controller: spec 3.1-3.4 ---------------------------------------------------------- */

static double im_apply(const Ctrl *c, const double *seq, int k)
{   /* u_k = sum_i w_i seq_{k-iL}, zero history (spec 3.1, eq. 26) */
    double acc = 0.0;
    for (int i = 0; i < c->nw; i++) {
        int j = k - i * c->L;
        if (j < 0) break;
        acc += c->w[i] * seq[j];
    }
    return acc;
}

static void kf_update(const Ctrl *c, CtrlState *a, double meas)
{   /* eqs. 11-13: K = Ph/(h'Ph + R); xhat += K (z - h'xhat); P -= (Ph)(Ph)'/s */
    int q = c->q;
    double s = c->R, innov = meas;
    for (int i = 0; i < q; i++) {
        double acc = 0.0;
        for (int j = 0; j < q; j++) acc += a->P[i][j] * a->h[j];
        a->Ph[i] = acc;
        s += a->h[i] * acc;
        innov -= a->h[i] * a->xhat[i];
    }
    double g = innov / s;
    for (int i = 0; i < q; i++) a->xhat[i] += a->Ph[i] * g;
    double inv_s = 1.0 / s;
    for (int i = 0; i < q; i++) {
        double ki = a->Ph[i] * inv_s;
        for (int j = 0; j < q; j++) a->P[i][j] -= ki * a->Ph[j];
    }
}

static void fill_regressor(const Ctrl *c, CtrlState *a, int first)
{   /* h_j = dc_{first-j}, zero before the start (eq. 19) */
    for (int j = 0; j < c->q; j++) {
        int i = first - j;
        a->h[j] = i >= 0 ? a->dc[i] : 0.0;
    }
}

static double controller_step(int k, const double *d, double dm_k, const Ctrl *c, CtrlState *a)
{   /* spec 3.3 "Per tick" */
    if (c->code == CTRL_NONE) { a->dc[k] = d[k]; return d[k]; }
    double dff = im_apply(c, d, k);                                /* step 2: d^FF = IM(d) */
    a->dff[k] = dff;
    if (c->code == CTRL_IM) { a->dc[k] = dff; return dff; }
    double d0 = 0.0;                                               /* step 1: d^e = d^m - C z */
    for (int i = 0; i < c->n; i++) d0 += c->Cn[i] * a->z[i];
    double de = dm_k - d0;
    if (c->regressor == REGRESSOR_CAUSAL) { fill_regressor(c, a, k - 1); kf_update(c, a, de); }
    double r_k = -im_apply(c, a->dff, k);                         /* r = -IM(d^FF) */
    a->r[k] = r_k;
    double da = 0.0;                                               /* d^a = sum xhat_j r_{k-j} */
    for (int j = 0; j < c->q; j++) {
        int i = k - j;
        if (i < 0) break;
        da += a->xhat[j] * a->r[i];
    }
    a->da[k] = da;
    double dfb = 0.0;
    if (c->code == CTRL_PROPOSED) {                                /* step 3: PI, spec 3.4 */
        double xi = d[k] - dm_k;
        a->S += xi * c->integral_step;
        dfb = c->kp * xi + c->ki * a->S;
    }
    a->dfb[k] = dfb;
    double dc = dff + da + dfb;                                    /* step 4 */
    a->dc[k] = dc;
    for (int i = 0; i < c->n; i++) {                               /* step 5: z <- A z + B dc */
        double acc = c->Bn[i] * dc;
        for (int j = 0; j < c->n; j++) acc += c->An[i][j] * a->z[j];
        a->z_next[i] = acc;
    }
    for (int i = 0; i < c->n; i++) a->z[i] = a->z_next[i];
    if (c->regressor == REGRESSOR_AHEAD) { fill_regressor(c, a, k); kf_update(c, a, de); } /* step 6 */
    for (int j = 0; j < c->q; j++) a->xhat_hist[(size_t)k * c->q + j] = a->xhat[j];
    return dc;
}

/* ---- the tracking loop (run_tracking, spec 0 timing) ----------------------------------- */

static int run_tracking(const double *d, int N, double fs, int n_sub, const Plant *P, double stroke_limit,
                        const Ctrl *c, CtrlState *a, double s[6], double *dm, double *force, int *k_stop)
{
    double h = 1.0 / (fs * n_sub);
    for (int k = 0; k < N; k++) {
        double x = s[3];                                           /* 1: read d^m_k = x(t_k) */
        dm[k] = x;
        force[k] = P->zeta * s[5] + P->lam * s[4];
        *k_stop = k;
        if (!isfinite(x) || !isfinite(force[k])) return STATUS_NONFINITE;
        if (fabs(x) > stroke_limit) return STATUS_STROKE;
        double dc = controller_step(k, d, x, c, a);                /* 2-3: d_k -> d^c_k */
        if (!isfinite(dc)) return STATUS_NONFINITE;
        plant_advance(s, dc, n_sub, h, P);                         /* 4: hold d^c_k over the tick */
    }
    *k_stop = N;
    return STATUS_OK;
}

static int run_tracking_silva(const double *d, int N, double fs, int n_sub, const Silva *P, double stroke_limit,
                              const Ctrl *c, CtrlState *a, double s[5], double *dm, double *force, int *k_stop)
{   /* run_tracking on the benchmark's plant */
    double h = 1.0 / (fs * n_sub);
    for (int k = 0; k < N; k++) {
        double x = s[3];
        dm[k] = x;
        force[k] = silva_force(s, P);
        *k_stop = k;
        if (!isfinite(x) || !isfinite(force[k])) return STATUS_NONFINITE;
        if (fabs(x) > stroke_limit) return STATUS_STROKE;
        double dc = controller_step(k, d, x, c, a);
        if (!isfinite(dc)) return STATUS_NONFINITE;
        silva_advance(s, dc, n_sub, h, P);
    }
    *k_stop = N;
    return STATUS_OK;
}

/* ---- the vRTHS loop (run_tracking with ns_active = 1, model-spec 4.4) ------------------ */

static void frame_step(Frame *fr, double a_g, double f)
{   /* y_next = Phi y + Psi y_prev + ga a_g + gf f; y_prev <- y; y <- y_next */
    int m = fr->m;
    for (int i = 0; i < m; i++) {
        double acc = fr->ga[i] * a_g + fr->gf[i] * f;
        for (int j = 0; j < m; j++) acc += fr->Phi[i][j] * fr->y[j] + fr->Psi[i][j] * fr->y_prev[j];
        fr->y_next[i] = acc;
    }
    for (int i = 0; i < m; i++) {
        fr->y_prev[i] = fr->y[i];
        fr->y[i] = fr->y_next[i];
    }
}

static int run_vrths(double *d, const double *ag, int N, double fs, int n_sub, const Plant *P,
                     double stroke_limit, const Ctrl *c, CtrlState *a, double s[6], double *dm, double *force,
                     Frame *fr, double *floors, int *k_stop)
{
    double h = 1.0 / (fs * n_sub);
    int nf = fr->n_floors;
    for (int k = 0; k < N; k++) {
        double x = s[3];                                           /* 1: read d^m_k = x(t_k), f_k */
        dm[k] = x;
        double fk = P->zeta * s[5] + P->lam * s[4];
        force[k] = fk;
        *k_stop = k;
        if (!isfinite(x) || !isfinite(fk)) return STATUS_NONFINITE;
        if (fabs(x) > stroke_limit) return STATUS_STROKE;
        int status = STATUS_OK;                                    /* NS floors at t_k */
        for (int i = 0; i < nf; i++) {
            double yi = fr->y[i];
            floors[(size_t)k * nf + i] = yi;
            if (!isfinite(yi)) status = STATUS_NONFINITE;
            else if (fabs(yi) > fr->bound) status = STATUS_BOUND;
        }
        if (status != STATUS_OK) return status;
        d[k] = fr->y[0];                                           /* d_k = NS floor 1 */
        double dc = controller_step(k, d, x, c, a);                /* 2-3: d_k -> d^c_k */
        if (!isfinite(dc)) return STATUS_NONFINITE;
        plant_advance(s, dc, n_sub, h, P);                         /* 4: hold d^c_k over the tick */
        frame_step(fr, ag[k], fk);                                 /* 5: NS under a_g,k and f_k */
    }
    *k_stop = N;
    return STATUS_OK;
}

/* ---- input / output -------------------------------------------------------------------- */

static double *read_f64(const char *path, long *count)
{
    FILE *f = fopen(path, "rb");
    if (!f) { perror(path); exit(2); }
    fseek(f, 0, SEEK_END);
    long n = ftell(f) / (long)sizeof(double);
    fseek(f, 0, SEEK_SET);
    double *buf = malloc((size_t)(n > 0 ? n : 1) * sizeof(double));
    if (!buf || fread(buf, sizeof(double), (size_t)n, f) != (size_t)n) { fprintf(stderr, "%s: read failed\n", path); exit(2); }
    fclose(f);
    *count = n;
    return buf;
}

static double take(const double *p, long np, long *pos)
{
    if (*pos >= np) { fprintf(stderr, "params file too short\n"); exit(2); }
    return p[(*pos)++];
}

static int take_count(const double *p, long np, long *pos, int max)
{
    int v = (int)take(p, np, pos);
    if (v < 1 || v > max) { fprintf(stderr, "params file: count %d outside 1..%d\n", v, max); exit(2); }
    return v;
}

int main(int argc, char **argv)
{
    if (argc != 7 && argc != 8) {
        fprintf(stderr, "usage: %s PARAMS.bin IN.bin FS N_SUB REPEATS DM_OUT.bin [FLOORS_OUT.bin]\n", argv[0]);
        return 2;
    }
    long np, N, pos = 0;
    double *p = read_f64(argv[1], &np), *d = read_f64(argv[2], &N); /* vRTHS: d holds a_g until below */
    double fs = atof(argv[3]);
    int n_sub = atoi(argv[4]), repeats = atoi(argv[5]);

    Plant P;
    Silva SP;
    int silva = np > 0 && p[0] == -2020.0; /* the benchmark's plant */
    if (silva) {
        pos = 1;
        double *sf = &SP.gain; /* Silva is 10 consecutive doubles */
        if (sizeof(Silva) != 10 * sizeof(double)) { fprintf(stderr, "unexpected Silva layout\n"); return 2; }
        for (int i = 0; i < 10; i++) sf[i] = take(p, np, &pos);
    } else {
        double *pf = &P.gp_cf; /* Plant is 20 consecutive doubles */
        if (sizeof(Plant) != 20 * sizeof(double)) { fprintf(stderr, "unexpected Plant layout\n"); return 2; }
        for (int i = 0; i < 20; i++) pf[i] = take(p, np, &pos);
    }
    double stroke_limit = take(p, np, &pos);

    Ctrl c;
    memset(&c, 0, sizeof c);
    c.code = (int)take(p, np, &pos);
    c.L = (int)take(p, np, &pos);
    c.q = take_count(p, np, &pos, MAXN);
    c.R = take(p, np, &pos);
    c.regressor = (int)take(p, np, &pos);
    c.kp = take(p, np, &pos);
    c.ki = take(p, np, &pos);
    c.integral_step = take(p, np, &pos);
    c.nw = take_count(p, np, &pos, MAXN);
    for (int i = 0; i < c.nw; i++) c.w[i] = take(p, np, &pos);
    c.n = take_count(p, np, &pos, MAXN);
    for (int i = 0; i < c.n; i++)
        for (int j = 0; j < c.n; j++) c.An[i][j] = take(p, np, &pos);
    for (int i = 0; i < c.n; i++) c.Bn[i] = take(p, np, &pos);
    for (int i = 0; i < c.n; i++) c.Cn[i] = take(p, np, &pos);
    double xhat0[MAXN], P0[MAXN][MAXN];
    for (int i = 0; i < c.q; i++) xhat0[i] = take(p, np, &pos);
    for (int i = 0; i < c.q; i++)
        for (int j = 0; j < c.q; j++) P0[i][j] = take(p, np, &pos);
    Frame fr, fr0;
    int ns_active = 0;
    if (pos < np) { /* the optional frame section: vRTHS */
        if (take(p, np, &pos) != 1.0) { fprintf(stderr, "params file: expected the frame flag 1\n"); return 2; }
        ns_active = 1;
        memset(&fr0, 0, sizeof fr0);
        fr0.m = take_count(p, np, &pos, MAXM);
        fr0.n_floors = take_count(p, np, &pos, fr0.m);
        fr0.bound = take(p, np, &pos);
        for (int i = 0; i < fr0.m; i++)
            for (int j = 0; j < fr0.m; j++) fr0.Phi[i][j] = take(p, np, &pos);
        for (int i = 0; i < fr0.m; i++)
            for (int j = 0; j < fr0.m; j++) fr0.Psi[i][j] = take(p, np, &pos);
        for (int i = 0; i < fr0.m; i++) fr0.ga[i] = take(p, np, &pos);
        for (int i = 0; i < fr0.m; i++) fr0.gf[i] = take(p, np, &pos);
        for (int i = 0; i < fr0.m; i++) fr0.y[i] = take(p, np, &pos);
        for (int i = 0; i < fr0.m; i++) fr0.y_prev[i] = take(p, np, &pos);
    }
    if (pos != np) { fprintf(stderr, "params file: %ld values left over\n", np - pos); return 2; }
    if (silva && ns_active) { fprintf(stderr, "the benchmark plant: tracking only\n"); return 2; }
    if ((argc == 8) != ns_active) {
        fprintf(stderr, "FLOORS_OUT.bin is %s\n", ns_active ? "required with a frame section" : "for vRTHS only");
        return 2;
    }
    double *ag = NULL, *floors = NULL;
    if (ns_active) { /* IN.bin was a_g; d is written by the loop */
        ag = d;
        d = malloc((size_t)N * sizeof(double));
        floors = malloc((size_t)N * fr0.n_floors * sizeof(double));
        if (!d || !floors) { fprintf(stderr, "out of memory\n"); return 2; }
    }

    CtrlState a;
    double *hist = malloc((size_t)N * (5 + c.q) * sizeof(double));
    double *dm = malloc((size_t)N * sizeof(double)), *force = malloc((size_t)N * sizeof(double));
    if (!hist || !dm || !force) { fprintf(stderr, "out of memory\n"); return 2; }
    a.dc = hist; a.dff = hist + N; a.r = hist + 2 * N; a.da = hist + 3 * N; a.dfb = hist + 4 * N;
    a.xhat_hist = hist + 5 * N;

    double best = INFINITY;
    int status = STATUS_OK, k_stop = 0;
    for (int rep = 0; rep < repeats; rep++) {
        /* fresh state, outside the timed region (bench.py rebuilds its arrays likewise) */
        memset(a.z, 0, sizeof a.z);
        memset(a.z_next, 0, sizeof a.z_next);
        memset(a.h, 0, sizeof a.h);
        memset(a.Ph, 0, sizeof a.Ph);
        memcpy(a.xhat, xhat0, sizeof a.xhat);
        memcpy(a.P, P0, sizeof a.P);
        a.S = 0.0;
        memset(hist, 0, (size_t)N * (5 + c.q) * sizeof(double));
        for (long k = 0; k < N; k++) dm[k] = force[k] = NAN;
        double s[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
        if (ns_active) {
            fr = fr0;
            memset(d, 0, (size_t)N * sizeof(double));
            for (long k = 0; k < N * fr0.n_floors; k++) floors[k] = NAN;
        }

        struct timespec t0, t1;
        clock_gettime(CLOCK_MONOTONIC, &t0);
        if (ns_active)
            status = run_vrths(d, ag, (int)N, fs, n_sub, &P, stroke_limit, &c, &a, s, dm, force, &fr, floors,
                               &k_stop);
        else if (silva)
            status = run_tracking_silva(d, (int)N, fs, n_sub, &SP, stroke_limit, &c, &a, s, dm, force, &k_stop);
        else
            status = run_tracking(d, (int)N, fs, n_sub, &P, stroke_limit, &c, &a, s, dm, force, &k_stop);
        clock_gettime(CLOCK_MONOTONIC, &t1);
        double dt = (double)(t1.tv_sec - t0.tv_sec) + 1e-9 * (double)(t1.tv_nsec - t0.tv_nsec);
        if (dt < best) best = dt;
    }

    FILE *f = fopen(argv[6], "wb");
    if (!f || fwrite(dm, sizeof(double), (size_t)N, f) != (size_t)N) { perror(argv[6]); return 2; }
    fclose(f);
    if (ns_active) {
        size_t nv = (size_t)N * fr0.n_floors;
        f = fopen(argv[7], "wb");
        if (!f || fwrite(floors, sizeof(double), nv, f) != nv) { perror(argv[7]); return 2; }
        fclose(f);
    }
    printf("%d %d %.9f\n", status, k_stop, best);
    free(p); free(d); free(ag); free(floors); free(hist); free(dm); free(force);
    return 0;
}
