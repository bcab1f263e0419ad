/* A C program on the C API (pdcal_c.h): creation and its messages, inverse and forward on
 * the nominal and a calibrated machine over the workspace, forward(inverse) round trips,
 * the failure codes (never NaN, outputs untouched), and no allocation in the per-call
 * functions: malloc, calloc, realloc and free are replaced by counting wrappers (glibc's
 * __libc_* underneath), which also sees every C++ operator new of the engine.
 *
 *   pdcal_c_test [CALIBRATION.json [GEOMETRIC.json SECOND_STAGE.json]]
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pdcal_c.h"

#include "test_alloc_count.h"

static const double kDeg = 3.14159265358979323846 / 180.0;

/* deterministic poses in the tool workspace (x, y, z mm; alpha, beta rad) */
static unsigned long long lcg = 12345;
static double uniform(double lo, double hi) {
  lcg = lcg * 6364136223846793005ULL + 1442695040888963407ULL;
  return lo + (hi - lo) * (double)(lcg >> 11) / 9007199254740992.0;
}
static void random_tool(double t[5]) {
  t[0] = uniform(-90, 90);
  t[1] = uniform(460, 640);
  t[2] = uniform(510, 650);
  t[3] = uniform(-4.5, 4.5) * kDeg;
  t[4] = uniform(-4.5, 4.5) * kDeg;
}

static double max_pose_diff(const double a[5], const double b[5]) {
  double m = 0;
  for (int k = 0; k < 5; ++k) {
    double d = fabs(a[k] - b[k]) * (k < 3 ? 1.0 : 1000.0); /* rad as mrad */
    if (d > m) m = d;
  }
  return m;
}

static double max_joint_diff(const double a[5], const double b[5]) {
  double m = 0;
  for (int k = 0; k < 5; ++k)
    if (fabs(a[k] - b[k]) > m) m = fabs(a[k] - b[k]);
  return m;
}

/* inverse then forward over n poses; returns the worst round trip; counts allocations */
static double round_trips(const pdcal_machine* m, int n, long* allocs, int* bad) {
  double worst = 0, tool[5], q[5], back[5], gamma, gamma2;
  pdcal_detail d;
  *bad = 0;
  allocations = 0;
  for (int i = 0; i < n; ++i) {
    random_tool(tool);
    counting = 1;
    int s1 = pdcal_inverse(m, tool, q, &gamma, &d);
    int s2 = s1 == PDCAL_OK ? pdcal_forward(m, q, tool, back, &gamma2, &d) : s1;
    counting = 0;
    if (s1 != PDCAL_OK || s2 != PDCAL_OK) {
      ++*bad;
      continue;
    }
    double e = max_pose_diff(tool, back);
    if (e > worst) worst = e;
    if (fabs(gamma - gamma2) > 1e-9) ++*bad;
  }
  *allocs = allocations;
  return worst;
}

/* creation failures name the file */
static void check_creation_failures(void) {
  char msg[512];
  /* creation failures name the file */
  pdcal_machine* m = pdcal_create(NULL, "/nonexistent/cal.json", msg, sizeof msg);
  CHECK(m == NULL, "a missing calibration file must fail");
  CHECK(strstr(msg, "/nonexistent/cal.json") != NULL, "message names the file: %s", msg);
  printf("missing calibration: %s\n", msg);
  m = pdcal_create(PDCAL_SOURCE_DIR "/README.md", NULL, msg, sizeof msg);
  CHECK(m == NULL && strstr(msg, "README.md") != NULL, "a bad mechanism file must fail naming it: %s", msg);
  printf("bad mechanism: %s\n", msg);

}

/* the nominal machine (creation allocates, which shows the counter sees the engine's new): home,
 * round trips without allocation, the limits */
