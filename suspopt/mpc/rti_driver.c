/* The nonlinear MPC's real-time iteration in one call (suspopt.mpc.rti.CondensedRTI):
   the stage linearisation (the CasADi Functions nmpc_stage and nmpc_terminal generated
   ahead of this source), the condensing of the Gauss-Newton QP, its screened daqp solve
   and the update of the decision vector. Compiled and cached by
   suspopt._compile.compiled_library against CasADi's bundled daqp. */
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include "api.h"
#include "daqp.h"

#pragma GCC optimize("O3")

#define RTI_BIG 1e30
/* A bound within this of zero at the start is in the starting working set (as daqp's
   primal_init_active at v = 0). */
#define RTI_START_TOL 1e-9

typedef struct {
  int N, nx, nu, nt, nw, nr, nrN, ng, nth, nz, ns, nU, nS, nv, nin, iters;
  double cs2, slack_lin, screen;
  double *xscale, *lbg, *ubg, *lbz, *ubz;
  int *row_slack; /* the variable (index in v) of the slack a row involves, or -1 */
  DAQPSettings settings;
  /* stage outputs, N blocks each (column-major, dense) */
  double *f, *A, *B, *r, *Rx, *Ru, *g, *Gx, *Gu, *Gx1, *Gs, *rN, *RN;
  /* the condensed QP */
  double *T, *t, *J, *c, *H, *q, *Ac, *lo, *up;
  /* the reduced problem handed to daqp */
  double *Hk, *fk, *Ak, *bu, *bl, *x, *lam, *v;
  int *sense, *cols, *idx, *kept, *kept_prev, have_prev;
  /* the generated functions' work */
  const double **arg;
  double **res;
  casadi_int *iw;
  double *w;
  int qp_iters; /* daqp's iterations of the last QP */
} RtiWork;

static double *rti_alloc(long n) { return (double *) calloc(n > 0 ? n : 1, sizeof(double)); }
static int *rti_alloci(long n) { return (int *) calloc(n > 0 ? n : 1, sizeof(int)); }

CASADI_SYMBOL_EXPORT void rti_free(void *p) {
  RtiWork *s = (RtiWork *) p;
  if (!s) return;
  double *d[] = {s->xscale, s->lbg, s->ubg, s->lbz, s->ubz, s->f, s->A, s->B, s->r, s->Rx,
                 s->Ru, s->g, s->Gx, s->Gu, s->Gx1, s->Gs, s->rN, s->RN, s->T, s->t, s->J,
                 s->c, s->H, s->q, s->Ac, s->lo, s->up, s->Hk, s->fk, s->Ak, s->bu, s->bl,
                 s->x, s->lam, s->v, s->w};
  for (unsigned i = 0; i < sizeof(d) / sizeof(d[0]); ++i) free(d[i]);
  free(s->row_slack); free(s->sense); free(s->cols); free(s->idx); free(s->kept);
  free(s->kept_prev);
  free((void *) s->arg); free(s->res); free(s->iw);
  free(s);
}

/* ints: N, nx, nu, nt, nw, nr, nrN, ng, nth, nz, iterations, iter_limit, cycle_tol
   dbl: cs2, slack_lin, screen, primal_tol, dual_tol, zero_tol, pivot_tol, progress_tol,
        fval_bound, eps_prox, eta_prox, rho_soft, rel_subopt, abs_subopt
   xscale (nx), lbg, ubg (N ng), lbz, ubz (N (nu + nt)), row_slack (N ng) */
