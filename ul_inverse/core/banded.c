/* ul_inverse: the symmetric positive definite banded solve of the sampled-motion fit
 * (sampled.py, _smoothing_correction), A x = b with A in upper band storage:
 *
 *     ab[j * (kd + 1) + kd + i - j] = A[i][j],   max(0, j - kd) <= i <= j,
 *
 * (LAPACK's 'U' band layout, column by column). Cholesky A = U^T U as LAPACK's unblocked
 * dpbtf2 (which dpbtrf runs for kd below its block size, as here: kd = 9), column j:
 *     U[j][j] = sqrt(A[j][j]),  U[j][k] = A[j][k] / U[j][j]  (j < k <= j + kd),
 *     A[p][k] -= U[j][p] U[j][k]  (j < p <= k <= j + kd),
 * then U^T y = b and U x = y (dpbtrs). Returns 0, or j + 1 where A[j][j] is not positive
 * (A not positive definite; the caller then solves another way); -1 for kd >= 64. */
#include <math.h>

int ul_pb_solve(int n, int kd, double* ab, double* b) {
  const int ld = kd + 1;
  if (kd >= 64) return -1;
  for (int j = 0; j < n; ++j) {
    double* cj = ab + (long)j * ld;            /* cj[kd] = A[j][j] */
    double ajj = cj[kd];
    if (!(ajj > 0.0)) return j + 1;
    ajj = sqrt(ajj);
    cj[kd] = ajj;
    int kn = n - 1 - j < kd ? n - 1 - j : kd;
    double inv = 1.0 / ajj;
    double urow[64];                          /* U[j][j+k], k = 1..kn (kd < 64) */
    for (int k = 1; k <= kn; ++k) {           /* stored in column j + k */
      double* ck = ab + (long)(j + k) * ld;
      ck[kd - k] *= inv;
      urow[k] = ck[kd - k];
    }
    for (int k = 1; k <= kn; ++k) {           /* A[j+p][j+k] -= U[j][j+p] U[j][j+k], p <= k */
      double ujk = urow[k];
      if (ujk == 0.0) continue;
      double* ck = ab + (long)(j + k) * ld + kd - k;
      for (int p = 1; p <= k; ++p) ck[p] -= urow[p] * ujk;
    }
  }
  for (int j = 0; j < n; ++j) {                /* U^T y = b */
    const double* cj = ab + (long)j * ld;
    double acc = b[j];
    int i0 = j - kd > 0 ? j - kd : 0;
    for (int i = i0; i < j; ++i) acc -= cj[kd + i - j] * b[i];
    b[j] = acc / cj[kd];
  }
  for (int j = n - 1; j >= 0; --j) {           /* U x = y */
    const double* cj = ab + (long)j * ld;
    double xj = b[j] / cj[kd];
    b[j] = xj;
    int i0 = j - kd > 0 ? j - kd : 0;
    for (int i = i0; i < j; ++i) b[i] -= cj[kd + i - j] * xj;
  }
  return 0;
}