static pdcal_machine* check_nominal(double home_tool[5], double home_q[5]) {
  char msg[512];
  double q[5], gamma = 0, lo[5], hi[5];
  pdcal_detail d;
  int bad;
  long allocs;
  allocations = 0;
  counting = 1;
  pdcal_machine* m = pdcal_create(NULL, NULL, msg, sizeof msg);
  counting = 0;
  CHECK(allocations > 0, "the allocation counter sees pdcal_create's allocations");
  printf("pdcal_create: %ld allocations (counter check)\n", allocations);
  CHECK(m != NULL, "nominal machine: %s", msg);
  if (!m) return NULL;
  printf("%s\n", pdcal_describe(m));
  pdcal_home(m, home_tool, home_q);
  printf("home tool %.6f %.6f %.6f %.6f %.6f, joints %.6f %.6f %.6f %.6f %.6f\n", home_tool[0], home_tool[1],
         home_tool[2], home_tool[3], home_tool[4], home_q[0], home_q[1], home_q[2], home_q[3], home_q[4]);
  /* the reference mechanism's home: X' = (0, 550, 500, 0, 0), tool 80 mm above {O2} */
  CHECK(fabs(home_tool[0]) < 1e-9 && fabs(home_tool[1] - 550) < 1e-9 && fabs(home_tool[2] - 580) < 1e-9,
        "home tool pose");
  CHECK(fabs(home_q[0] - 202.786405) < 1e-6 && fabs(home_q[1] - 459.619408) < 1e-6, "home joints %.9f %.9f",
        home_q[0], home_q[1]);
  CHECK(pdcal_inverse(m, home_tool, q, &gamma, &d) == PDCAL_OK, "inverse of home");
  CHECK(max_joint_diff(q, home_q) < 1e-9, "inverse of home = home joints");
  double worst = round_trips(m, 2000, &allocs, &bad);
  printf("nominal: 2000 poses, forward(inverse) worst %.3g (mm, mrad), %ld allocations, %d failures\n", worst,
         allocs, bad);
  CHECK(bad == 0 && worst < 1e-9, "nominal round trips");
  CHECK(allocs == 0, "the per-call functions allocate nothing (%ld allocations)", allocs);
  pdcal_actuator_limits(m, lo, hi);
  CHECK(lo[0] == 0 && hi[0] == 460 && lo[1] == 280 && hi[4] == 300, "actuator limits");

  return m;
}

/* failures: codes and texts, outputs untouched, no allocation */
static void check_failures(pdcal_machine* m, const double home_tool[5], const double home_q[5]) {
  char msg[512];
  double tool[5], q[5], q0[5], gamma = 0;
  pdcal_detail d;
  for (int k = 0; k < 5; ++k) q0[k] = q[k] = -12345.0;
  double far[5] = {0, 550, 2000, 0, 0};
  counting = 1;
  allocations = 0;
  int st = pdcal_inverse(m, far, q, &gamma, &d);
  counting = 0;
  CHECK(st == PDCAL_UNREACHABLE || st == PDCAL_NOT_CONVERGED, "far pose: status %d (%s)", st,
        pdcal_status_text(st));
  CHECK(max_joint_diff(q, q0) == 0, "outputs untouched on failure");
  CHECK(allocations == 0, "failure path allocates nothing");
  printf("z = 2000: %s: %s\n", pdcal_status_text(st), pdcal_format_detail(m, &d, msg, sizeof msg));
  /* within reach but beyond a stroke: g1 at x = 200 */
  double wide[5] = {260, 550, 580, 0, 0};
  st = pdcal_inverse(m, wide, q, &gamma, &d);
  CHECK(st == PDCAL_ACTUATOR_LIMIT && d.actuator >= 1, "x = 260: status %d (%s)", st, pdcal_status_text(st));
  CHECK(max_joint_diff(q, q0) == 0, "outputs untouched on an actuator limit");
  printf("x = 260: %s: %s\n", pdcal_status_text(st), pdcal_format_detail(m, &d, msg, sizeof msg));
  CHECK(strstr(msg, "outside its stroke") != NULL, "limit message: %s", msg);
  double nan_pose[5] = {0, 550, NAN, 0, 0};
  CHECK(pdcal_inverse(m, nan_pose, q, &gamma, &d) == PDCAL_INVALID_INPUT, "NaN input");
  CHECK(pdcal_inverse(NULL, home_tool, q, &gamma, &d) == PDCAL_NULL_ARGUMENT, "NULL handle");
  CHECK(pdcal_forward(m, NULL, NULL, tool, &gamma, &d) == PDCAL_NULL_ARGUMENT, "NULL joints");
  double open_q[5] = {200, 460, 460, 1000, 237};
  st = pdcal_forward(m, open_q, NULL, tool, &gamma, &d);
  CHECK(st == PDCAL_SUBLOOP_OPEN && d.limb == 2, "sub-loop cannot close: status %d limb %d", st, d.limb);
  printf("g4 = 1000: %s\n", pdcal_format_detail(m, &d, msg, sizeof msg));
  for (int c = 0; c <= 9; ++c) CHECK(pdcal_status_text(c) && *pdcal_status_text(c), "status text %d", c);
  CHECK(strcmp(pdcal_status_text(PDCAL_ACTUATOR_LIMIT), "actuator limit") == 0, "text of actuator limit");
  /* forward without a seed starts at home */
  CHECK(pdcal_forward(m, home_q, NULL, tool, &gamma, &d) == PDCAL_OK && max_pose_diff(tool, home_tool) < 1e-9,
        "forward of the home joints");
}