CASADI_SYMBOL_EXPORT void *rti_new(const int *ints, const double *dbl, const double *xscale,
    const double *lbg, const double *ubg, const double *lbz, const double *ubz,
    const int *row_slack) {
  RtiWork *s = (RtiWork *) calloc(1, sizeof(RtiWork));
  if (!s) return NULL;
  s->N = ints[0]; s->nx = ints[1]; s->nu = ints[2]; s->nt = ints[3]; s->nw = ints[4];
  s->nr = ints[5]; s->nrN = ints[6]; s->ng = ints[7]; s->nth = ints[8]; s->nz = ints[9];
  s->iters = ints[10];
  int N = s->N, nx = s->nx, nu = s->nu, nt = s->nt, nr = s->nr, ng = s->ng;
  s->ns = nx * (N + 1); s->nU = nu * N; s->nS = nt * N; s->nv = s->nU + s->nS;
  s->nin = ng * N;
  s->cs2 = dbl[0]; s->slack_lin = dbl[1]; s->screen = dbl[2];
  DAQPSettings *st = &s->settings;
  daqp_default_settings(st);
  /* a NaN (an int below zero) keeps daqp's default */
  double *fs[] = {&st->primal_tol, &st->dual_tol, &st->zero_tol, &st->pivot_tol,
                  &st->progress_tol, &st->fval_bound, &st->eps_prox, &st->eta_prox,
                  &st->rho_soft, &st->rel_subopt, &st->abs_subopt};
  for (int i = 0; i < 11; ++i) if (!isnan(dbl[3 + i])) *fs[i] = dbl[3 + i];
  if (ints[11] >= 0) st->iter_limit = ints[11];
  if (ints[12] >= 0) st->cycle_tol = ints[12];
  long nv = s->nv, nin = s->nin, nJ = (long) N * nr + s->nrN;
  s->xscale = rti_alloc(nx); s->lbg = rti_alloc(nin); s->ubg = rti_alloc(nin);
  s->lbz = rti_alloc(nv); s->ubz = rti_alloc(nv); s->row_slack = rti_alloci(nin);
  s->f = rti_alloc((long) N * nx); s->A = rti_alloc((long) N * nx * nx);
  s->B = rti_alloc((long) N * nx * nu); s->r = rti_alloc((long) N * nr);
  s->Rx = rti_alloc((long) N * nr * nx); s->Ru = rti_alloc((long) N * nr * nu);
  s->g = rti_alloc((long) N * ng); s->Gx = rti_alloc((long) N * ng * nx);
  s->Gu = rti_alloc((long) N * ng * nu); s->Gx1 = rti_alloc((long) N * ng * nx);
  s->Gs = rti_alloc((long) N * ng * nt); s->rN = rti_alloc(s->nrN);
  s->RN = rti_alloc((long) s->nrN * nx);
  s->T = rti_alloc((long) s->ns * s->nU); s->t = rti_alloc(s->ns);
  s->J = rti_alloc(nJ * s->nU); s->c = rti_alloc(nJ);
  s->H = rti_alloc(nv * nv); s->q = rti_alloc(nv); s->Ac = rti_alloc(nin * nv);
  s->lo = rti_alloc(nv + nin); s->up = rti_alloc(nv + nin);
  s->Hk = rti_alloc(nv * nv); s->fk = rti_alloc(nv); s->Ak = rti_alloc(nin * nv);
  s->bu = rti_alloc(nv + nin); s->bl = rti_alloc(nv + nin); s->x = rti_alloc(nv);
  s->lam = rti_alloc(nv + nin); s->v = rti_alloc(nv);
  s->sense = rti_alloci(nv + nin); s->cols = rti_alloci(nv);
  s->idx = rti_alloci(nv); s->kept = rti_alloci(nin);
  s->kept_prev = rti_alloci(nin);
  casadi_int sz[2][4] = {{0}};
  int fail = nmpc_stage_work(&sz[0][0], &sz[0][1], &sz[0][2], &sz[0][3])
             || nmpc_terminal_work(&sz[1][0], &sz[1][1], &sz[1][2], &sz[1][3]);
  casadi_int na = 0, nres = 0, niw = 0, nw = 0;
  for (int i = 0; i < 2; ++i) {
    if (sz[i][0] > na) na = sz[i][0];
    if (sz[i][1] > nres) nres = sz[i][1];
    if (sz[i][2] > niw) niw = sz[i][2];
    if (sz[i][3] > nw) nw = sz[i][3];
  }
  s->arg = (const double **) calloc(na + 1, sizeof(double *));
  s->res = (double **) calloc(nres + 1, sizeof(double *));
  s->iw = (casadi_int *) calloc(niw + 1, sizeof(casadi_int));
  s->w = rti_alloc(nw + 1);
  double *all[] = {s->xscale, s->lbg, s->ubg, s->lbz, s->ubz, s->f, s->A, s->B, s->r,
                   s->Rx, s->Ru, s->g, s->Gx, s->Gu, s->Gx1, s->Gs, s->rN, s->RN, s->T,
                   s->t, s->J, s->c, s->H, s->q, s->Ac, s->lo, s->up, s->Hk, s->fk, s->Ak,
                   s->bu, s->bl, s->x, s->lam, s->v, s->w};
  for (unsigned i = 0; i < sizeof(all) / sizeof(all[0]); ++i) fail |= !all[i];
  fail |= !s->row_slack || !s->sense || !s->cols || !s->idx || !s->kept || !s->kept_prev
          || !s->arg || !s->res || !s->iw;
  if (fail) { rti_free(s); return NULL; }
  memcpy(s->xscale, xscale, nx * sizeof(double));
  if (nin) {
    memcpy(s->lbg, lbg, nin * sizeof(double)); memcpy(s->ubg, ubg, nin * sizeof(double));
    memcpy(s->row_slack, row_slack, nin * sizeof(int));
  }
  memcpy(s->lbz, lbz, nv * sizeof(double)); memcpy(s->ubz, ubz, nv * sizeof(double));
  return s;
}

