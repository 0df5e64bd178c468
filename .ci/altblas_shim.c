/* A stand-in for casadi's bundled BLAS (libcasadi-tp-openblas.so.0, a fixed Core2 build of
 * OpenBLAS): a library of that soname that loads another BLAS (Debian's OpenBLAS with its own
 * CPU-specific kernels, or the reference BLAS) for IPOPT and MUMPS. Preloaded by .ci/altfp, it is
 * found by soname before casadi's copy, and casadi's plugins (dlopened with RTLD_DEEPBIND) bind
 * their BLAS symbols to it. It adds dgemmt_, a BLAS extension MUMPS calls that Debian's BLAS
 * builds lack: C := alpha op(A) op(B) + beta C on one triangle of C, via dgemm_. */
#include <stdlib.h>
#include <string.h>

extern void dgemm_(const char *ta, const char *tb, const int *m, const int *n, const int *k,
                   const double *alpha, const double *a, const int *lda, const double *b,
                   const int *ldb, const double *beta, double *c, const int *ldc);

void dgemmt_(const char *uplo, const char *ta, const char *tb, const int *n, const int *k,
             const double *alpha, const double *a, const int *lda, const double *b,
             const int *ldb, const double *beta, double *c, const int *ldc) {
    const int nn = *n;
    if (nn <= 0) return;
    double *t = malloc(sizeof(double) * (size_t)nn * (size_t)nn);
    if (!t) abort();
    for (int j = 0; j < nn; j++)
        memcpy(t + (size_t)j * nn, c + (size_t)j * *ldc, sizeof(double) * (size_t)nn);
    dgemm_(ta, tb, n, n, k, alpha, a, lda, b, ldb, beta, t, n);
    const int upper = (*uplo == 'U' || *uplo == 'u');
    for (int j = 0; j < nn; j++)
        for (int i = upper ? 0 : j; i < (upper ? j + 1 : nn); i++)
            c[i + (size_t)j * *ldc] = t[i + (size_t)j * nn];
    free(t);
}

/* Which library this is, for the checks of .ci/altfp and bench/numerics_spread.py. */
const char *skiacl_altblas_shim(void) { return "skiacl altblas shim"; }
