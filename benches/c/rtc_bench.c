/*
 * rtc_bench: the minimal C reference for specula's Embree backend (see benches/ffi.rs).
 *
 * Reads one file written by specula::bench::write_rtc_input (a triangle mesh and a ray set),
 * builds an Embree scene the way specula does (default device, RTC_SCENE_FLAG_NONE,
 * RTC_BUILD_QUALITY_MEDIUM, one triangle geometry) and traces every ray with rtcIntersect1
 * (closest hit, incoherent context, as specula's single-ray path) or with rtcOccluded1 (-o),
 * on T threads that take chunks of 4096 consecutive rays from a shared counter, storing one
 * hit record per ray.
 *
 * Protocol (so that the caller can interleave its own passes with ours): after loading,
 * building and one untimed warm-up pass it prints "ready <rays>"; then for every line read
 * from stdin it traces all rays once and prints "<wall seconds> <process CPU seconds> <hits>";
 * it exits at end of input.
 *
 * usage: rtc_bench FILE THREADS [-o]
 */
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#ifdef RTC_BENCH_EMBREE4
#include <embree4/rtcore.h>
#else
#include <embree3/rtcore.h>
#endif

#define CHUNK 4096

typedef struct {
  float ox, oy, oz, tnear, dx, dy, dz, tfar;
} Ray;

typedef struct {
  float t, u, v;
  unsigned geom, prim;
} Hit;

static RTCScene scene;
static const Ray *rays;
static Hit *hits;
static unsigned char *occluded;
static size_t nrays;
static int occlusion;
static atomic_size_t next_chunk;
static atomic_size_t hit_count;

static void die(const char *msg) {
  fprintf(stderr, "rtc_bench: %s\n", msg);
  exit(1);
}

static void *read_all(const char *path, size_t *size) {
  FILE *f = fopen(path, "rb");
  if (!f) die("cannot open the input file");
  fseek(f, 0, SEEK_END);
  long n = ftell(f);
  fseek(f, 0, SEEK_SET);
  void *buf = malloc((size_t)n);
  if (!buf || fread(buf, 1, (size_t)n, f) != (size_t)n) die("cannot read the input file");
  fclose(f);
  *size = (size_t)n;
  return buf;
}

static void trace_range(size_t begin, size_t end, size_t *count) {
  for (size_t i = begin; i < end; i++) {
    const Ray *r = &rays[i];
    if (occlusion) {
      struct RTCRay ray;
      ray.org_x = r->ox; ray.org_y = r->oy; ray.org_z = r->oz; ray.tnear = r->tnear;
      ray.dir_x = r->dx; ray.dir_y = r->dy; ray.dir_z = r->dz; ray.time = 0.0f;
      ray.tfar = r->tfar; ray.mask = 0xFFFFFFFFu; ray.id = 0; ray.flags = 0;
#ifdef RTC_BENCH_EMBREE4
      rtcOccluded1(scene, &ray, NULL);
#else
      struct RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      rtcOccluded1(scene, &ctx, &ray);
#endif
      unsigned char o = ray.tfar == -INFINITY;
      occluded[i] = o;
      *count += o;
    } else {
      struct RTCRayHit rh;
      rh.ray.org_x = r->ox; rh.ray.org_y = r->oy; rh.ray.org_z = r->oz; rh.ray.tnear = r->tnear;
      rh.ray.dir_x = r->dx; rh.ray.dir_y = r->dy; rh.ray.dir_z = r->dz; rh.ray.time = 0.0f;
      rh.ray.tfar = r->tfar; rh.ray.mask = 0xFFFFFFFFu; rh.ray.id = 0; rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
#ifdef RTC_BENCH_EMBREE4
      rtcIntersect1(scene, &rh, NULL);
#else
      struct RTCIntersectContext ctx;
      rtcInitIntersectContext(&ctx);
      rtcIntersect1(scene, &ctx, &rh);
#endif
      Hit *h = &hits[i];
      h->t = rh.ray.tfar; h->u = rh.hit.u; h->v = rh.hit.v;
      h->geom = rh.hit.geomID; h->prim = rh.hit.primID;
      *count += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    }
  }
}