CASADI_SYMBOL_EXPORT void rti_reset(void *p) { ((RtiWork *) p)->have_prev = 0; }

/* The stage linearisations at z (scaled decision vector) and theta (x0, road samples). */
static int rti_linearise(RtiWork *s, const double *z, const double *theta) {
  int N = s->N, nx = s->nx, nu = s->nu, nt = s->nt, nw = s->nw, nr = s->nr, ng = s->ng;
  const double *X = z, *U = z + s->ns, *S = z + s->ns + s->nU, *W = theta + nx;
  for (int k = 0; k < N; ++k) {
    s->arg[0] = X + (long) k * nx; s->arg[1] = U + (long) k * nu; s->arg[2] = S + (long) k * nt;
    s->arg[3] = W + (long) k * nw; s->arg[4] = W + (long) (k + 1) * nw;
    s->arg[5] = X + (long) (k + 1) * nx;
    s->res[0] = s->f + (long) k * nx; s->res[1] = s->A + (long) k * nx * nx;
    s->res[2] = s->B + (long) k * nx * nu; s->res[3] = s->r + (long) k * nr;
    s->res[4] = s->Rx + (long) k * nr * nx; s->res[5] = s->Ru + (long) k * nr * nu;
    s->res[6] = s->g + (long) k * ng; s->res[7] = s->Gx + (long) k * ng * nx;
    s->res[8] = s->Gu + (long) k * ng * nu; s->res[9] = s->Gx1 + (long) k * ng * nx;
    s->res[10] = s->Gs + (long) k * ng * nt;
    if (nmpc_stage(s->arg, s->res, s->iw, s->w, 0)) return -1;
  }
  if (s->nrN) {
    s->arg[0] = X + (long) N * nx; s->arg[1] = W + (long) N * nw;
    s->res[0] = s->rN; s->res[1] = s->RN;
    if (nmpc_terminal(s->arg, s->res, s->iw, s->w, 0)) return -1;
  }
  return 0;
}

/* y (m) += M (m x n, column-major) x, skipping the zeros of x. */
static void rti_gemv(int m, int n, const double *M, const double *x, double *y) {
  for (int j = 0; j < n; ++j) {
    double a = x[j];
    if (a == 0.0) continue;
    const double *col = M + (long) j * m;
    for (int i = 0; i < m; ++i) y[i] += col[i] * a;
  }
}

/* y (n) += a x */
static void rti_axpy(int n, double a, const double *restrict x, double *restrict y) {
  for (int j = 0; j < n; ++j) y[j] += a * x[j];
}

/* rows (m rows of ld, row-major, the first n columns) += M (m x nx, column-major) X
   (nx rows of nU, row-major: rows of T), skipping the zeros of M. */
static void rti_rows(int m, int nx, const double *M, const double *X, int nU, int n, long ld,
                     double *rows) {
  for (int i = 0; i < m; ++i)
    for (int l = 0; l < nx; ++l) {
      double a = M[(long) l * m + i];
      if (a != 0.0) rti_axpy(n, a, X + (long) l * nU, rows + i * ld);
    }
}

/* The condensed QP at z: H, q, Ac (row-major), lo, up (bounds of v, then of the rows),
   and the state steps T v_U + t (T row-major). Forward elimination of the state steps:
   dX_{k+1} = A_k dX_k + B_k dU_k + (f_k - X_{k+1}), dX_0 = x0 / x_scale - X_0; every
   product runs along the rows of T (the columns of the commands before stage k). */
