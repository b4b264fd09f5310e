/* The QP MPC's daqp step (suspopt.mpc.backends.DaqpBackend), compiled and cached by
   suspopt._compile.compiled_library against CasADi's bundled daqp. */
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <math.h>
#include "api.h"
#include "daqp.h"
#include "utils.h"
#include "auxiliary.h"

/* One daqp problem over the first n decision variables: each variable's simple bound
   read from one row of A (bound_row, bound_a), the other rows (gen_rows) general. */
typedef struct {
  int n, mg, ok;
  int *bound_row, *gen_rows;
  double *bound_a;
  DAQPProblem qp;
  DAQPWorkspace *work;
  DAQPResult res;
} SoDaqp;

typedef struct {
  int n, nrow, nf, ns, nd, N, ntheta, ng, affine, ncurve, ngrid, nb, nchk;
  double F_scale, S_scale, travel_max, v0, dv;
  double *G, *Vu, *q_const, *ncmin, *ncmax, *clo, *chi, *lb_slack, *ub_slack, *A;
  int *crows, *chk_rows;
  double *g, *vhat, *q, *lo, *up;
  SoDaqp red, full;
  /* the policy step: where theta's states and road inputs come from, the dampers'
     measured soft and hard forces, the previous plan */
  int pol_nx, pol_nw, pol_nd, *pol_ix, *pol_iw, *pol_isoft, *pol_ihard;
  double *theta, *fnom, *fprev;
} SoQP;

#define BIG 1e30
/* daqp fixes a row whose bounds lie closer than its zero tolerance (1e-11) as an equality
   for good; no row is an equality here, so each interval is kept at least this wide. */
#define MIN_WIDTH 1e-10
/* A row involving the travel slacks counts as satisfied by the reduced solution within
   this (scaled) tolerance. */
#define CHECK_TOL 1e-9
/* daqp's primal tolerance (1e-6 by default), in the scaled units of the QP (forces in
   units of F_scale, about 1 kN): 1e-9 is about 1e-6 N. */
#define PRIMAL_TOL 1e-9

static double *so_copy(const double *a, long n) {
  double *b = (double *) malloc((n > 0 ? n : 1) * sizeof(double));
  if (b && n > 0) memcpy(b, a, n * sizeof(double));
  return b;
}
static int *so_copyi(const int *a, long n) {
  int *b = (int *) malloc((n > 0 ? n : 1) * sizeof(int));
  if (b && n > 0) memcpy(b, a, n * sizeof(int));
  return b;
}

/* H: the leading n x n block of the (ld x ld) Hessian; A: all rows, ld columns. */
static void so_daqp_init(SoDaqp *d, int n, int ld, const double *H, const double *A,
    const int *bound_row, const double *bound_a, const int *gen_rows, int mg) {
  d->n = n; d->mg = mg; d->ok = -100;
  d->bound_row = so_copyi(bound_row, n); d->bound_a = so_copy(bound_a, n);
  d->gen_rows = so_copyi(gen_rows, mg);
  int m = n + mg;
  d->qp.n = n; d->qp.m = m; d->qp.ms = n;
  d->qp.H = (double *) malloc((long) n * n * sizeof(double));
  d->qp.A = (double *) malloc(((long) mg * n + 1) * sizeof(double));
  if (!d->qp.H || !d->qp.A || !d->gen_rows) return; /* d->ok stays -100: not set up */
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) d->qp.H[(long) i * n + j] = H[(long) i * ld + j];
  for (int r = 0; r < mg; ++r) for (int j = 0; j < n; ++j)
    d->qp.A[(long) r * n + j] = A[(long) gen_rows[r] * ld + j];
  d->qp.f = (double *) calloc(n, sizeof(double));
  d->qp.bupper = (double *) malloc(m * sizeof(double));
  d->qp.blower = (double *) malloc(m * sizeof(double));
  d->qp.sense = (int *) calloc(m, sizeof(int));
  for (int i = 0; i < m; ++i) { d->qp.bupper[i] = DAQP_INF; d->qp.blower[i] = -DAQP_INF; }
  d->res.x = (double *) calloc(n + 1, sizeof(double));
  d->res.lam = (double *) calloc(m + 1, sizeof(double));
  /* zeroed, with room to spare: the workspace's tail depends on daqp's build options */
  d->work = (DAQPWorkspace *) calloc(1, sizeof(DAQPWorkspace) + 256);
  if (!d->qp.H || !d->qp.A || !d->qp.f || !d->qp.bupper || !d->qp.blower || !d->qp.sense
      || !d->res.x || !d->res.lam || !d->work || !d->bound_row || !d->bound_a || !d->gen_rows)
    return;
  double t;
  d->ok = setup_daqp(&d->qp, d->work, &t); /* the Hessian is factorised here, once */
  /* The settings daqp allocated: tightened only where they read as daqp's defaults (the
     workspace's layout past its first fields depends on daqp's build options). */
  DAQPSettings *st = d->ok >= 0 ? d->work->settings : NULL;
  if (st && st->primal_tol == DEFAULT_PRIM_TOL && st->iter_limit == DEFAULT_ITER_LIMIT
      && st->zero_tol == DEFAULT_ZERO_TOL)
    st->primal_tol = PRIMAL_TOL;
}

