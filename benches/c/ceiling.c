/*
 * ceiling: the machine's own 1 -> N thread scaling, for scripts/render-bench.sh.
 *
 * Each of T threads runs the same fixed arithmetic (8 independent multiply-add chains in
 * registers: no memory traffic, no sharing, nothing to wait for), so on a machine whose cores
 * are really free the wall time does not depend on T, and T x (time on 1 thread) / (time on T
 * threads) is T. Where a virtual machine's cores are shared with other work on the host (or
 * slowed together), it falls short: that shortfall bounds what any renderer can scale in the
 * same minutes.
 *
 * usage: ceiling THREADS [ITERATIONS]   prints the wall time in seconds
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static long iterations = 40000000;

static double now(void) {
  struct timespec t;
  clock_gettime(CLOCK_MONOTONIC, &t);
  return t.tv_sec + t.tv_nsec * 1e-9;
}

static void *work(void *out) {
  double a[8];
  for (int i = 0; i < 8; i++) a[i] = 0.1 * i;
  for (long n = 0; n < iterations; n++)
    for (int i = 0; i < 8; i++) a[i] = a[i] * 0.999999 + 1e-7;
  double s = 0;
  for (int i = 0; i < 8; i++) s += a[i];
  *(double *)out = s; /* keeps the loop */
  return NULL;
}

int main(int argc, char **argv) {
  int threads = argc > 1 ? atoi(argv[1]) : 1;
  if (argc > 2) iterations = atol(argv[2]);
  if (threads < 1 || threads > 256 || iterations < 1) {
    fprintf(stderr, "usage: ceiling THREADS [ITERATIONS]\n");
    return 2;
  }
  pthread_t th[256];
  double out[256];
  double t0 = now();
  for (int i = 0; i < threads; i++)
    if (pthread_create(&th[i], NULL, work, &out[i]) != 0) {
      fprintf(stderr, "ceiling: pthread_create failed\n");
      return 1;
    }
  for (int i = 0; i < threads; i++) pthread_join(th[i], NULL);
  printf("%.6f\n", now() - t0);
  return out[0] == 12345.0; /* never: uses the results */
}