static void rti_condense(RtiWork *s, const double *z, const double *theta) {
  int N = s->N, nx = s->nx, nu = s->nu, nt = s->nt, nr = s->nr, ng = s->ng;
  int nU = s->nU, nv = s->nv, ns = s->ns;
  long nJ = (long) N * nr + s->nrN;
  /* the entries past a row's prefix written below stay zero from the allocation */
  for (int i = 0; i < nx; ++i) s->t[i] = theta[i] / s->xscale[i] - z[i];
  for (int k = 0; k < N; ++k) {
    int nk = k * nu; /* the columns of T_k that can be nonzero */
    const double *Ak = s->A + (long) k * nx * nx, *Bk = s->B + (long) k * nx * nu;
    const double *tk = s->t + (long) k * nx, *Tk = s->T + (long) k * nx * nU;
    double *t1 = s->t + (long) (k + 1) * nx, *T1 = s->T + (long) (k + 1) * nx * nU;
    for (int i = 0; i < nx; ++i) t1[i] = s->f[(long) k * nx + i] - z[(long) (k + 1) * nx + i];
    rti_gemv(nx, nx, Ak, tk, t1);
    for (int i = 0; i < nx; ++i) memset(T1 + (long) i * nU, 0, nk * sizeof(double));
    rti_rows(nx, nx, Ak, Tk, nU, nk, nU, T1);
    for (int i = 0; i < nx; ++i)
      for (int j = 0; j < nu; ++j) T1[(long) i * nU + nk + j] = Bk[(long) j * nx + i];
    /* residual rows: J_k = Rx_k T_k + Ru_k at the stage's columns, c_k = r_k + Rx_k t_k */
    const double *Rxk = s->Rx + (long) k * nr * nx, *Ruk = s->Ru + (long) k * nr * nu;
    long r0 = (long) k * nr;
    double *Jk = s->J + r0 * nU;
    for (int i = 0; i < nr; ++i) s->c[r0 + i] = s->r[r0 + i];
    rti_gemv(nr, nx, Rxk, tk, s->c + r0);
    for (int i = 0; i < nr; ++i) memset(Jk + (long) i * nU, 0, (nk + nu) * sizeof(double));
    rti_rows(nr, nx, Rxk, Tk, nU, nk, nU, Jk);
    for (int i = 0; i < nr; ++i)
      for (int j = 0; j < nu; ++j) Jk[(long) i * nU + nk + j] += Ruk[(long) j * nr + i];
    /* inequality rows: Gx_k dX_k + Gx1_k dX_{k+1} + Gu_k dU_k + Gs_k dS_k */
    if (!ng) continue;
    const double *Gxk = s->Gx + (long) k * ng * nx, *Gx1k = s->Gx1 + (long) k * ng * nx;
    const double *Guk = s->Gu + (long) k * ng * nu, *Gsk = s->Gs + (long) k * ng * nt;
    double *Ak_rows = s->Ac + (long) k * ng * nv;
    for (int i = 0; i < ng; ++i) memset(Ak_rows + (long) i * nv, 0, (nk + nu) * sizeof(double));
    rti_rows(ng, nx, Gxk, Tk, nU, nk, nv, Ak_rows);
    rti_rows(ng, nx, Gx1k, T1, nU, nk + nu, nv, Ak_rows);
    for (int i = 0; i < ng; ++i) {
      long row = (long) k * ng + i;
      double *a = Ak_rows + (long) i * nv;
      double gv = s->g[row];
      for (int l = 0; l < nx; ++l)
        gv += Gxk[(long) l * ng + i] * tk[l] + Gx1k[(long) l * ng + i] * t1[l];
      for (int j = 0; j < nu; ++j) a[nk + j] += Guk[(long) j * ng + i];
      for (int j = 0; j < nt; ++j) a[nU + k * nt + j] = Gsk[(long) j * ng + i];
      double ub = s->ubg[row] < RTI_BIG ? s->ubg[row] : RTI_BIG;
      s->lo[nv + row] = s->lbg[row] - gv;
      s->up[nv + row] = ub - gv;
    }
  }
  if (s->nrN) {
    long r0 = (long) N * nr;
    for (int i = 0; i < s->nrN; ++i) s->c[r0 + i] = s->rN[i];
    rti_gemv(s->nrN, nx, s->RN, s->t + (long) N * nx, s->c + r0);
    memset(s->J + r0 * nU, 0, (long) s->nrN * nU * sizeof(double));
    rti_rows(s->nrN, nx, s->RN, s->T + (long) N * nx * nU, nU, nU, nU, s->J + r0 * nU);
  }
  /* H = 2 J'J (+ 1e-10 I, as the sparse path's Gauss-Newton Hessian), 2 cs2 on the
     slacks, by rank-one updates with the rows of J (row r of stage k: its first
     (k + 1) nu entries); the upper triangle, then mirrored */
  for (int j = 0; j < nU; ++j) memset(s->H + (long) j * nv, 0, nU * sizeof(double));
  memset(s->q, 0, nv * sizeof(double));
  for (long r = 0; r < nJ; ++r) {
    int len = r < (long) N * nr ? (int) (r / nr + 1) * nu : nU;
    const double *Jr = s->J + r * nU;
    for (int j = 0; j < len; ++j) {
      double a = Jr[j];
      if (a != 0.0) rti_axpy(j + 1, a, Jr, s->H + (long) j * nv);
    }
    rti_axpy(len, s->c[r], Jr, s->q);
  }
  for (int j = 0; j < nU; ++j) {
    for (int i = 0; i < j; ++i) {
      double h = 2.0 * s->H[(long) j * nv + i];
      s->H[(long) j * nv + i] = s->H[(long) i * nv + j] = h;
    }
    s->H[(long) j * nv + j] = 2.0 * s->H[(long) j * nv + j] + 1e-10;
    s->q[j] *= 2.0;
  }
  const double *Sv = z + ns + nU;
  for (int j = nU; j < nv; ++j) {
    s->H[(long) j * nv + j] = 2.0 * s->cs2 + 1e-10;
    s->q[j] = 2.0 * s->cs2 * Sv[j - nU] + s->slack_lin;
  }
  for (int j = 0; j < nv; ++j) {
    double ub = s->ubz[j] < RTI_BIG ? s->ubz[j] : RTI_BIG;
    s->lo[j] = s->lbz[j] - z[ns + j];
    s->up[j] = ub - z[ns + j];
  }
}

