/* The QP MPC's real-time step (suspopt.mpc.SemiActiveMPC, the daqp back end, the condensed
   QP), exported by suspopt.export.mpc: the same for every vehicle; the vehicle's sizes are
   in PREFIX_mpc_data.h, the QP's fixed matrices and the signals' positions in
   PREFIX_mpc_tables.h, the QP's vectors (CasADi's generated code) in PREFIX_mpc_qp.c.

   One step: the prediction's start and road window from the measurements and the preview,
   the nominal forces (the previous plan shifted), the QP's vectors, daqp on the QP
   without the travel slacks and, where its solution leaves a travel row violated, on the
   whole QP (both hot-started from the last working set, once more from none on a failure),
   the plan; on a failure the previous plan's next stage while it lasts, else the passive
   force. The force is projected onto the band between the measured soft and hard forces
   and turned into the damper's input (PREFIX_mpc_qp.c). No allocation: daqp's workspace
   lives in PREFIX_mpc (see PREFIX_mpc_daqp_attach). */
#include <math.h>
#include <string.h>
#include "PREFIX_mpc.h"
#include "api.h"
#include "daqp.h"
#include "utils.h"
#include "auxiliary.h"
#include "PREFIX_mpc_tables.h"

/* A row with a travel slack counts as satisfied by the reduced solution within CHECK_TOL
   (scaled units). daqp's primal tolerance: 1e-9 of F_scale, about 1e-6 N. (daqp fixes a
   row whose bounds lie closer than its zero tolerance, 1e-11, as an equality; none is
   one here, so PREFIX_mpc_qp.c keeps each interval at least 1e-10 wide.) */
#define PREFIXU_MPC_CHECK_TOL 1e-9
#define PREFIXU_MPC_PRIMAL_TOL 1e-9

/* daqp's workspace over the caller's arrays, as daqp's own set-up would allocate them
   (allocate_daqp_workspace and allocate_daqp_ldp of daqp 0.11.0, no soft constraints), then
   the LDP formed (the Hessian factorised once). Returns daqp's flag (< 0: failed). */
static int PREFIX_mpc_daqp_attach(PREFIX_mpc_daqp *d, int n, int m, int ms, const double *H,
    const double *A, double *const *buf, int *const *ibuf) {
  DAQPWorkspace *w = &d->work;
  int i;
  memset(w, 0, sizeof *w);
  memset(&d->qp, 0, sizeof d->qp);
  memset(&d->res, 0, sizeof d->res);
  daqp_default_settings(&d->settings);
  d->settings.primal_tol = PREFIXU_MPC_PRIMAL_TOL;
  d->settings.iter_limit = PREFIXU_MPC_ITER_LIMIT;
  d->settings.eq_reduction = DAQP_EQ_REDUCTION_OFF; /* no equality rows: nothing to reduce */
  d->settings.presolve = 0;
  w->settings = &d->settings;
  /* the problem: buf[0] f (n), [1] bupper (m), [2] blower (m), [3] x (n + 1), [4] lam
     (m + 1); ibuf[0] sense (m) */
  d->qp.n = n; d->qp.m = m; d->qp.ms = ms;
  d->qp.H = (c_float *) H; /* read only (daqp reads H and A, never writes them) */
  d->qp.A = (c_float *) A;
  d->qp.f = buf[0]; d->qp.bupper = buf[1]; d->qp.blower = buf[2];
  d->qp.sense = ibuf[0];
  d->qp.nh = 0;
  for (i = 0; i < m; ++i) { buf[1][i] = DAQP_INF; buf[2][i] = -DAQP_INF; ibuf[0][i] = 0; }
  for (i = 0; i < n; ++i) buf[0][i] = 0.0;
  d->res.x = buf[3]; d->res.lam = buf[4];
  /* the iterates: [5] lam (n + 1), [6] lam_star (n + 1), [7] D (n + 1), [8] xldl (n + 1),
     [9] zldl (n + 1), [10] L ((n + 1)(n + 2) / 2), [11] u (n), [12] xold (n); ibuf[1] WS
     (n + 1), [2] prox_mask (n) */
  w->n = n;
  w->lam = buf[5]; w->lam_star = buf[6]; w->D = buf[7]; w->xldl = buf[8]; w->zldl = buf[9];
  w->L = buf[10]; w->u = buf[11]; w->x = w->u; w->xold = buf[12];
  w->WS = ibuf[1]; w->prox_mask = ibuf[2];
  for (i = 0; i < n; ++i) { w->u[i] = 0.0; w->prox_mask[i] = 0; }
  w->outer_iter = 1;
  reset_daqp_workspace(w);
  /* the LDP: [13] scaling (m), [14] M (n (m - ms)), [15] Mu (m - ms), [16] dupper (m),
     [17] dlower (m), [18] Rinv (n (n + 1) / 2), [19] v (n); ibuf[3] sense (m) */
  w->scaling = buf[13];
  for (i = 0; i < ms; ++i) w->scaling[i] = 1.0;
  w->M = buf[14]; w->Mu = m > ms ? buf[15] : NULL;
  w->dupper = buf[16]; w->dlower = buf[17]; w->sense = ibuf[3];
  w->Rinv = buf[18]; w->v = buf[19];
  return daqp_update_ldp(DAQP_UPDATE_M + DAQP_UPDATE_d + DAQP_UPDATE_sense + DAQP_UPDATE_Rinv
                             + DAQP_UPDATE_v, w, &d->qp);
}

