/* What this machine's memory gives one and two threads: an in-place update (each value read
 * and written back, as the in-place streaming step moves its populations) of 1 GiB of f64,
 * best of 5 passes, in GB/s (bytes read plus bytes written). Built and run by
 * scripts/bandwidth.sh. */
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>

int main(void) {
    const size_t n = (size_t)1 << 27;
    double *a = aligned_alloc(64, n * sizeof(double));
    if (!a) return 1;
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; i++) a[i] = (double)i;
    double best = 0.0;
    for (int pass = 0; pass < 5; pass++) {
        double t = omp_get_wtime();
#pragma omp parallel for schedule(static)
        for (size_t i = 0; i < n; i++) a[i] = a[i] * 1.0000001 + 1e-9;
        t = omp_get_wtime() - t;
        double gbs = 2.0 * n * sizeof(double) / t / 1e9;
        if (gbs > best) best = gbs;
    }
    printf("%d %.1f\n", omp_get_max_threads(), best);
    return a[7] < 0.0;
}
