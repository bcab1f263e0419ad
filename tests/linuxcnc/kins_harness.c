/* Runs a LinuxCNC kinematics module's own kinematicsInverse / kinematicsForward outside
 * rtapi_app: the module (a .so of LinuxCNC's module directory, or pdcalkins.so) is loaded with
 * dlopen, its module parameters are set through the rtapi_info_address_<name> symbols (as
 * rtapi_app sets them), its rtapi_app_main is run against the few HAL/RTAPI functions of
 * bench/linuxcnc/hal_stub.c (pins kept by name in a static arena, as HAL's shared memory would hold them), and its pins
 * are then set by name (as `setp` does). Used by tests/python/test_linuxcnc_described.py to
 * compare LinuxCNC's genhexkins with pdcalkins on the same hexapod.
 *
 *   kins_harness MODULE.so JOINTS [param:NAME=VALUE ...] [pin:NAME=VALUE ...] < commands
 *
 * Commands, one a line: "i X Y Z A B C" (world, mm and degrees) prints the joints of
 * kinematicsInverse; "f J0 .. Jn-1" prints the world pose of kinematicsForward, seeded with the
 * last pose given or found. A failing call prints "fail CODE". Numbers are printed with %.17g. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "rtapi.h"
#include "hal.h"
#include "emcpos.h"
#include "kinematics.h"

/* the HAL and RTAPI functions: bench/linuxcnc/hal_stub.c */
void* hal_stub_pin(const char* name);

typedef int (*inverse_fn)(const EmcPose*, double*, const KINEMATICS_INVERSE_FLAGS*, KINEMATICS_FORWARD_FLAGS*);
typedef int (*forward_fn)(const double*, EmcPose*, const KINEMATICS_FORWARD_FLAGS*, KINEMATICS_INVERSE_FLAGS*);

int main(int argc, char** argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s MODULE.so JOINTS [param:NAME=VALUE ...] [pin:NAME=VALUE ...] < commands\n", argv[0]);
    return 2;
  }
  void* h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
  if (!h) {
    fprintf(stderr, "kins_harness: %s\n", dlerror());
    return 2;
  }
  const int nj = atoi(argv[2]);
  for (int i = 3; i < argc; ++i) {
    if (strncmp(argv[i], "param:", 6) != 0) continue;
    char sym[128];
    const char* eq = strchr(argv[i], '=');
    if (!eq) return 2;
    snprintf(sym, sizeof sym, "rtapi_info_address_%.*s", (int)(eq - argv[i] - 6), argv[i] + 6);
    void** addr = (void**)dlsym(h, sym);
    if (!addr) {
      fprintf(stderr, "kins_harness: %s has no parameter %s\n", argv[1], sym);
      return 2;
    }
    *(char**)*addr = strdup(eq + 1);  /* a string parameter: the module's char* variable */
  }
  int (*app_main)(void) = (int (*)(void))dlsym(h, "rtapi_app_main");
  inverse_fn inverse = (inverse_fn)dlsym(h, "kinematicsInverse");
  forward_fn forward = (forward_fn)dlsym(h, "kinematicsForward");
  if (!app_main || !inverse || !forward) {
    fprintf(stderr, "kins_harness: %s is not a kinematics module\n", argv[1]);
    return 2;
  }
  int rc = app_main();
  if (rc != 0) {
    fprintf(stderr, "kins_harness: rtapi_app_main returned %d\n", rc);
    return 3;
  }
  for (int i = 3; i < argc; ++i) {
    if (strncmp(argv[i], "pin:", 4) != 0) continue;
    char name[64];
    const char* eq = strchr(argv[i], '=');
    if (!eq) return 2;
    snprintf(name, sizeof name, "%.*s", (int)(eq - argv[i] - 4), argv[i] + 4);
    hal_float_t* p = (hal_float_t*)hal_stub_pin(name);
    if (!p) {
      fprintf(stderr, "kins_harness: no pin %s\n", name);
      return 2;
    }
    *p = strtod(eq + 1, 0);
  }
  EmcPose pose;
  memset(&pose, 0, sizeof pose);
  char line[1024];
  while (fgets(line, sizeof line, stdin)) {
    double v[16] = {0};
    int n = 0;
    char* s = line + 1;
    char* end;
    for (;;) {
      double x = strtod(s, &end);
      if (end == s || n >= 16) break;
      v[n++] = x;
      s = end;
    }
    KINEMATICS_INVERSE_FLAGS iflags = 0;
    KINEMATICS_FORWARD_FLAGS fflags = 0;
    if (line[0] == 'i') {
      double joints[16];
      pose.tran.x = v[0];
      pose.tran.y = v[1];
      pose.tran.z = v[2];
      pose.a = v[3];
      pose.b = v[4];
      pose.c = v[5];
      rc = inverse(&pose, joints, &iflags, &fflags);
      if (rc != 0) {
        printf("fail %d\n", rc);
        continue;
      }
      for (int k = 0; k < nj; ++k) printf(k ? " %.17g" : "%.17g", joints[k]);
      printf("\n");
    } else if (line[0] == 'f') {
      rc = forward(v, &pose, &fflags, &iflags);
      if (rc != 0) {
        printf("fail %d\n", rc);
        continue;
      }
      printf("%.17g %.17g %.17g %.17g %.17g %.17g\n", pose.tran.x, pose.tran.y, pose.tran.z, pose.a, pose.b, pose.c);
    }
  }
  fflush(stdout);
  return 0;
}