static void PREFIX_mpc_cold(PREFIX_mpc_daqp *d) {
  if (d->ok < 0) return;
  daqp_deactivate_constraints(&d->work);
  reset_daqp_workspace(&d->work);
}

/* The vectors in place (f, bupper, blower), solve from the last working set (once more
   from none on a failure). */
static int PREFIX_mpc_solve(PREFIX_mpc_daqp *d) {
  int flag;
  if (d->ok < 0) return d->ok;
  flag = daqp_update_ldp(DAQP_UPDATE_v + DAQP_UPDATE_d, &d->work, &d->qp);
  if (flag < 0) return flag;
  daqp_solve(&d->res, &d->work);
  if (d->res.exitflag < 0) {
    PREFIX_mpc_cold(d);
    daqp_solve(&d->res, &d->work);
  }
  return d->res.exitflag;
}

#define PREFIXU_MPC_BUFFERS(p)                                                              \
  double *p##_b[20] = {s->p##_f, s->p##_bu, s->p##_bl, s->p##_x, s->p##_rlam, s->p##_lam,  \
                       s->p##_lam_star, s->p##_D, s->p##_xldl, s->p##_zldl, s->p##_L,      \
                       s->p##_u, s->p##_xold, s->p##_scaling, s->p##_M, s->p##_Mu,         \
                       s->p##_dupper, s->p##_dlower, s->p##_Rinv, s->p##_v};               \
  int *p##_i[4] = {s->p##_qsense, s->p##_WS, s->p##_prox, s->p##_sense}

int PREFIX_mpc_init(PREFIX_mpc *s) {
  PREFIXU_MPC_BUFFERS(red);
  PREFIXU_MPC_BUFFERS(full);
  memset(s, 0, sizeof *s);
  s->red.ok = -100;
  if (PREFIXU_MPC_NR > 0) {
    s->red.ok = PREFIX_mpc_daqp_attach(&s->red, PREFIXU_MPC_NR, PREFIXU_MPC_MR,
                                       PREFIXU_MPC_NR, PREFIX_mpc_H_red, PREFIX_mpc_A_red,
                                       red_b, red_i);
    if (s->red.ok < 0) return -1;
  }
  s->full.ok = PREFIX_mpc_daqp_attach(&s->full, PREFIXU_MPC_NZ, PREFIXU_MPC_MF, PREFIXU_MPC_NZ,
                                      PREFIX_mpc_H_full, PREFIX_mpc_A_full, full_b, full_i);
  if (s->full.ok < 0) return -1;
  PREFIX_mpc_reset(s);
  return 0;
}

void PREFIX_mpc_reset(PREFIX_mpc *s) {
  PREFIX_mpc_cold(&s->red);
  PREFIX_mpc_cold(&s->full);
  s->have_plan = 0;
  s->age = 0;
}

/* The QP's solution z (n) from theta and the nominal forces: daqp's exit flag (> 0 optimal).
   The vectors go straight into the daqp problems' arrays. */
