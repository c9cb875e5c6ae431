/* ul_inverse window driver, compiled together with the CasADi-generated functions
 * ulk_rj (step residual and its dense Jacobian), ulk_r (the residual alone) and ulk_g
 * (feasibility margins).
 *
 * One call advances N steps of a BDF(k) discretization of the index-3 servo-constraint DAE
 * (Blajer & Kolodziejczyk 2008, eqs. 5.2-5.3; the residual is documented in symbolic.py),
 * each step solved by Newton's method and LU with partial pivoting.
 * Newton stops when every increment |dz_i| <= atol h^-d_i + rtol |z_i|, d_i the number of
 * differentiations that lie between z_i and the positions (0 for q, 1 for v, 2 for u, mu, w):
 * u reaches q only through h^2 in an index-3 DAE, so its rounding floor is eps/h^2 times the
 * size of the forces; once q and v have converged, u, mu and w are accepted where their
 * steps stop shrinking (that floor), whatever the units of the model.
 *
 * Variants of the iteration (``newton``):
 *
 * UL_FULL   Newton with the exact Jacobian at every iterate (a Jacobian and an LU per
 *           iteration); the test above on each increment. The LU runs column by column
 *           (contiguous memory), with the numbers of the row-wise elimination of kernels
 *           before 0.3 (UL_FULL_ROWWISE, kept for comparison: that LU and its checks).
 * UL_CHORD  one Jacobian per step (simplified Newton): the Jacobian at the predictor and its
 *           LU, kept for the further iterations of the step, each of which costs one
 *           residual (ulk_r, without the Jacobian) and two triangular solves. The first
 *           iteration is exactly full Newton's; the later ones contract at a rate of the
 *           order of the predictor's error (1e-9 relative at 1 ms), not quadratically but
 *           far below the 1/2 the stall test needs, so the same test accepts the step and the
 *           accepted solution meets the same tolerances. A step whose q, v increments do not
 *           shrink by THETA_MAX (4x) an iteration, or that does not converge within max_iter
 *           iterations, or meets a non-finite value or a singular Jacobian, is redone from
 *           the predictor by full Newton (UL_FULL's loop, unchanged), whose verdict is
 *           final: failures are those of full Newton, at the same step.
 *           (Tried and left: keeping the LU across steps as well, which does not work for
 *           these index-3 systems, since a Jacobian two or three steps old leaves a mode of u
 *           that contracts by only 0.5-0.9 per iteration, hidden behind the large first
 *           increment of q; and eliminating v and w by blocks (kin rows with A, acc rows with
 *           M, then an LU of n + 2m rows), whose small dense blocks cost more than the
 *           sparse-skipping LU of the whole 3n + 2m rows saves at these sizes.)
 * UL_CHORD_REDUCED  UL_CHORD with v eliminated from the linear systems, for models with
 *           q' = v (A = I): there the kin rows of J are exactly [-a I, I, 0, 0, 0]
 *           (a = alpha_0 / h), so J dz = R gives dv = R_kin + a dq, and the other rows
 *           (x: dyn, acc, b, c; y = [q, u, mu, w])
 *               (J_xq + a J_xv) dq + J_xy' dy' = R_x - J_xv R_kin,
 *           an LU of 2n + 2m rows instead of 3n + 2m (for the crane 16 instead of 21: 2.3x
 *           fewer multiplications in the LU, 1.7x in each solve) and n products per row
 *           to form it. The same solution of the same linear system, up to rounding (the
 *           pivots differ): the chord's iterates, its test and its verdicts are those of
 *           UL_CHORD; its fallback is the same full Newton.
 *
 * The Python twin of this loop is kernel.py:_window_python; both must stay identical.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define UL_OK 0
#define UL_NEWTON 1    /* Newton did not converge in max_iter iterations */
#define UL_SINGULAR 2  /* the Jacobian is singular (C or the partition degenerate) */
#define UL_NONFINITE 3 /* NaN or inf in the residual or the Jacobian */
#define UL_MARGIN 4    /* a feasibility margin is not positive */
#define STALL 0.5      /* u, mu, w steps shrinking by less than this: their rounding floor */

