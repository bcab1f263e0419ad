/* A C program on the C API's described handle (pdcal_c.h, pdcal_described_*): the nominal and a
 * calibrated hexapod and the UR5, the handle's sizes, inverse and forward round trips over a
 * path, the calibrated readings against the nominal ones (they differ by the errors' size), a
 * calibration of another description refused (the message names both), the failure codes
 * (outputs untouched), and no allocation in the per-call functions (malloc, calloc, realloc and
 * free replaced by counting wrappers, as test_pdcal_c.c does).
 *
 *   pdcal_c_described_test HEXAPOD.urdf UR5.urdf HEXAPOD_CALIBRATION.json
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "pdcal_c.h"

#include "test_alloc_count.h"

static double max_diff(const double* a, const double* b, int n) {
  double m = 0;
  for (int k = 0; k < n; ++k)
    if (fabs(a[k] - b[k]) > m) m = fabs(a[k] - b[k]);
  return m;
}

/* A path from home: 100 steps of 0.4 mm in x, -0.3 mm in the second coordinate and 0.1 mrad in
 * the fourth; forward(inverse) on each. Returns the worst difference; counts allocations. */
static double round_trips(pdcal_described* m, long* allocs, int* bad) {
  double x[PDCAL_DESCRIBED_MAX], a[PDCAL_DESCRIBED_MAX], back[PDCAL_DESCRIBED_MAX], worst = 0;
  const int nc = pdcal_described_num_commanded(m);
  pdcal_described_home(m, x, NULL);
  *bad = 0;
  allocations = 0;
  counting = 1;
  for (int i = 0; i < 100; ++i) {
    pdcal_detail d;
    x[0] += 0.4;
    if (nc > 1) x[1] -= 0.3;
    if (nc > 3) x[3] += 1e-4;
    if (pdcal_described_inverse(m, x, a, &d) != PDCAL_OK || pdcal_described_forward(m, a, back, &d) != PDCAL_OK) {
      ++*bad;
      continue;
    }
    double e = max_diff(x, back, nc);
    if (e > worst) worst = e;
  }
  counting = 0;
  *allocs = allocations;
  return worst;
}

static pdcal_described* check_nominal(const char* urdf, int n_act, int n_cmd) {
  char msg[512];
  pdcal_described* m = pdcal_described_create(urdf, NULL, NULL, msg, sizeof msg);
  CHECK(m != NULL, "nominal %s: %s", urdf, msg);
  if (!m) return NULL;
  CHECK(pdcal_described_num_actuators(m) == n_act, "%s: %d actuators", urdf, pdcal_described_num_actuators(m));
  CHECK(pdcal_described_num_commanded(m) == n_cmd, "%s: %d commanded", urdf, pdcal_described_num_commanded(m));
  CHECK(pdcal_described_commanded(m, 0) == 0 && pdcal_described_commanded(m, n_cmd) == -1, "commanded indices");
  long allocs = 0;
  int bad = 0;
  double worst = round_trips(m, &allocs, &bad);
  printf("%s: %d actuators (%s first), %d commanded; 100 steps, forward(inverse) worst %.3g, %ld allocations\n",
         pdcal_described_describe(m), n_act, pdcal_described_actuator_name(m, 0), n_cmd, worst, allocs);
  CHECK(bad == 0 && worst < 1e-9, "%s: round trips (%d failed, worst %.3g)", urdf, bad, worst);
  CHECK(allocs == 0, "%s: the per-call functions allocate nothing (%ld)", urdf, allocs);
  return m;
}

static void check_failures(pdcal_described* m) {
  double x[PDCAL_DESCRIBED_MAX], a[PDCAL_DESCRIBED_MAX], keep[PDCAL_DESCRIBED_MAX], lo[PDCAL_DESCRIBED_MAX],
      hi[PDCAL_DESCRIBED_MAX];
  char text[200];
  pdcal_detail d;
  const int na = pdcal_described_num_actuators(m);
  for (int k = 0; k < na; ++k) a[k] = keep[k] = 42.0;
  pdcal_described_home(m, x, NULL);
  x[0] = NAN;
  CHECK(pdcal_described_inverse(m, x, a, &d) == PDCAL_INVALID_INPUT, "NaN input");
  x[0] = 0;
  x[2] += 300;
  int st = pdcal_described_inverse(m, x, a, &d);
  pdcal_described_format_detail(m, &d, text, sizeof text);
  printf("300 mm above home: %s\n", text);
  pdcal_described_actuator_limits(m, lo, hi);
  CHECK(st == PDCAL_ACTUATOR_LIMIT && d.actuator >= 1 && d.value > hi[d.actuator - 1], "the leg limits: %s", text);
  CHECK(strstr(text, "leg") != NULL && strstr(text, "mm") != NULL, "the message names the joint: %s", text);
  CHECK(max_diff(a, keep, na) == 0, "outputs untouched on failure");
  CHECK(pdcal_described_inverse(NULL, x, a, &d) == PDCAL_NULL_ARGUMENT, "NULL handle");
  CHECK(pdcal_described_forward(m, NULL, x, &d) == PDCAL_NULL_ARGUMENT, "NULL input");
}

