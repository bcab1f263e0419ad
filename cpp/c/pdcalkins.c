/* pdcalkins: a LinuxCNC 2.9 kinematics module for the calibrated PUU-2PR(RPRR)S machine, or
 * for any described mechanism (URDF + closures YAML, docs/mechanisms.md) of up to 9 actuators.
 *
 *   loadrt pdcalkins calibration=/abs/path/cal.json [mechanism=/abs/path/mech.json]
 *   loadrt pdcalkins urdf=/abs/path/m.urdf [closures=/abs/path/m.yaml] [calibration=/abs/cal.json]
 *
 * A description (urdf=): world coordinates are its commanded coordinates, x y z alpha beta
 * gamma mapped to X Y Z A B C (mm, degrees; R = Rx(A) Ry(B) Rz(C)), the tool pose in the
 * description's base frame; the others are left 0. Joints 0..n-1: its actuators in name_mot's
 * order (mm, or degrees for a revolute joint). The calibration is a described one, made for that
 * description (refused otherwise); inverse and forward are the pdcal_described_* calls, each
 * seeded with its previous solution (motion calls them from its one servo thread).
 *
 * World coordinates X Y Z A B: the tool pose in the calibration's base frame (mm; A = alpha,
 * B = beta in degrees). Joints 0..4: the actuators g1..g5 (mm).
 *  - kinematicsInverse: the calibrated compensation (exact tool-pose inverse kinematics of the
 *    identified machine, strokes checked) through the pdcal C API.
 *  - kinematicsForward: the identified machine's forward kinematics, seeded with the pose
 *    motion passes in (its last solution, or the home pose).
 * Failures (unreachable pose, actuator limit, no convergence) return -1 to motion, which
 * reports the move as failing kinematicsInverse; the joints are left untouched, never NaN.
 * The calibration is read once, in rtapi_app_main: a bad file refuses the load with a
 * message in the log. Without a calibration the module drives the nominal machine.
 *
 * HAL pins: pdcalkins.last-status (s32: the pdcal_status of the last call), pdcalkins.
 * inverse-failures and forward-failures (u32 counters), pdcalkins.last-iterations (u32),
 * pdcalkins.gamma-deg (float: the tool's parasitic rotation of the last inverse).
 */
#include "rtapi.h"
#include "rtapi_app.h"
#include "rtapi_math.h"
#include "hal.h"
#include "kinematics.h"

#include "pdcal_c.h"

MODULE_LICENSE("GPL");
MODULE_AUTHOR("pdcal");
MODULE_DESCRIPTION("Calibrated kinematics of the PUU-2PR(RPRR)S parallel mechanism (pdcal)");

static char* calibration = "";
RTAPI_MP_STRING(calibration, "pdcal-calibration JSON file (absolute path); empty: the nominal machine");
static char* mechanism = "";
RTAPI_MP_STRING(mechanism, "pdcal-mechanism JSON file (absolute path); empty: the calibration's own");
static int tables = 1;
RTAPI_MP_INT(tables, "1: apply the calibration's actuator error tables (second stage); 0: LinuxCNC's joint compensation files do");
static char* urdf = "";
RTAPI_MP_STRING(urdf, "a described mechanism's URDF file (absolute path); empty: the PUU-2PR(RPRR)S");
static char* closures = "";
RTAPI_MP_STRING(closures, "the description's closures YAML (absolute path); empty: the URDF's stem beside it");

struct pdcalkins_pins {
  hal_s32_t* last_status;
  hal_u32_t* inverse_failures;
  hal_u32_t* forward_failures;
  hal_u32_t* last_iterations;
  hal_float_t* gamma_deg;
};

static int comp_id = -1;
static pdcal_machine* machine = 0;
static pdcal_described* described = 0;
static struct pdcalkins_pins* pins = 0;
static int last_reported = PDCAL_OK;

#define DEG (3.14159265358979323846 / 180.0)

/* The reason of a failure, once per change of status so that a failing move does not flood
 * the log. Inverse failures are errors (ERR: the log and the UI's error channel, beside
 * motion's own "fails kinematicsInverse"); forward failures only mark motion's Cartesian
 * feedback invalid (e.g. for the unhomed joints at start-up) and are logged at INFO. */
static void report(msg_level_t level, const char* what, const double* v, const pdcal_detail* d) {
  char text[200];
  if (d->status == last_reported) return;
  last_reported = d->status;
  pdcal_format_detail(machine, d, text, sizeof text);
  rtapi_print_msg(level, "pdcalkins: %s of (%.6f, %.6f, %.6f, %.6f, %.6f) failed: %s\n", what, v[0], v[1], v[2],
                  v[3], v[4], text);
}

/* ---- a described mechanism: world X Y Z A B C <-> its commanded coordinates ---------------- */