#define UL_FULL 0      /* newton: full Newton (a Jacobian per iteration) */
#define UL_CHORD 1     /* newton: chord Newton (a Jacobian per step) */
#define UL_FULL_ROWWISE 2  /* newton: full Newton as kernels before 0.3 (LU, checks) */
#define UL_CHORD_REDUCED 3 /* newton: chord Newton, v eliminated from the LU (A = I only) */
#define THETA_MAX 0.25 /* chord: q, v steps shrinking by less (ratio above): full Newton */
#define QV_FLOOR 1e-4  /* chord: ... unless they are this small (in tolerances): rounding */

typedef long long int ul_int;
int ulk_rj(const double** arg, double** res, ul_int* iw, double* w, int mem);
int ulk_rj_work(ul_int* sz_arg, ul_int* sz_res, ul_int* sz_iw, ul_int* sz_w);
int ulk_r(const double** arg, double** res, ul_int* iw, double* w, int mem);
int ulk_r_work(ul_int* sz_arg, ul_int* sz_res, ul_int* sz_iw, ul_int* sz_w);
int ulk_g(const double** arg, double** res, ul_int* iw, double* w, int mem);
int ulk_g_work(ul_int* sz_arg, ul_int* sz_res, ul_int* sz_iw, ul_int* sz_w);

/* y -= x u over len elements: two distinct columns (restrict: no overlap test at run time
 * before the vectorized loop, which at these lengths costs as much as the loop). */
static inline void column_update(int len, double* restrict y, const double* restrict x,
                                 double u) {
  for (int r = 0; r < len; ++r) y[r] -= x[r] * u;
}

/* LU with partial pivoting of J (column-major nz x nz) in place: unit L below the diagonal,
 * U on and above it, row interchanges (applied to whole rows) in piv. Column by column in
 * contiguous memory, skipping the zeros of the pivot row: every element gets the updates of
 * the row-wise elimination, in the same order, so the same numbers (up to the sign of an
 * exact zero), about twice as fast (and vectorizable). */
static int lu_factor(int nz, double* J, int* piv) {
  for (int c = 0; c < nz; ++c) {
    int p = c;
    double best = fabs(J[c + c * nz]);
    for (int r = c + 1; r < nz; ++r) {
      double val = fabs(J[r + c * nz]);
      if (val > best) { best = val; p = r; }
    }
    if (!(best > 0.0)) return UL_SINGULAR;
    piv[c] = p;
    if (p != c) {
      for (int j = 0; j < nz; ++j) {
        double t = J[c + j * nz]; J[c + j * nz] = J[p + j * nz]; J[p + j * nz] = t;
      }
    }
    double inv = 1.0 / J[c + c * nz];
    double* col = J + (size_t)c * nz;
    for (int r = c + 1; r < nz; ++r) col[r] *= inv;
    for (int j = c + 1; j < nz; ++j) {
      double u = J[c + j * nz];
      if (u == 0.0) continue;
      column_update(nz - c - 1, J + (size_t)j * nz + c + 1, col + c + 1, u);
    }
  }
  return UL_OK;
}

/* Solve (LU) x = b in place with the factors of lu_factor (the same operations, in the same
 * order, as eliminating b together with J, then back substitution). */
static void lu_apply(int nz, const double* LU, const int* piv, double* b) {
  for (int c = 0; c < nz; ++c) {
    if (piv[c] != c) { double t = b[c]; b[c] = b[piv[c]]; b[piv[c]] = t; }
  }
  for (int c = 0; c < nz; ++c) {
    double bc = b[c];
    if (bc == 0.0) continue;
    column_update(nz - c - 1, b + c + 1, LU + (size_t)c * nz + c + 1, bc);
  }
  for (int r = nz - 1; r >= 0; --r) {
    double acc = b[r];
    for (int j = r + 1; j < nz; ++j) acc -= LU[r + j * nz] * b[j];
    b[r] = acc / LU[r + r * nz];
  }
}

