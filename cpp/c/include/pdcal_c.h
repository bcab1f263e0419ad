/* pdcal_c.h: the C API of the pdcal runtime, for controllers written in C (e.g. the LinuxCNC
 * kinematics module pdcalkins).
 *
 * One opaque handle per machine, made once at start-up from a mechanism file (or the embedded
 * reference mechanism) and a calibration file (or none: the nominal machine). The per-cycle
 * calls pdcal_inverse and pdcal_forward are noexcept, allocate nothing, run a bounded number
 * of iterations and return a status code (0 = PDCAL_OK); on failure their outputs are left
 * unchanged. A handle is read-only after creation: any number of threads may use it at once.
 *
 * Units: mm and radians. The tool pose is x, y, z, alpha, beta of the tool frame {O3} in the
 * calibration's base frame {O1'} (gamma, the parasitic rotation, follows the mechanism); the
 * joints are the actuator commands g1..g5 (mm).
 */
#ifndef PDCAL_C_H
#define PDCAL_C_H

#include <stddef.h>

#ifdef __cplusplus
#define PDCAL_NOEXCEPT noexcept
extern "C" {
#else
#define PDCAL_NOEXCEPT
#endif

/* Status codes; 1..6 are the engine's pdcal::KinCode values. */
enum pdcal_status {
  PDCAL_OK = 0,
  PDCAL_INVALID_INPUT = 1,   /* NaN or infinite input */
  PDCAL_UNREACHABLE = 2,     /* a limb cannot reach the pose */
  PDCAL_SUBLOOP_OPEN = 3,    /* a sub-closed loop cannot close */
  PDCAL_ACTUATOR_LIMIT = 4,  /* a command is outside its stroke */
  PDCAL_NOT_CONVERGED = 5,   /* Newton did not converge within its iteration bound */
  PDCAL_SINGULAR = 6,        /* singular Jacobian */
  PDCAL_NULL_ARGUMENT = 7,   /* a required pointer is NULL */
  PDCAL_INTERNAL = 8         /* an unexpected failure inside the engine */
};

/* Details of the last call (optional out-parameter of pdcal_inverse / pdcal_forward). */
typedef struct pdcal_detail {
  int status;          /* the return value */
  int limb;            /* 1..3 where it applies, else 0 */
  int actuator;        /* 1..5 where it applies (PDCAL_ACTUATOR_LIMIT), else 0 */
  double value;        /* the offending value: command (mm), residual or condition number */
  int iterations;      /* Newton iterations used */
  double residual_mm;  /* final position residual (inverse) or constraint residual (forward) */
} pdcal_detail;

typedef struct pdcal_machine pdcal_machine;

/* Makes a handle. mechanism_path: a pdcal-mechanism JSON file, or NULL / "" for the
 * calibration's own mechanism (or the embedded reference without a calibration).
 * calibration_path: a pdcal-calibration JSON file, or NULL / "" for the nominal machine.
 * On failure returns NULL and writes a message naming the file and the problem into
 * msg (msg_len bytes, always NUL-terminated when msg_len > 0). */
pdcal_machine* pdcal_create(const char* mechanism_path, const char* calibration_path, char* msg, size_t msg_len) PDCAL_NOEXCEPT;
/* The same with flags: PDCAL_NO_TABLES leaves the calibration's actuator error tables (its
 * second stage, calibration version 2) to the controller (LinuxCNC's joint compensation
 * files); the residual field is always applied. pdcal_create(...) = pdcal_create_ex(..., 0, ...). */
enum pdcal_create_flags { PDCAL_NO_TABLES = 1 };
pdcal_machine* pdcal_create_ex(const char* mechanism_path, const char* calibration_path, int flags, char* msg,
                               size_t msg_len) PDCAL_NOEXCEPT;
void pdcal_destroy(pdcal_machine* m) PDCAL_NOEXCEPT;

/* Inverse: the compensated commands. tool[5] = x, y, z (mm), alpha, beta (rad) in the
 * calibration's base frame -> joints[5] = g1..g5 (mm), *gamma (rad; gamma may be NULL).
 * The exact tool-pose inverse kinematics of the identified machine, with the stroke check,
 * and the calibration's second stage when it has one (the field; the tables unless
 * PDCAL_NO_TABLES; the tables' mean over both approach directions). Forward inverts it.
 * detail may be NULL. */
int pdcal_inverse(const pdcal_machine* m, const double tool[5], double joints[5], double* gamma,
                  pdcal_detail* detail) PDCAL_NOEXCEPT;

/* Forward: the tool pose the identified machine reaches with joints[5] (mm). seed[5] is a
 * nearby tool pose (e.g. the last solution) or NULL for the home pose; when Newton from the
 * seed fails it is retried once from the home pose. tool[5] as for pdcal_inverse. */
int pdcal_forward(const pdcal_machine* m, const double joints[5], const double seed[5], double tool[5],
                  double* gamma, pdcal_detail* detail) PDCAL_NOEXCEPT;

/* The text of a status code ("actuator limit"); never NULL. */
const char* pdcal_status_text(int status) PDCAL_NOEXCEPT;
/* A one-line message of a detail ("actuator g3 = 641.2 mm is outside its stroke [280, 640]"),
 * written into buf (always NUL-terminated when len > 0); no allocation. Returns buf. */
char* pdcal_format_detail(const pdcal_machine* m, const pdcal_detail* d, char* buf, size_t len) PDCAL_NOEXCEPT;

/* The machine: actuator strokes (mm), the home tool pose (x, y, z mm, alpha, beta rad) and
 * its joints, and a one-line description ("calibration cal.json, model paper, 35 of 44 errors
 * identified"). */
void pdcal_actuator_limits(const pdcal_machine* m, double lo[5], double hi[5]) PDCAL_NOEXCEPT;
int pdcal_home(const pdcal_machine* m, double tool[5], double joints[5]) PDCAL_NOEXCEPT;
const char* pdcal_describe(const pdcal_machine* m) PDCAL_NOEXCEPT;

/* ---- a described mechanism (URDF + closures YAML, docs/mechanisms.md) -------------------
 *
 * One handle per machine, made once from the description's URDF, its closures YAML (NULL / "":
 * the YAML of the URDF's stem beside it) and a described calibration (pdcal-described-calibration
 * JSON; NULL / "": the nominal machine). A calibration made for another description is refused
 * (the message names both). The numbers of actuators and of commanded coordinates are values of
 * the handle (pdcal_described_num_actuators, pdcal_described_num_commanded; at most
 * PDCAL_DESCRIBED_MAX each).
 *
 * Units: mm and radians. The commanded coordinates are those of the description's
 * pdcal.commanded, in their order (a subset of x y z alpha beta gamma, R = Rx Ry Rz), of the tool
 * frame in the description's base frame; the actuator readings are in name_mot's order (mm for
 * a prismatic joint, rad for a revolute one).
 *
 * The per-cycle calls pdcal_described_inverse (the compensated readings: the exact IK of the
 * identified machine, the actuator limits checked) and pdcal_described_forward (its FK) are
 * noexcept, allocate nothing, run a bounded number of iterations, return a pdcal_status (0 =
 * PDCAL_OK; PDCAL_INVALID_INPUT, PDCAL_NOT_CONVERGED, PDCAL_ACTUATOR_LIMIT, PDCAL_NULL_ARGUMENT)
 * and leave their outputs unchanged on failure. Each is seeded with its previous solution and
 * falls back to the home configuration: a handle keeps those seeds, so one thread uses a
 * handle at a time (a controller's servo thread). */
#define PDCAL_DESCRIBED_MAX 16
typedef struct pdcal_described pdcal_described;

/* Makes a handle; on failure returns NULL and writes a message naming the file and the problem
 * into msg (msg_len bytes, always NUL-terminated when msg_len > 0). */
pdcal_described* pdcal_described_create(const char* urdf_path, const char* closures_path,
                                        const char* calibration_path, char* msg, size_t msg_len) PDCAL_NOEXCEPT;
void pdcal_described_destroy(pdcal_described* m) PDCAL_NOEXCEPT;
/* The numbers of actuators and of commanded coordinates (0 for a NULL handle). */
int pdcal_described_num_actuators(const pdcal_described* m) PDCAL_NOEXCEPT;
int pdcal_described_num_commanded(const pdcal_described* m) PDCAL_NOEXCEPT;
/* The i-th commanded coordinate: 0..5 for x y z alpha beta gamma; -1 when i is out of range. */
int pdcal_described_commanded(const pdcal_described* m, int i) PDCAL_NOEXCEPT;
/* The i-th actuator: 1 when revolute (rad), 0 when prismatic (mm); -1 when i is out of range. */
int pdcal_described_actuator_is_angular(const pdcal_described* m, int i) PDCAL_NOEXCEPT;
/* The i-th actuator's joint name ("leg1"); "" when i is out of range. */
const char* pdcal_described_actuator_name(const pdcal_described* m, int i) PDCAL_NOEXCEPT;
/* The actuator limits (lo[i] = hi[i] = 0: no limit), and the home configuration's commanded
 * coordinates and readings on the identified machine; any pointer may be NULL. */
void pdcal_described_actuator_limits(const pdcal_described* m, double* lo, double* hi) PDCAL_NOEXCEPT;
int pdcal_described_home(const pdcal_described* m, double* commanded, double* actuators) PDCAL_NOEXCEPT;

/* Inverse: commanded[num_commanded] -> actuators[num_actuators]; detail may be NULL (its limb
 * is 0; actuator is 1-based for PDCAL_ACTUATOR_LIMIT, value the reading or the residual). */
int pdcal_described_inverse(pdcal_described* m, const double* commanded, double* actuators,
                            pdcal_detail* detail) PDCAL_NOEXCEPT;
/* Forward: actuators[num_actuators] -> commanded[num_commanded], on the identified machine. */
int pdcal_described_forward(pdcal_described* m, const double* actuators, double* commanded,
                            pdcal_detail* detail) PDCAL_NOEXCEPT;
/* A one-line message of a detail ("actuator leg3 = 151.2 mm is outside its limits [-150, 150]
 * mm"), written into buf (always NUL-terminated when len > 0); no allocation. Returns buf. */
char* pdcal_described_format_detail(const pdcal_described* m, const pdcal_detail* d, char* buf,
                                    size_t len) PDCAL_NOEXCEPT;
/* "hexapod (calibration cal.json, 42 of 174 errors identified)". */
const char* pdcal_described_describe(const pdcal_described* m) PDCAL_NOEXCEPT;

#ifdef __cplusplus
}
#endif
#endif /* PDCAL_C_H */