static double* world_slot(EmcPose* w, int coordinate) {
  switch (coordinate) {
    case 0: return &w->tran.x;
    case 1: return &w->tran.y;
    case 2: return &w->tran.z;
    case 3: return &w->a;
    case 4: return &w->b;
    default: return &w->c;
  }
}

static void report_described(msg_level_t level, const char* what, const pdcal_detail* d) {
  char text[200];
  if (d->status == last_reported) return;
  last_reported = d->status;
  pdcal_described_format_detail(described, d, text, sizeof text);
  rtapi_print_msg(level, "pdcalkins: %s failed: %s\n", what, text);
}

static int described_inverse(const EmcPose* world, double* joints) {
  double x[PDCAL_DESCRIBED_MAX], a[PDCAL_DESCRIBED_MAX];
  EmcPose w = *world;
  pdcal_detail d;
  int i, st;
  const int nc = pdcal_described_num_commanded(described), na = pdcal_described_num_actuators(described);
  for (i = 0; i < nc; ++i) {
    const int c = pdcal_described_commanded(described, i);
    x[i] = *world_slot(&w, c) * (c >= 3 ? DEG : 1.0);
  }
  st = pdcal_described_inverse(described, x, a, &d);
  if (pins) {
    *pins->last_status = st;
    *pins->last_iterations = (hal_u32_t)d.iterations;
  }
  if (st != PDCAL_OK) {
    if (pins) *pins->inverse_failures += 1;
    report_described(RTAPI_MSG_ERR, "inverse kinematics", &d);
    return -1;
  }
  last_reported = PDCAL_OK;
  for (i = 0; i < na; ++i) joints[i] = a[i] / (pdcal_described_actuator_is_angular(described, i) ? DEG : 1.0);
  return 0;
}

static int described_forward(const double* joints, EmcPose* world) {
  double x[PDCAL_DESCRIBED_MAX], a[PDCAL_DESCRIBED_MAX];
  pdcal_detail d;
  int i, st;
  const int nc = pdcal_described_num_commanded(described), na = pdcal_described_num_actuators(described);
  for (i = 0; i < na; ++i) a[i] = joints[i] * (pdcal_described_actuator_is_angular(described, i) ? DEG : 1.0);
  st = pdcal_described_forward(described, a, x, &d);
  if (pins) *pins->last_status = st;
  if (st != PDCAL_OK) {
    if (pins) *pins->forward_failures += 1;
    report_described(RTAPI_MSG_INFO, "forward kinematics", &d);
    return -1;
  }
  world->tran.x = world->tran.y = world->tran.z = 0;
  world->a = world->b = world->c = world->u = world->v = world->w = 0;
  for (i = 0; i < nc; ++i) {
    const int c = pdcal_described_commanded(described, i);
    *world_slot(world, c) = x[i] / (c >= 3 ? DEG : 1.0);
  }
  return 0;
}

int kinematicsInverse(const EmcPose* world, double* joints, const KINEMATICS_INVERSE_FLAGS* iflags,
                      KINEMATICS_FORWARD_FLAGS* fflags) {
  double tool[5], q[5], gamma = 0;
  pdcal_detail d;
  int st, k;
  (void)iflags;
  (void)fflags;
  if (described && world && joints) return described_inverse(world, joints);
  if (!machine || !world || !joints) return -1;
  tool[0] = world->tran.x;
  tool[1] = world->tran.y;
  tool[2] = world->tran.z;
  tool[3] = world->a * DEG;
  tool[4] = world->b * DEG;
  st = pdcal_inverse(machine, tool, q, &gamma, &d);
  if (pins) {
    *pins->last_status = st;
    *pins->last_iterations = (hal_u32_t)d.iterations;
  }
  if (st != PDCAL_OK) {
    if (pins) *pins->inverse_failures += 1;
    tool[3] = world->a;
    tool[4] = world->b;
    report(RTAPI_MSG_ERR, "inverse kinematics", tool, &d);
    return -1;
  }
  last_reported = PDCAL_OK;
  for (k = 0; k < 5; ++k) joints[k] = q[k];
  if (pins) *pins->gamma_deg = gamma / DEG;
  return 0;
}

