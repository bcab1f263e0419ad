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

#ifdef __cplusplus
}
#endif
#endif /* PDCAL_C_H */