/* The LU of kernels before 0.3 (J and b eliminated together, row by row), kept to measure
 * what the column-wise LU buys (UL_FULL_ROWWISE); lu_factor + lu_apply give the same
 * numbers. Solves J x = b in place (J overwritten by its LU factors). */
static int lu_solve_rowwise(int nz, double* J, double* b) {
  for (int c = 0; c < nz; ++c) {
    int piv = c;
    double best = fabs(J[c + c * nz]);
    for (int r = c + 1; r < nz; ++r) {
      double val = fabs(J[r + c * nz]);
      if (val > best) { best = val; piv = r; }
    }
    if (!(best > 0.0)) return UL_SINGULAR;
    if (piv != c) {
      for (int j = 0; j < nz; ++j) {
        double t = J[c + j * nz]; J[c + j * nz] = J[piv + j * nz]; J[piv + j * nz] = t;
      }
      double t = b[c]; b[c] = b[piv]; b[piv] = t;
    }
    double inv = 1.0 / J[c + c * nz];
    for (int r = c + 1; r < nz; ++r) {
      double f = J[r + c * nz] * inv;
      if (f == 0.0) continue;
      J[r + c * nz] = f;
      for (int j = c + 1; j < nz; ++j) J[r + j * nz] -= f * J[c + j * nz];
      b[r] -= f * b[c];
    }
  }
  for (int r = nz - 1; r >= 0; --r) {
    double acc = b[r];
    for (int j = r + 1; j < nz; ++j) acc -= J[r + j * nz] * b[j];
    b[r] = acc / J[r + r * nz];
  }
  return UL_OK;
}

/* Whether all of x[0..n) are finite: x * 0 is NaN exactly for an infinite or NaN x, and NaN
 * stays in a sum (no branch per element). Four sums side by side: one sum is a chain of
 * dependent additions (a latency of ~4 cycles per element, 15 % of a crane window for the
 * 441 entries of J), four are independent and vectorize; NaN in any stays in their total. */
static int all_finite(const double* x, int n) {
  double a0 = 0.0, a1 = 0.0, a2 = 0.0, a3 = 0.0;
  int i = 0;
  for (; i + 4 <= n; i += 4) {
    a0 += x[i] * 0.0;
    a1 += x[i + 1] * 0.0;
    a2 += x[i + 2] * 0.0;
    a3 += x[i + 3] * 0.0;
  }
  for (; i < n; ++i) a0 += x[i] * 0.0;
  return (a0 + a1) + (a2 + a3) == 0.0;
}

static double* work_for(int (*work)(ul_int*, ul_int*, ul_int*, ul_int*), ul_int** iw) {
  ul_int na, nr, ni, nw;
  work(&na, &nr, &ni, &nw);
  *iw = (ul_int*)malloc(sizeof(ul_int) * (size_t)(ni + 1));
  return (double*)malloc(sizeof(double) * (size_t)(nw + 1));
}

/* Predict z at the next step from up to three previous solutions (newest first). */
static void predict(int nz, int np, const double* zp, double* z) {
  for (int i = 0; i < nz; ++i) {
    if (np >= 3) z[i] = 3.0 * zp[i] - 3.0 * zp[nz + i] + zp[2 * nz + i];
    else if (np == 2) z[i] = 2.0 * zp[i] - zp[nz + i];
    else z[i] = zp[i];
  }
}

static void push(double* hist, int rows, int width, const double* row) {
  memmove(hist + width, hist, sizeof(double) * (size_t)((rows - 1) * width));
  memcpy(hist, row, sizeof(double) * (size_t)width);
}

typedef struct {
  int n, nz;
  const double** arg;     /* {z, ctx, p} */
  double *z, *r, *J;      /* J: the Jacobian, then its LU factors */
  int* piv;
  ul_int *iw_rj, *iw_r;
  double *w_rj, *w_r;
  const double* ascale;
  double rtol, atol;
  int evals, jevals;      /* residual evaluations (= iterations), Jacobian evaluations */
  int reduced;            /* UL_CHORD_REDUCED: v eliminated (Jr, rr, nr = nz - n) */
  int nr;
  double *Jr, *rr;        /* Jr: the reduced matrix, then its LU factors */
} solver_t;