int kinematicsForward(const double* joints, EmcPose* world, const KINEMATICS_FORWARD_FLAGS* fflags,
                      KINEMATICS_INVERSE_FLAGS* iflags) {
  double seed[5], tool[5], gamma = 0;
  const double* s = seed;
  pdcal_detail d;
  int st;
  (void)fflags;
  (void)iflags;
  if (described && world && joints) return described_forward(joints, world);
  if (!machine || !world || !joints) return -1;
  seed[0] = world->tran.x;
  seed[1] = world->tran.y;
  seed[2] = world->tran.z;
  seed[3] = world->a * DEG;
  seed[4] = world->b * DEG;
  /* motion passes its last solution (or the home pose); an all-zero pose is no seed */
  if (!(isfinite(seed[0]) && isfinite(seed[1]) && isfinite(seed[2]) && isfinite(seed[3]) && isfinite(seed[4])) ||
      (seed[0] == 0 && seed[1] == 0 && seed[2] == 0))
    s = 0;
  st = pdcal_forward(machine, joints, s, tool, &gamma, &d);
  if (pins) *pins->last_status = st;
  if (st != PDCAL_OK) {
    if (pins) *pins->forward_failures += 1;
    report(RTAPI_MSG_INFO, "forward kinematics", joints, &d);
    return -1;
  }
  world->tran.x = tool[0];
  world->tran.y = tool[1];
  world->tran.z = tool[2];
  world->a = tool[3] / DEG;
  world->b = tool[4] / DEG;
  world->c = 0;
  world->u = 0;
  world->v = 0;
  world->w = 0;
  return 0;
}

KINEMATICS_TYPE kinematicsType(void) { return KINEMATICS_BOTH; }

KINS_NOT_SWITCHABLE
EXPORT_SYMBOL(kinematicsType);
EXPORT_SYMBOL(kinematicsForward);
EXPORT_SYMBOL(kinematicsInverse);

static void destroy_machine(void) {
  pdcal_destroy(machine);
  machine = 0;
  pdcal_described_destroy(described);
  described = 0;
}

int rtapi_app_main(void) {
  char msg[1024];
  int res;
  if (urdf && *urdf) {
    if (mechanism && *mechanism) {
      rtapi_print_msg(RTAPI_MSG_ERR, "pdcalkins: give urdf= (a described mechanism) or mechanism= (a pdcal-mechanism "
                      "JSON file), not both\n");
      return -EINVAL;
    }
    described = pdcal_described_create(urdf, closures, calibration, msg, sizeof msg);
    if (described && pdcal_described_num_actuators(described) > 9) {
      rtapi_snprintf(msg, sizeof msg, "%d actuators: LinuxCNC's kinematics take at most 9 joints",
               pdcal_described_num_actuators(described));
      destroy_machine();
    }
    if (!described) {
      rtapi_print_msg(RTAPI_MSG_ERR, "pdcalkins: cannot load the machine (urdf=\"%s\", closures=\"%s\", "
                      "calibration=\"%s\"): %s\n", urdf, closures ? closures : "", calibration ? calibration : "", msg);
      return -EINVAL;
    }
  } else {
    machine = pdcal_create_ex(mechanism, calibration, tables ? 0 : PDCAL_NO_TABLES, msg, sizeof msg);
    if (!machine) {
      rtapi_print_msg(RTAPI_MSG_ERR, "pdcalkins: cannot load the machine (calibration=\"%s\", mechanism=\"%s\"): %s\n",
                      calibration ? calibration : "", mechanism ? mechanism : "", msg);
      return -EINVAL;
    }
  }
  comp_id = hal_init("pdcalkins");
  if (comp_id < 0) {
    rtapi_print_msg(RTAPI_MSG_ERR, "pdcalkins: hal_init failed (%d)\n", comp_id);
    destroy_machine();
    return comp_id;
  }
  pins = hal_malloc(sizeof(struct pdcalkins_pins));
  if (!pins) {
    res = -ENOMEM;
    goto error;
  }
  if ((res = hal_pin_s32_newf(HAL_OUT, &pins->last_status, comp_id, "pdcalkins.last-status")) < 0) goto error;
  if ((res = hal_pin_u32_newf(HAL_OUT, &pins->inverse_failures, comp_id, "pdcalkins.inverse-failures")) < 0)
    goto error;
  if ((res = hal_pin_u32_newf(HAL_OUT, &pins->forward_failures, comp_id, "pdcalkins.forward-failures")) < 0)
    goto error;
  if ((res = hal_pin_u32_newf(HAL_OUT, &pins->last_iterations, comp_id, "pdcalkins.last-iterations")) < 0)
    goto error;
  if ((res = hal_pin_float_newf(HAL_OUT, &pins->gamma_deg, comp_id, "pdcalkins.gamma-deg")) < 0) goto error;
  *pins->last_status = 0;
  *pins->inverse_failures = 0;
  *pins->forward_failures = 0;
  *pins->last_iterations = 0;
  *pins->gamma_deg = 0;
  rtapi_print_msg(RTAPI_MSG_INFO, "pdcalkins: %s\n", described ? pdcal_described_describe(described) : pdcal_describe(machine));
  hal_ready(comp_id);
  return 0;
error:
  rtapi_print_msg(RTAPI_MSG_ERR, "pdcalkins: cannot create its HAL pins (%d)\n", res);
  pins = 0;
  hal_exit(comp_id);
  destroy_machine();
  return res;
}

void rtapi_app_exit(void) {
  if (comp_id >= 0) hal_exit(comp_id);
  comp_id = -1;
  pins = 0;
  destroy_machine();
}
