/* ul_inverse window driver, compiled together with the CasADi-generated functions
 * ulk_rj (step residual and its dense Jacobian) and ulk_g (feasibility margins).
 *
 * One call advances N steps of a BDF(k) discretization of the index-3 servo-constraint DAE
 * (Blajer & Kolodziejczyk 2008, eqs. 5.2-5.3; the residual is documented in symbolic.py),
 * each step solved by Newton's method with the exact Jacobian and LU with partial pivoting.
 * Newton stops when every increment |dz_i| <= atol h^-d_i + rtol |z_i|, d_i the number of
 * differentiations that lie between z_i and the positions (0 for q, 1 for v, 2 for u, mu, w):
 * u reaches q only through h^2 in an index-3 DAE, so its rounding floor is eps/h^2 times the
 * size of the forces; once q and v have converged, u, mu and w are accepted where their
 * steps stop shrinking (that floor), whatever the units of the model.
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

typedef long long int ul_int;
int ulk_rj(const double** arg, double** res, ul_int* iw, double* w, int mem);
int ulk_rj_work(ul_int* sz_arg, ul_int* sz_res, ul_int* sz_iw, ul_int* sz_w);
int ulk_g(const double** arg, double** res, ul_int* iw, double* w, int mem);
int ulk_g_work(ul_int* sz_arg, ul_int* sz_res, ul_int* sz_iw, ul_int* sz_w);

/* Solve J x = b in place (J column-major nz x nz, overwritten by its LU factors). */
static int lu_solve(int nz, double* J, double* b) {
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

/* info: [0] steps accepted, [1] status code, [2] margin index, [3] residual+Jacobian
 * evaluations, [4] Newton iterations in all. qh, vh: k x n histories, newest first; zp: np
 * previous solutions (np <= 3), newest first; all three are advanced in place. */
int ul_window(int N, int n, int m, int nz, int ng, int k, const double* alpha, double h,
              const double* p, const double* gam, const double* gamdd,
              double* qh, double* vh, double* zp, int np,
              double rtol, double atol, int max_iter, int check_margins,
              double* zout, double* gout, int* iters, int* info) {
  double* ctx = (double*)malloc(sizeof(double) * (size_t)(2 + 2 * n + 2 * m));
  double* z = (double*)malloc(sizeof(double) * (size_t)nz);
  double* r = (double*)malloc(sizeof(double) * (size_t)nz);
  double* J = (double*)malloc(sizeof(double) * (size_t)nz * (size_t)nz);
  ul_int *iw_rj, *iw_g;
  double* w_rj = work_for(ulk_rj_work, &iw_rj);
  double* w_g = work_for(ulk_g_work, &iw_g);
  /* index-3 scaling of the absolute tolerance: q ~ atol, v ~ atol/h, u, mu, w ~ atol/h^2 */
  double* ascale = (double*)malloc(sizeof(double) * (size_t)nz);
  for (int i = 0; i < nz; ++i) ascale[i] = i < n ? 1.0 : i < 2 * n ? 1.0 / h : 1.0 / (h * h);
  int status = UL_OK, evals = 0, total = 0, step = 0;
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
    const double* arg[3] = {z, ctx, p};
    double* res[2] = {r, J};
    int it = 0, converged = 0;
    double prev_rest = INFINITY;
    while (!converged) {
      if (it >= max_iter) { status = UL_NEWTON; break; }
      ulk_rj(arg, res, iw_rj, w_rj, 0);
      ++evals;
      ++it;
      for (int i = 0; i < nz; ++i) r[i] = -r[i];
      for (int i = 0; i < nz * nz; ++i) if (!isfinite(J[i])) { status = UL_NONFINITE; break; }
      for (int i = 0; i < nz && status == UL_OK; ++i) if (!isfinite(r[i])) status = UL_NONFINITE;
      if (status != UL_OK) break;
      if (lu_solve(nz, J, r) != UL_OK) { status = UL_SINGULAR; break; }
      double err_qv = 0.0, err_rest = 0.0;
      for (int i = 0; i < nz; ++i) {
        z[i] += r[i];
        double e = fabs(r[i]) / (atol * ascale[i] + rtol * fabs(z[i]));
        if (i < 2 * n) { if (!(e <= err_qv)) err_qv = e; } /* also catches NaN */
        else if (!(e <= err_rest)) err_rest = e;
      }
      if (!isfinite(err_qv) || !isfinite(err_rest)) { status = UL_NONFINITE; break; }
      /* u, mu, w converged, or stalled at their rounding floor once q and v have converged */
      converged = err_qv <= 1.0 && (err_rest <= 1.0 || (it >= 2 && err_rest > STALL * prev_rest));
      prev_rest = err_rest;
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
  info[3] = evals;
  info[4] = total;
  free(w_rj); free(iw_rj); free(w_g); free(iw_g);
  free(ctx); free(ascale); free(z); free(r); free(J);
  return status;
}