/* z += dz (in r); the largest scaled increments of q, v and of u, mu, w. */
static int increment(solver_t* s, double* err_qv, double* err_rest) {
  double eq = 0.0, er = 0.0;
  for (int i = 0; i < s->nz; ++i) {
    s->z[i] += s->r[i];
    double e = fabs(s->r[i]) / (s->atol * s->ascale[i] + s->rtol * fabs(s->z[i]));
    if (i < 2 * s->n) { if (!(e <= eq)) eq = e; } /* also catches NaN */
    else if (!(e <= er)) er = e;
  }
  *err_qv = eq;
  *err_rest = er;
  return isfinite(eq) && isfinite(er) ? UL_OK : UL_NONFINITE;
}

/* The residual and the Jacobian at z, checked and (unless rowwise) factorized; r holds
 * -residual. */
static int jacobian(solver_t* s, int rowwise) {
  double* res[2] = {s->r, s->J};
  ulk_rj(s->arg, res, s->iw_rj, s->w_rj, 0);
  ++s->evals;
  ++s->jevals;
  for (int i = 0; i < s->nz; ++i) s->r[i] = -s->r[i];
  if (rowwise) {   /* the checks of kernels before 0.3, element by element */
    for (int i = 0; i < s->nz * s->nz; ++i) if (!isfinite(s->J[i])) return UL_NONFINITE;
    for (int i = 0; i < s->nz; ++i) if (!isfinite(s->r[i])) return UL_NONFINITE;
    return UL_OK;
  }
  if (!all_finite(s->J, s->nz * s->nz) || !all_finite(s->r, s->nz)) return UL_NONFINITE;
  return lu_factor(s->nz, s->J, s->piv);
}


/* UL_CHORD_REDUCED: Jr = [J_xq + a J_xv, J_xy'] (x: the rows after kin, y': the columns
 * u, mu, w), column-major nr x nr, from J (left unchanged: J_xv is read again by
 * reduced_apply), then its LU. */
static int reduced_factor(solver_t* s) {
  int n = s->n, nz = s->nz, nr = s->nr;
  double a = s->arg[1][0];
  for (int jc = 0; jc < nr; ++jc) {
    double* dst = s->Jr + (size_t)jc * nr;
    const double* src = s->J + (size_t)(jc < n ? jc : jc + n) * nz + n;
    if (jc < n) {
      const double* srcv = s->J + (size_t)(jc + n) * nz + n;
      for (int ir = 0; ir < nr; ++ir) dst[ir] = src[ir] + a * srcv[ir];
    } else {
      memcpy(dst, src, sizeof(double) * (size_t)nr);
    }
  }
  return lu_factor(nr, s->Jr, s->piv);
}

/* UL_CHORD_REDUCED: dz of J dz = R (R in r, replaced by dz): rr = R_x - J_xv R_kin, the LU
 * solve of Jr, then dv = R_kin + a dq. */
static void reduced_apply(solver_t* s) {
  int n = s->n, nz = s->nz, nr = s->nr;
  double a = s->arg[1][0];
  double* r = s->r;
  memcpy(s->rr, r + n, sizeof(double) * (size_t)nr);
  for (int j = 0; j < n; ++j) {
    double rk = r[j];
    if (rk == 0.0) continue;
    const double* Jv = s->J + (size_t)(j + n) * nz + n;
    for (int ir = 0; ir < nr; ++ir) s->rr[ir] -= Jv[ir] * rk;
  }
  lu_apply(nr, s->Jr, s->piv, s->rr);
  for (int i = 0; i < n; ++i) {
    r[n + i] = r[i] + a * s->rr[i];   /* dv = R_kin + a dq (r[i] still R_kin) */
    r[i] = s->rr[i];
  }
  memcpy(r + 2 * n, s->rr + n, sizeof(double) * (size_t)(nr - n));
}