static void *worker(void *arg) {
  (void)arg;
  size_t count = 0;
  for (;;) {
    size_t c = atomic_fetch_add(&next_chunk, 1);
    size_t begin = c * CHUNK;
    if (begin >= nrays) break;
    size_t end = begin + CHUNK < nrays ? begin + CHUNK : nrays;
    trace_range(begin, end, &count);
  }
  atomic_fetch_add(&hit_count, count);
  return NULL;
}

static double clock_seconds(clockid_t clock) {
  struct timespec ts;
  clock_gettime(clock, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* One pass over all rays on `threads` threads (the calling thread is one of them). */
static double pass(int threads, size_t *count, double *cpu) {
  pthread_t tid[256];
  atomic_store(&next_chunk, 0);
  atomic_store(&hit_count, 0);
  double c0 = clock_seconds(CLOCK_PROCESS_CPUTIME_ID);
  double t0 = clock_seconds(CLOCK_MONOTONIC);
  for (int i = 1; i < threads; i++) pthread_create(&tid[i], NULL, worker, NULL);
  worker(NULL);
  for (int i = 1; i < threads; i++) pthread_join(tid[i], NULL);
  double t = clock_seconds(CLOCK_MONOTONIC) - t0;
  *cpu = clock_seconds(CLOCK_PROCESS_CPUTIME_ID) - c0;
  *count = atomic_load(&hit_count);
  return t;
}

int main(int argc, char **argv) {
  if (argc < 3) die("usage: rtc_bench FILE THREADS [-o]");
  int threads = atoi(argv[2]);
  if (threads < 1 || threads > 256) die("THREADS must be in 1..256");
  occlusion = argc > 3 && strcmp(argv[3], "-o") == 0;

  size_t size;
  unsigned char *buf = read_all(argv[1], &size);
  uint32_t hdr[4];
  if (size < 24 || memcmp(buf, "SPECRAYS", 8) != 0) die("not a SPECRAYS file");
  memcpy(hdr, buf + 8, 16);
  if (hdr[0] != 1) die("unknown SPECRAYS version");
  size_t nv = hdr[1], nt = hdr[2];
  nrays = hdr[3];
  if (size != 24 + 12 * nv + 12 * nt + 32 * nrays) die("truncated SPECRAYS file");
  const float *verts = (const float *)(buf + 24);
  const uint32_t *tris = (const uint32_t *)(buf + 24 + 12 * nv);
  rays = (const Ray *)(buf + 24 + 12 * nv + 12 * nt);

  RTCDevice device = rtcNewDevice(NULL);
  if (!device) die("cannot create an Embree device");
  scene = rtcNewScene(device);
  rtcSetSceneFlags(scene, RTC_SCENE_FLAG_NONE);
  rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_MEDIUM);
  RTCGeometry geom = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  float *vb = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                      3 * sizeof(float), nv);
  uint32_t *ib = rtcSetNewGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                         3 * sizeof(uint32_t), nt);
  if (!vb || !ib) die("cannot allocate geometry buffers");
  memcpy(vb, verts, 12 * nv);
  memcpy(ib, tris, 12 * nt);
  rtcCommitGeometry(geom);
  rtcAttachGeometryByID(scene, geom, 0);
  rtcReleaseGeometry(geom);
  rtcCommitScene(scene);
  if (rtcGetDeviceError(device) != RTC_ERROR_NONE) die("Embree reported an error");

  hits = malloc(sizeof(Hit) * (nrays ? nrays : 1));
  occluded = malloc(nrays ? nrays : 1);
  if (!hits || !occluded) die("out of memory");

  size_t count;
  double cpu;
  pass(threads, &count, &cpu); /* warm-up */
  printf("ready %zu\n", nrays);
  fflush(stdout);
  char line[64];
  while (fgets(line, sizeof line, stdin)) {
    double t = pass(threads, &count, &cpu);
    printf("%.9f %.9f %zu\n", t, cpu, count);
    fflush(stdout);
  }
  rtcReleaseScene(scene);
  rtcReleaseDevice(device);
  free(hits);
  free(occluded);
  free(buf);
  return 0;
}