static void so_daqp_free(SoDaqp *d) {
  if (d->ok >= 0) { free_daqp_workspace(d->work); free_daqp_ldp(d->work); }
  free(d->work); free(d->bound_row); free(d->bound_a); free(d->gen_rows);
  free(d->qp.H); free(d->qp.A); free(d->qp.f); free(d->qp.bupper); free(d->qp.blower);
  free(d->qp.sense); free(d->res.x); free(d->res.lam);
}

static void so_daqp_cold(SoDaqp *d) {
  if (d->ok < 0) return;
  deactivate_constraints(d->work);
  reset_daqp_workspace(d->work);
}

/* Vectors in, solve from the last working set (once more from none on a failure). */
static int so_daqp_solve(SoDaqp *d, const double *q, const double *lo, const double *up) {
  if (d->ok < 0) return d->ok;
  int n = d->n;
  for (int j = 0; j < n; ++j) {
    d->qp.f[j] = q[j];
    int r = d->bound_row[j];
    if (r < 0) { d->qp.bupper[j] = DAQP_INF; d->qp.blower[j] = -DAQP_INF; continue; }
    double a = d->bound_a[j], l = lo[r], u = up[r];
    l = l <= -BIG ? -DAQP_INF : l / a;
    u = u >= BIG ? DAQP_INF : u / a;
    d->qp.blower[j] = l;
    d->qp.bupper[j] = u - l < MIN_WIDTH ? l + MIN_WIDTH : u;
  }
  for (int i = 0; i < d->mg; ++i) {
    int r = d->gen_rows[i];
    double l = lo[r], u = up[r];
    d->qp.blower[n + i] = l;
    d->qp.bupper[n + i] = u - l < MIN_WIDTH ? l + MIN_WIDTH : u;
  }
  int flag = update_ldp(UPDATE_v + UPDATE_d, d->work);
  if (flag < 0) return flag;
  daqp_solve(&d->res, d->work);
  if (d->res.exitflag < 0) {
    so_daqp_cold(d);
    daqp_solve(&d->res, d->work);
  }
  return d->res.exitflag;
}

/* ints: n, nrow, nf, ns, nd, N, ntheta, affine, ncurve, ngrid, n_band_rows,
         n_red, mg_red, mg_full, n_check;
   dbl: F_scale, S_scale, travel_max, v0, dv */