/* The chord's Jacobian: as jacobian(), factorized whole or (reduced) as Jr. */
static int chord_jacobian(solver_t* s) {
  if (!s->reduced) return jacobian(s, 0);
  double* res[2] = {s->r, s->J};
  ulk_rj(s->arg, res, s->iw_rj, s->w_rj, 0);
  ++s->evals;
  ++s->jevals;
  for (int i = 0; i < s->nz; ++i) s->r[i] = -s->r[i];
  if (!all_finite(s->J, s->nz * s->nz) || !all_finite(s->r, s->nz)) return UL_NONFINITE;
  return reduced_factor(s);
}

/* Full Newton from the z given: the status, the iterations in *iters. */
static int newton_full(solver_t* s, int max_iter, int rowwise, int* iters) {
  int it = 0, converged = 0, status = UL_OK;
  double prev_rest = INFINITY;
  while (!converged) {
    if (it >= max_iter) { status = UL_NEWTON; break; }
    ++it;
    status = jacobian(s, rowwise);
    if (status != UL_OK) break;
    if (rowwise) status = lu_solve_rowwise(s->nz, s->J, s->r);
    else lu_apply(s->nz, s->J, s->piv, s->r);
    if (status != UL_OK) break;
    double err_qv, err_rest;
    status = increment(s, &err_qv, &err_rest);
    if (status != UL_OK) break;
    /* u, mu, w converged, or stalled at their rounding floor once q and v have converged */
    converged = err_qv <= 1.0 && (err_rest <= 1.0 || (it >= 2 && err_rest > STALL * prev_rest));
    prev_rest = err_rest;
  }
  *iters = it;
  return status;
}

/* Chord Newton from the z given, with one Jacobian (at z). 1: converged; 0: given up (the
 * caller redoes the step by full Newton). */
static int newton_chord(solver_t* s, int max_iter, int* iters) {
  int it = 0, converged = 0;
  double prev_qv = INFINITY, prev_rest = INFINITY;
  double* res[1] = {s->r};
  while (!converged) {
    if (it >= max_iter) break;
    ++it;
    if (it == 1) {
      if (chord_jacobian(s) != UL_OK) break;
    } else {
      ulk_r(s->arg, res, s->iw_r, s->w_r, 0);
      ++s->evals;
      for (int i = 0; i < s->nz; ++i) s->r[i] = -s->r[i];
      if (!all_finite(s->r, s->nz)) break;
    }
    if (s->reduced) reduced_apply(s);
    else lu_apply(s->nz, s->J, s->piv, s->r);
    double err_qv, err_rest;
    if (increment(s, &err_qv, &err_rest) != UL_OK) break;
    if (it >= 2 && prev_qv > QV_FLOOR && err_qv > THETA_MAX * prev_qv) break;
    /* the test of newton_full */
    converged = err_qv <= 1.0 && (err_rest <= 1.0 || (it >= 2 && err_rest > STALL * prev_rest));
    prev_qv = err_qv;
    prev_rest = err_rest;
  }
  *iters = it;
  return converged;
}

/* info: [0] steps accepted, [1] status code, [2] margin index, [3] residual evaluations
 * (= Newton iterations), [4] Newton iterations in all, [5] Jacobian evaluations (= LU
 * factorizations), [6] chord steps redone by full Newton. qh, vh: k x n histories, newest
 * first; zp: np previous solutions (np <= 3), newest first; all three are advanced in place.
 * newton: UL_FULL, UL_CHORD, UL_FULL_ROWWISE or UL_CHORD_REDUCED (the caller's promise
 * that A = I). */