/* a calibrated machine: other commands at home, round trips, no allocation */
static void check_calibrated(const char* path, const double home_tool[5], const double home_q[5]) {
  char msg[512];
  int bad;
  long allocs;
  double worst;
  pdcal_machine* c = pdcal_create(NULL, path, msg, sizeof msg);
  CHECK(c != NULL, "calibration %s: %s", path, msg);
  if (c) {
    printf("%s\n", pdcal_describe(c));
    double cq[5], ch[5];
    pdcal_home(c, ch, cq);
    CHECK(max_pose_diff(ch, home_tool) < 1e-9, "the home tool pose is the nominal one");
    double dq = max_joint_diff(cq, home_q);
    printf("calibrated home joints differ from the nominal ones by up to %.4f mm\n", dq);
    CHECK(dq > 0.01 && dq < 2, "the calibration changes the commands (%.4f mm)", dq);
    lcg = 12345;
    worst = round_trips(c, 2000, &allocs, &bad);
    printf("calibrated: 2000 poses, forward(inverse) worst %.3g (mm, mrad), %ld allocations, %d failures\n",
           worst, allocs, bad);
    CHECK(bad == 0 && worst < 1e-9, "calibrated round trips");
    CHECK(allocs == 0, "the per-call functions allocate nothing (%ld allocations)", allocs);
    pdcal_destroy(c);
  }
}

/* a calibration with a second stage (version 2) against the same campaign's geometric one:
 * other commands, round trips, no allocation, the tables left out with PDCAL_NO_TABLES */
static void check_second_stage(const char* geometric, const char* staged) {
  char msg[512];
  int bad;
  long allocs;
  pdcal_machine* g = pdcal_create(NULL, geometric, msg, sizeof msg);
  CHECK(g != NULL, "calibration %s: %s", geometric, msg);
  pdcal_machine* s = pdcal_create(NULL, staged, msg, sizeof msg);
  CHECK(s != NULL, "calibration %s: %s", staged, msg);
  pdcal_machine* n = pdcal_create_ex(NULL, staged, PDCAL_NO_TABLES, msg, sizeof msg);
  CHECK(n != NULL, "calibration %s (PDCAL_NO_TABLES): %s", staged, msg);
  if (!g || !s || !n) return;
  printf("%s\n", pdcal_describe(s));
  CHECK(strstr(pdcal_describe(s), "second stage") != NULL, "the description names the second stage");
  lcg = 777;
  double worst_change = 0, worst_tables = 0;
  for (int i = 0; i < 200; ++i) {
    double tool[5], qg[5], qs[5], qn[5], gamma;
    random_tool(tool);
    if (pdcal_inverse(g, tool, qg, &gamma, NULL) != PDCAL_OK || pdcal_inverse(s, tool, qs, &gamma, NULL) != PDCAL_OK ||
        pdcal_inverse(n, tool, qn, &gamma, NULL) != PDCAL_OK) {
      CHECK(0, "inverse failed at pose %d", i);
      continue;
    }
    double d = max_joint_diff(qg, qs), t = max_joint_diff(qs, qn);
    if (d > worst_change) worst_change = d;
    if (t > worst_tables) worst_tables = t;
  }
  printf("second stage: commands differ from the geometric calibration's by up to %.4f mm (the tables' share %.4f mm)\n",
         worst_change, worst_tables);
  CHECK(worst_change > 1e-3 && worst_change < 2, "the second stage changes the commands (%.4f mm)", worst_change);
  lcg = 12345;
  double worst = round_trips(s, 1000, &allocs, &bad);
  printf("second stage: 1000 poses, forward(inverse) worst %.3g (mm, mrad), %ld allocations, %d failures\n", worst,
         allocs, bad);
  CHECK(bad == 0 && worst < 1e-8, "round trips with the second stage");
  CHECK(allocs == 0, "the per-call functions allocate nothing with a second stage (%ld allocations)", allocs);
  lcg = 12345;
  worst = round_trips(n, 200, &allocs, &bad);
  CHECK(bad == 0 && worst < 1e-8, "round trips with the second stage, tables left out");
  pdcal_destroy(g);
  pdcal_destroy(s);
  pdcal_destroy(n);
}

int main(int argc, char** argv) {
  double home_tool[5], home_q[5];
  check_creation_failures();
  pdcal_machine* m = check_nominal(home_tool, home_q);
  if (!m) return 1;
  check_failures(m, home_tool, home_q);
  pdcal_destroy(m);
  if (argc > 1) check_calibrated(argv[1], home_tool, home_q);
  if (argc > 3) check_second_stage(argv[2], argv[3]);
  if (failures) {
    fprintf(stderr, "%d checks failed\n", failures);
    return 1;
  }
  printf("all checks passed\n");
  return 0;
}