CASADI_SYMBOL_EXPORT void *so_new(const int *ints, const double *dbl, const double *H,
    const double *A, const double *G, const double *Vu, const double *q_const,
    const double *ncmin, const double *ncmax, const int *crows, const double *clo,
    const double *chi, const double *lb_slack, const double *ub_slack,
    const int *red_bound_row, const double *red_bound_a, const int *red_gen,
    const int *full_bound_row, const double *full_bound_a, const int *full_gen,
    const int *chk_rows) {
  SoQP *s = (SoQP *) calloc(1, sizeof(SoQP));
  if (!s) return NULL;
  s->n = ints[0]; s->nrow = ints[1]; s->nf = ints[2]; s->ns = ints[3]; s->nd = ints[4];
  s->N = ints[5]; s->ntheta = ints[6]; s->affine = ints[7]; s->ncurve = ints[8];
  s->ngrid = ints[9]; s->nb = ints[10];
  int n_red = ints[11], mg_red = ints[12], mg_full = ints[13];
  s->nchk = ints[14];
  s->ng = 2 * s->nf + s->ns;
  s->F_scale = dbl[0]; s->S_scale = dbl[1]; s->travel_max = dbl[2]; s->v0 = dbl[3];
  s->dv = dbl[4];
  int n = s->n, nf = s->nf, nsl = s->nrow - s->nb - 2 * s->ns;
  s->G = so_copy(G, (long) s->ng * s->ntheta);
  s->Vu = so_copy(Vu, (long) nf * nf);
  s->q_const = so_copy(q_const, n);
  s->ncmin = so_copy(ncmin, nf); s->ncmax = so_copy(ncmax, nf);
  s->crows = so_copyi(crows, (long) s->ncurve * s->N);
  s->clo = so_copy(clo, (long) s->ncurve * s->ngrid);
  s->chi = so_copy(chi, (long) s->ncurve * s->ngrid);
  s->lb_slack = so_copy(lb_slack, nsl); s->ub_slack = so_copy(ub_slack, nsl);
  s->A = so_copy(A, (long) s->nrow * n);
  s->chk_rows = so_copyi(chk_rows, s->nchk);
  s->g = (double *) malloc(s->ng * sizeof(double));
  s->vhat = (double *) malloc((nf + 1) * sizeof(double));
  s->q = (double *) malloc(n * sizeof(double));
  s->lo = (double *) malloc(s->nrow * sizeof(double));
  s->up = (double *) malloc(s->nrow * sizeof(double));
  if (n_red > 0) /* else no reduced problem: every step solves the whole QP */
    so_daqp_init(&s->red, n_red, n, H, A, red_bound_row, red_bound_a, red_gen, mg_red);
  else
    s->red.ok = -100;
  so_daqp_init(&s->full, n, n, H, A, full_bound_row, full_bound_a, full_gen, mg_full);
  return s;
}

/* daqp's set-up flags of the reduced and the full problem (negative: failed). */
CASADI_SYMBOL_EXPORT void so_status(void *h, int *flags) {
  SoQP *s = (SoQP *) h;
  flags[0] = s->red.ok; flags[1] = s->full.ok;
}

static double so_interp(const double *tab, int ngrid, double v0, double dv, double v) {
  double x = (v - v0) / dv;
  if (x <= 0.0) return tab[0];
  if (x >= ngrid - 1) return tab[ngrid - 1];
  int i = (int) x;
  if (i > ngrid - 2) i = ngrid - 2;
  double a = x - i;
  return (1.0 - a) * tab[i] + a * tab[i + 1];
}