/* 5 m from the UR5's home: out of reach */
static void check_out_of_reach(pdcal_described* ur5) {
  double x[6], a[6] = {42, 42, 42, 42, 42, 42}, keep[6] = {42, 42, 42, 42, 42, 42};
  char text[200];
  pdcal_detail d;
  pdcal_described_home(ur5, x, NULL);
  x[0] += 5000;
  CHECK(pdcal_described_inverse(ur5, x, a, &d) == PDCAL_NOT_CONVERGED, "out of reach: %d", d.status);
  pdcal_described_format_detail(ur5, &d, text, sizeof text);
  printf("the UR5 5 m away: %s\n", text);
  CHECK(strstr(text, "did not converge") != NULL, "%s", text);
  CHECK(max_diff(a, keep, 6) == 0, "outputs untouched when out of reach");
}

static void check_calibrated(pdcal_described* nominal, const char* urdf, const char* ur5, const char* cal) {
  char msg[1024];
  pdcal_described* m = pdcal_described_create(urdf, NULL, cal, msg, sizeof msg);
  CHECK(m != NULL, "calibrated: %s", msg);
  if (!m) return;
  long allocs = 0;
  int bad = 0;
  double worst = round_trips(m, &allocs, &bad);
  printf("%s: forward(inverse) worst %.3g, %ld allocations\n", pdcal_described_describe(m), worst, allocs);
  CHECK(bad == 0 && worst < 1e-9 && allocs == 0, "calibrated round trips");
  CHECK(strstr(pdcal_described_describe(m), "42 of 174") != NULL, "describe: %s", pdcal_described_describe(m));
  /* the calibrated readings move the nominal machine's tool by about the errors' size */
  double x[6], a[6], xn[6];
  pdcal_described_home(m, x, NULL);
  x[2] += 20;
  CHECK(pdcal_described_inverse(m, x, a, NULL) == PDCAL_OK && pdcal_described_forward(nominal, a, xn, NULL) == PDCAL_OK,
        "calibrated inverse, nominal forward");
  double d = max_diff(x, xn, 3);
  printf("the calibrated readings on the nominal machine: %.4f mm off\n", d);
  CHECK(d > 0.01 && d < 2, "calibrated and nominal differ by the errors (%.4f mm)", d);
  pdcal_described_destroy(m);
  /* a calibration of the hexapod on the UR5 */
  m = pdcal_described_create(ur5, NULL, cal, msg, sizeof msg);
  CHECK(m == NULL, "a calibration of another description is refused");
  CHECK(strstr(msg, "hexapod") && strstr(msg, "ur5") && strstr(msg, cal), "the message names both: %s", msg);
  printf("refused: %.160s...\n", msg);
  m = pdcal_described_create("/nonexistent.urdf", NULL, NULL, msg, sizeof msg);
  CHECK(m == NULL && strstr(msg, "/nonexistent.urdf"), "a missing URDF: %s", msg);
}

int main(int argc, char** argv) {
  if (argc != 4) {
    fprintf(stderr, "usage: %s HEXAPOD.urdf UR5.urdf HEXAPOD_CALIBRATION.json\n", argv[0]);
    return 2;
  }
  pdcal_described* hexapod = check_nominal(argv[1], 6, 6);
  pdcal_described* ur5 = check_nominal(argv[2], 6, 6);
  if (!hexapod || !ur5) return 1;
  check_failures(hexapod);
  check_out_of_reach(ur5);
  check_calibrated(hexapod, argv[1], argv[2], argv[3]);
  pdcal_described_destroy(hexapod);
  pdcal_described_destroy(ur5);
  if (failures) {
    fprintf(stderr, "%d checks failed\n", failures);
    return 1;
  }
  printf("all checks passed\n");
  return 0;
}