int ul_window(int N, int n, int m, int nz, int ng, int k, const double* alpha, double h,
              const double* p, const double* gam, const double* gamdd,
              double* qh, double* vh, double* zp, int np,
              double rtol, double atol, int max_iter, int check_margins, int newton,
              double* zout, double* gout, int* iters, int* info) {
  double* ctx = (double*)malloc(sizeof(double) * (size_t)(2 + 2 * n + 2 * m));
  double* z = (double*)malloc(sizeof(double) * (size_t)nz);
  double* z0 = (double*)malloc(sizeof(double) * (size_t)nz);
  double* r = (double*)malloc(sizeof(double) * (size_t)nz);
  double* J = (double*)malloc(sizeof(double) * (size_t)nz * (size_t)nz);
  int* piv = (int*)malloc(sizeof(int) * (size_t)nz);
  ul_int *iw_rj, *iw_r, *iw_g;
  double* w_rj = work_for(ulk_rj_work, &iw_rj);
  double* w_r = work_for(ulk_r_work, &iw_r);
  double* w_g = work_for(ulk_g_work, &iw_g);
  /* index-3 scaling of the absolute tolerance: q ~ atol, v ~ atol/h, u, mu, w ~ atol/h^2 */
  double* ascale = (double*)malloc(sizeof(double) * (size_t)nz);
  for (int i = 0; i < nz; ++i) ascale[i] = i < n ? 1.0 : i < 2 * n ? 1.0 / h : 1.0 / (h * h);
  const double* arg[3] = {z, ctx, p};
  int reduced = newton == UL_CHORD_REDUCED, nr = nz - n;
  double* Jr = reduced ? (double*)malloc(sizeof(double) * (size_t)nr * (size_t)nr) : NULL;
  double* rr = reduced ? (double*)malloc(sizeof(double) * (size_t)nr) : NULL;
  solver_t s = {n, nz, arg, z, r, J, piv, iw_rj, iw_r, w_rj, w_r, ascale, rtol, atol, 0, 0,
                reduced, nr, Jr, rr};
  if (reduced) newton = UL_CHORD;
  int status = UL_OK, total = 0, step = 0, redone = 0;
  info[2] = -1;
  for (step = 0; step < N && status == UL_OK; ++step) {
    ctx[0] = alpha[0] / h;
    for (int i = 0; i < n; ++i) {
      double sq = 0.0, sv = 0.0;
      for (int j = 1; j <= k; ++j) { sq += alpha[j] * qh[(j - 1) * n + i]; sv += alpha[j] * vh[(j - 1) * n + i]; }
      ctx[1 + i] = -sq / h;
      ctx[1 + n + i] = -sv / h;
    }
    for (int i = 0; i < m; ++i) {
      ctx[1 + 2 * n + i] = gam[step * m + i];
      ctx[1 + 2 * n + m + i] = gamdd[step * m + i];
    }
    ctx[1 + 2 * n + 2 * m] = 1.0 / (h * h);
    predict(nz, np, zp, z);
    int it = 0;
    if (newton == UL_CHORD) {
      memcpy(z0, z, sizeof(double) * (size_t)nz);
      if (!newton_chord(&s, max_iter, &it)) {   /* redo the step by full Newton */
        int it_full = 0;
        ++redone;
        memcpy(z, z0, sizeof(double) * (size_t)nz);
        status = newton_full(&s, max_iter, 0, &it_full);
        it += it_full;
      }
    } else {
      status = newton_full(&s, max_iter, newton == UL_FULL_ROWWISE, &it);
    }
    total += it;
    iters[step] = it;
    memcpy(zout + (size_t)step * nz, z, sizeof(double) * (size_t)nz);
    if (status != UL_OK) break;
    if (check_margins) {
      const double* garg[2] = {z, p};
      double* gres[1] = {gout + (size_t)step * ng};
      ulk_g(garg, gres, iw_g, w_g, 0);
      for (int i = 0; i < ng; ++i) {
        if (!(gout[step * ng + i] > 0.0)) { status = UL_MARGIN; info[2] = i; break; }
      }
      if (status != UL_OK) break;
    }
    push(qh, k, n, z);
    push(vh, k, n, z + n);
    push(zp, 3, nz, z);
    if (np < 3) ++np;
  }
  info[0] = status == UL_OK ? N : step;
  info[1] = status;
  info[3] = s.evals;
  info[4] = total;
  info[5] = s.jevals;
  info[6] = redone;
  free(w_rj); free(iw_rj); free(w_r); free(iw_r); free(w_g); free(iw_g);
  free(ctx); free(ascale); free(z); free(z0); free(r); free(J); free(piv); free(Jr); free(rr);
  return status;
}