/* q (n), lo / up (rows of A): CondensedQP.vectors. */
CASADI_SYMBOL_EXPORT void so_vectors(void *h, const double *theta, const double *fnom,
    double *q, double *lo, double *up) {
  SoQP *s = (SoQP *) h;
  int nf = s->nf, ns = s->ns, nt = s->ntheta, nb = s->nb;
  for (int i = 0; i < s->ng; ++i) {
    const double *r = s->G + (long) i * nt;
    double acc = 0.0;
    for (int j = 0; j < nt; ++j) acc += r[j] * theta[j];
    s->g[i] = acc;
  }
  for (int i = 0; i < s->n; ++i) q[i] = s->q_const[i];
  for (int i = 0; i < nf; ++i) q[i] = s->g[i] * s->F_scale;
  const double *vc = s->g + nf, *dc = s->g + 2 * nf;
  for (int i = 0; i < nf; ++i) {
    const double *r = s->Vu + (long) i * nf;
    double acc = vc[i];
    for (int j = 0; j < nf; ++j) acc += r[j] * fnom[j];
    s->vhat[i] = acc;
  }
  if (s->affine) {
    for (int i = 0; i < nf; ++i) {
      int pos = s->vhat[i] >= 0.0;
      double a_off = s->ncmin[i] * vc[i], c_off = s->ncmax[i] * vc[i];
      lo[i] = -BIG;
      up[i] = pos ? a_off : BIG;
      lo[nf + i] = pos ? -BIG : a_off;
      up[nf + i] = BIG;
      lo[2 * nf + i] = pos ? c_off : -BIG;
      up[2 * nf + i] = BIG;
      lo[3 * nf + i] = -BIG;
      up[3 * nf + i] = pos ? BIG : c_off;
    }
  } else {
    for (int i = 0; i < nf; ++i) {
      double v = s->vhat[i], vp = v > 0.0 ? v : 0.0, vn = v - vp;
      lo[i] = s->ncmax[i] * vp + s->ncmin[i] * vn;
      up[i] = s->ncmin[i] * vp + s->ncmax[i] * vn;
    }
    for (int c = 0; c < s->ncurve; ++c) {
      const double *tl = s->clo + (long) c * s->ngrid, *th = s->chi + (long) c * s->ngrid;
      for (int k = 0; k < s->N; ++k) {
        int r = s->crows[c * s->N + k];
        lo[r] = so_interp(tl, s->ngrid, s->v0, s->dv, s->vhat[r]);
        up[r] = so_interp(th, s->ngrid, s->v0, s->dv, s->vhat[r]);
      }
    }
  }
  double Ss = s->S_scale, tm = s->travel_max;
  for (int i = 0; i < ns; ++i) {
    lo[nb + i] = -BIG;
    up[nb + i] = (tm - dc[i]) / Ss;
    lo[nb + ns + i] = (-tm - dc[i]) / Ss;
    up[nb + ns + i] = BIG;
  }
  int nsl = s->nrow - nb - 2 * ns;
  for (int i = 0; i < nsl; ++i) {
    lo[nb + 2 * ns + i] = s->lb_slack[i];
    up[nb + 2 * ns + i] = s->ub_slack[i];
  }
}

/* One step: the vectors, then the QP without the travel slacks (forces and band slacks
   only); if its solution keeps every row with a travel slack satisfied at zero slack, it
   is the full QP's optimum (the slacks cost a nonnegative linear term and are coupled to
   nothing else), else the full QP is solved. Each from its last working set, with the
   Hessian factorised at set-up. z (n) out; info: [seconds, iterations, full QP solved].
   Returns daqp's exit flag (> 0: optimal). */
CASADI_SYMBOL_EXPORT int so_step(void *h, const double *theta, const double *fnom, double *z,
    double *info) {
  SoQP *s = (SoQP *) h;
  struct timespec t0, t1;
  clock_gettime(CLOCK_MONOTONIC, &t0);
  so_vectors(h, theta, fnom, s->q, s->lo, s->up);
  int n = s->n, nr = s->red.n, flag = -100, iters = 0, full = 1;
  if (s->red.ok >= 0) {
    flag = so_daqp_solve(&s->red, s->q, s->lo, s->up);
    iters += s->red.res.iter;
    if (flag > 0) {
      full = 0;
      for (int i = 0; i < s->nchk && !full; ++i) {
        int r = s->chk_rows[i];
        const double *a = s->A + (long) r * n;
        double acc = 0.0;
        for (int j = 0; j < nr; ++j) acc += a[j] * s->red.res.x[j];
        if (acc > s->up[r] + CHECK_TOL || acc < s->lo[r] - CHECK_TOL) full = 1;
      }
      if (!full) {
        for (int j = 0; j < nr; ++j) z[j] = s->red.res.x[j];
        for (int j = nr; j < n; ++j) z[j] = 0.0;
      }
    }
  }
  if (full) {
    flag = so_daqp_solve(&s->full, s->q, s->lo, s->up);
    iters += s->full.res.iter;
    for (int j = 0; j < n; ++j) z[j] = s->full.res.x[j];
  }
  clock_gettime(CLOCK_MONOTONIC, &t1);
  info[0] = (double) (t1.tv_sec - t0.tv_sec) + 1e-9 * (double) (t1.tv_nsec - t0.tv_nsec);
  info[1] = iters;
  info[2] = full;
  return flag;
}

/* Where the policy step reads theta (states ix of x, road inputs iw of w) and the soft and
   hard forces of each damper in the measurements y. */