static int PREFIX_mpc_qp(PREFIX_mpc *s) {
  const casadi_real *arg[PREFIXU_MPC_SZ_ARG];
  casadi_real *res[PREFIXU_MPC_SZ_RES];
  int flag = -100, full = 1, i, j;
  arg[0] = s->theta; arg[1] = s->fnom;
  res[0] = s->full_f; res[1] = s->red_bl; res[2] = s->red_bu; res[3] = s->full_bl;
  res[4] = s->full_bu; res[5] = s->chk_lo; res[6] = s->chk_up;
  PREFIX_mpc_vectors(arg, res, s->iw, s->w, 0);
  if (s->red.ok >= 0) {
    for (j = 0; j < PREFIXU_MPC_NR; ++j) s->red_f[j] = s->full_f[j];
    flag = PREFIX_mpc_solve(&s->red);
    if (flag > 0) {
      full = 0;
      arg[0] = s->red_x;
      res[0] = s->chk_ax;
      PREFIX_mpc_check(arg, res, s->iw, s->w, 0);
      for (i = 0; i < PREFIXU_MPC_NCHK && !full; ++i)
        if (s->chk_ax[i] > s->chk_up[i] + PREFIXU_MPC_CHECK_TOL
            || s->chk_ax[i] < s->chk_lo[i] - PREFIXU_MPC_CHECK_TOL)
          full = 1;
      if (!full) {
        for (j = 0; j < PREFIXU_MPC_NR; ++j) s->z[j] = s->red_x[j];
        for (j = PREFIXU_MPC_NR; j < PREFIXU_MPC_NZ; ++j) s->z[j] = 0.0;
      }
    }
  }
  if (full) {
    flag = PREFIX_mpc_solve(&s->full);
    for (j = 0; j < PREFIXU_MPC_NZ; ++j) s->z[j] = s->full_x[j];
  }
  s->full_solve = full;
  return flag;
}

int PREFIX_mpc_step(PREFIX_mpc *s, const double *meas, const double *preview,
                    double *commands) {
  const casadi_real *arg[PREFIXU_MPC_SZ_ARG];
  casadi_real *res[PREFIXU_MPC_SZ_RES];
  double stage[PREFIXU_MPC_ND], used[PREFIXU_MPC_NUSED];
  const double *plan = NULL;
  int i, j, k, flag, ok, status = 0;
  const int nd = PREFIXU_MPC_ND, nf = PREFIXU_MPC_NF;
#if !PREFIXU_MPC_PREVIEW
  (void) preview; /* the road now is in meas */
#endif
  /* theta: the prediction's start, then the road at the N + 1 samples of the horizon */
  for (i = 0; i < PREFIXU_MPC_NXP; ++i) s->theta[i] = meas[PREFIX_mpc_theta_meas[i]];
  for (k = 0; k <= PREFIXU_MPC_N; ++k)
    for (j = 0; j < PREFIXU_MPC_NW; ++j) {
      double v;
#if PREFIXU_MPC_PREVIEW
      v = preview[k * PREFIXU_MPC_NW + j];
#else /* a level road ahead at its current height */
      v = PREFIX_mpc_rate_row[j] ? 0.0 : meas[PREFIX_mpc_road_meas[j]];
#endif
      s->theta[PREFIXU_MPC_NXP + k * PREFIXU_MPC_NW + j] = v;
    }
  /* the nominal forces: the previous plan shifted by one stage (its last repeated) */
  if (s->have_plan) {
    for (i = 0; i < nf - nd; ++i) s->fnom[i] = s->fprev[i + nd];
    for (i = nf - nd; i < nf; ++i) s->fnom[i] = s->fprev[i];
  } else {
    for (i = 0; i < nf; ++i) s->fnom[i] = 0.0;
  }
  flag = PREFIX_mpc_qp(s);
  s->flag = flag;
  ok = flag > 0;
  for (j = 0; ok && j < PREFIXU_MPC_NZ; ++j) ok = isfinite(s->z[j]);
  if (ok) {
    for (i = 0; i < nf; ++i) s->fprev[i] = s->z[i] * PREFIXU_MPC_F_SCALE;
    s->have_plan = 1;
    s->age = 0;
    plan = s->fprev;
  } else { /* the fallback */
    status = 1;
    s->age += 1;
    if (s->have_plan && s->age < PREFIXU_MPC_N) plan = s->fprev + s->age * nd;
  }
  for (i = 0; i < nd; ++i) {
    double a = meas[PREFIX_mpc_isoft[i]], b = meas[PREFIX_mpc_ihard[i]];
    double lo = a < b ? a : b, hi = a < b ? b : a, f;
    if (plan != NULL) f = plan[i];
    else if (PREFIX_mpc_band[i]) f = -PREFIX_mpc_c_passive[i] * meas[PREFIX_mpc_iv[i]];
    else f = 0.5 * (a + b); /* a measured-curve damper: the middle of its band */
    stage[i] = f < lo ? lo : (f > hi ? hi : f);
  }
  /* the damper's input realising the force, projected onto its admissible set */
  for (i = 0; i < PREFIXU_MPC_NUSED; ++i) used[i] = meas[PREFIX_mpc_used_meas[i]];
  arg[0] = stage; arg[1] = used;
  res[0] = commands;
  PREFIX_mpc_input(arg, res, s->iw, s->w, 0);
  return status;
}