static double rti_clip(double b) {
  return b >= RTI_BIG ? DAQP_INF : (b <= -RTI_BIG ? -DAQP_INF : b);
}

/* The condensed QP's exact solution (see CondensedRTI.solve_qp): the rows far from their
   bounds left out with the slacks they alone involve held at their lower bound, the
   solution checked against every row left out, violated rows added, solved again. */
static int rti_solve_qp(RtiWork *s) {
  int nv = s->nv, nU = s->nU, nin = s->nin;
  double tol = s->settings.primal_tol;
  const double *lo = s->lo, *up = s->up;
  for (int i = 0; i < nin; ++i)
    s->kept[i] = lo[nv + i] > -s->screen || up[nv + i] < s->screen
                 || (s->have_prev && s->kept_prev[i]);
  s->qp_iters = 0;
  for (int pass = 0; pass <= nin; ++pass) {
    int n = 0, mk = 0;
    for (int j = 0; j < nv; ++j) s->cols[j] = j < nU;
    for (int i = 0; i < nin; ++i)
      if (s->kept[i] && s->row_slack[i] >= 0) s->cols[s->row_slack[i]] = 1;
    int *idx = s->idx;
    for (int j = 0; j < nv; ++j) {
      if (s->cols[j]) idx[n++] = j;
      else s->v[j] = lo[j];
    }
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) s->Hk[(long) a * n + b] = s->H[(long) idx[a] * nv + idx[b]];
    for (int a = 0; a < n; ++a) {
      s->fk[a] = s->q[idx[a]];
      s->bu[a] = rti_clip(up[idx[a]]); s->bl[a] = rti_clip(lo[idx[a]]);
    }
    for (int i = 0; i < nin; ++i) {
      if (!s->kept[i]) continue;
      const double *row = s->Ac + (long) i * nv;
      for (int a = 0; a < n; ++a) s->Ak[(long) mk * n + a] = row[idx[a]];
      s->bu[n + mk] = rti_clip(up[nv + i]); s->bl[n + mk] = rti_clip(lo[nv + i]);
      ++mk;
    }
    int m = n + mk;
    for (int i = 0; i < m; ++i) { /* the working set at v = 0 */
      if (fabs(s->bu[i]) < RTI_START_TOL) s->sense[i] = ACTIVE;
      else if (fabs(s->bl[i]) < RTI_START_TOL) s->sense[i] = ACTIVE + LOWER;
      else s->sense[i] = 0;
    }
    DAQPProblem qp;
    memset(&qp, 0, sizeof(qp));
    qp.n = n; qp.m = m; qp.ms = n; qp.H = s->Hk; qp.f = s->fk; qp.A = s->Ak;
    qp.bupper = s->bu; qp.blower = s->bl; qp.sense = s->sense;
    DAQPResult res;
    memset(&res, 0, sizeof(res));
    res.x = s->x; res.lam = s->lam;
    DAQPSettings st = s->settings;
    daqp_quadprog(&res, &qp, &st);
    s->qp_iters += res.iter;
    int flag = res.exitflag;
    if (flag != 1 && flag != 2) return flag;
    for (int a = 0; a < n; ++a) s->v[idx[a]] = s->x[a];
    int bad = 0;
    for (int i = 0; i < nin; ++i) {
      const double *row = s->Ac + (long) i * nv;
      double acc = 0.0;
      for (int j = 0; j < nv; ++j) acc += row[j] * s->v[j];
      if (!s->kept[i] && (acc > up[nv + i] + tol || acc < lo[nv + i] - tol)) {
        s->kept[i] = 1;
        bad = 1;
      }
    }
    if (!bad) {
      memcpy(s->kept_prev, s->kept, (nin ? nin : 1) * sizeof(int));
      s->have_prev = 1;
      return flag;
    }
  }
  return -4;
}