CASADI_SYMBOL_EXPORT int so_policy_setup(void *h, int nx, const int *ix, int nw, const int *iw,
    int nd, const int *isoft, const int *ihard) {
  SoQP *s = (SoQP *) h;
  s->pol_nx = nx; s->pol_nw = nw; s->pol_nd = nd;
  s->pol_ix = so_copyi(ix, nx); s->pol_iw = so_copyi(iw, nw);
  s->pol_isoft = so_copyi(isoft, nd); s->pol_ihard = so_copyi(ihard, nd);
  s->theta = (double *) calloc(s->ntheta, sizeof(double));
  s->fnom = (double *) calloc(s->nf, sizeof(double));
  s->fprev = (double *) calloc(s->nf, sizeof(double));
  return s->pol_ix && s->pol_iw && s->pol_isoft && s->pol_ihard && s->theta && s->fnom
         && s->fprev;
}

/* The whole controller step on a success: theta from the plant state x and the road w
   (n_dist rows, ncols columns, C order; past its last column the road is held), the
   nominal forces (the previous plan shifted when have_plan, else zero), so_step, the plan
   F (nf) [N] and the command: its first stage projected onto [min, max] of the measured
   soft and hard forces in y. A failure (flag <= 0, or a solution not finite) leaves F and
   cmd alone and the previous plan in place. */
CASADI_SYMBOL_EXPORT int so_policy(void *h, const double *x, const double *w, int ncols,
    const double *y, int have_plan, double *cmd, double *F, double *z, double *info) {
  SoQP *s = (SoQP *) h;
  int nx = s->pol_nx, nw = s->pol_nw, nd = s->pol_nd, nf = s->nf;
  for (int i = 0; i < nx; ++i) s->theta[i] = x[s->pol_ix[i]];
  for (int k = 0; k <= s->N; ++k) {
    int col = k < ncols ? k : ncols - 1;
    for (int j = 0; j < nw; ++j) s->theta[nx + k * nw + j] = w[(long) s->pol_iw[j] * ncols + col];
  }
  if (have_plan) {
    for (int i = 0; i < nf - nd; ++i) s->fnom[i] = s->fprev[i + nd];
    for (int i = nf - nd; i < nf; ++i) s->fnom[i] = s->fprev[i];
  } else {
    for (int i = 0; i < nf; ++i) s->fnom[i] = 0.0;
  }
  int flag = so_step(h, s->theta, s->fnom, z, info);
  if (flag <= 0) return flag;
  for (int j = 0; j < s->n; ++j) if (!isfinite(z[j])) return -101;
  for (int i = 0; i < nf; ++i) s->fprev[i] = F[i] = z[i] * s->F_scale;
  for (int c = 0; c < nd; ++c) {
    double a = y[s->pol_isoft[c]], b = y[s->pol_ihard[c]];
    double lo = a < b ? a : b, hi = a < b ? b : a, f = F[c];
    cmd[c] = f < lo ? lo : (f > hi ? hi : f);
  }
  return flag;
}

/* The previous plan (nf) [N] the next policy step shifts into its nominal forces. */
CASADI_SYMBOL_EXPORT void so_set_plan(void *h, const double *F) {
  SoQP *s = (SoQP *) h;
  for (int i = 0; i < s->nf; ++i) s->fprev[i] = F[i];
}

/* Forget the working sets: the next solves start from none. */
CASADI_SYMBOL_EXPORT void so_reset(void *h) {
  SoQP *s = (SoQP *) h;
  so_daqp_cold(&s->red);
  so_daqp_cold(&s->full);
}

CASADI_SYMBOL_EXPORT void so_free(void *h) {
  SoQP *s = (SoQP *) h;
  if (!s) return;
  so_daqp_free(&s->red);
  so_daqp_free(&s->full);
  free(s->G); free(s->Vu); free(s->q_const); free(s->ncmin); free(s->ncmax); free(s->crows);
  free(s->clo); free(s->chi); free(s->lb_slack); free(s->ub_slack); free(s->A);
  free(s->pol_ix); free(s->pol_iw); free(s->pol_isoft); free(s->pol_ihard);
  free(s->theta); free(s->fnom); free(s->fprev);
  free(s->chk_rows); free(s->g); free(s->vhat); free(s->q); free(s->lo); free(s->up);
  free(s);
}