/* The QP data at z, theta (for the tests): H (nv x nv), q, Ac (nin x nv, row-major),
   lo, up (nv + nin), T (ns x nU, row-major), t. Returns 0, or -1 if a stage failed. */
CASADI_SYMBOL_EXPORT int rti_qp(void *p, const double *z, const double *theta, double *H,
    double *q, double *Ac, double *lo, double *up, double *T, double *t) {
  RtiWork *s = (RtiWork *) p;
  if (rti_linearise(s, z, theta)) return -1;
  rti_condense(s, z, theta);
  long nv = s->nv, nin = s->nin;
  memcpy(H, s->H, nv * nv * sizeof(double)); memcpy(q, s->q, nv * sizeof(double));
  if (nin) memcpy(Ac, s->Ac, nin * nv * sizeof(double));
  memcpy(lo, s->lo, (nv + nin) * sizeof(double)); memcpy(up, s->up, (nv + nin) * sizeof(double));
  memcpy(T, s->T, (long) s->ns * s->nU * sizeof(double)); memcpy(t, s->t, s->ns * sizeof(double));
  return 0;
}

/* ``iterations`` Gauss-Newton SQP steps from z (updated in place). Returns daqp's exit
   flag of the last step (1 or 2 solved; -100 a stage evaluation failed or a step was not
   finite), and in info: the steps taken and daqp's iterations of the last step. */
CASADI_SYMBOL_EXPORT int rti_step(void *p, double *z, const double *theta, int *info) {
  RtiWork *s = (RtiWork *) p;
  int flag = -100, ns = s->ns, nU = s->nU, nv = s->nv;
  info[0] = 0; info[1] = 0;
  for (int it = 0; it < s->iters; ++it) {
    info[0] = it + 1;
    if (rti_linearise(s, z, theta)) { s->have_prev = 0; return -100; }
    rti_condense(s, z, theta);
    flag = rti_solve_qp(s);
    info[1] = s->qp_iters;
    if (flag != 1 && flag != 2) { s->have_prev = 0; return flag; }
    for (int j = 0; j < nv; ++j)
      if (!isfinite(s->v[j])) { s->have_prev = 0; return -100; }
    for (int i = 0; i < ns; ++i) {
      const double *Ti = s->T + (long) i * nU;
      double acc = s->t[i];
      for (int j = 0; j < nU; ++j) acc += Ti[j] * s->v[j];
      z[i] += acc;
    }
    for (int j = 0; j < nv; ++j) z[ns + j] += s->v[j];
  }
  return flag;
}
