// The C API (pdcal_c.h) on the engine's runtime: Mechanism, read_calibration, Compensator
// (inverse) and Kinematics::fk_solve + tool_pose6 (forward). No kinematics of its own.
#include "pdcal_c.h"

#include <cmath>
#include <cstdio>
#include <cstring>
#include <exception>
#include <memory>
#include <new>
#include <string>

#include "pdcal/compensation.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/kinematics.hpp"

struct pdcal_machine {
  pdcal::Mechanism mech;
  pdcal::StructuralModel model;
  std::unique_ptr<pdcal::Compensator> comp;
  std::unique_ptr<pdcal::Kinematics> kin;
  pdcal::Vec6 home_X;     // {O2} at the home pose of the identified machine
  pdcal::Vec5 home_tool;  // the home tool pose (base frame)
  pdcal::Vec5 home_q;
  std::string description;
  pdcal::SecondStage stage;  // the calibration's second stage, as the inverse applies it
  bool tables = true;        // the inverse applies the stage's actuator tables
};

namespace {

void put(char* buf, size_t len, const std::string& s) {
  if (!buf || len == 0) return;
  std::snprintf(buf, len, "%s", s.c_str());
}

int fail(pdcal_detail* d, int code, int limb = 0, int actuator = 0, double value = 0) {
  if (d) {
    d->status = code;
    d->limb = limb;
    d->actuator = actuator;
    d->value = value;
  }
  return code;
}

int from_status(const pdcal::KinStatus& st, pdcal_detail* d) {
  return fail(d, static_cast<int>(st.code), st.limb, st.actuator, st.value);
}

// A platform pose {O2} near a tool pose in the base frame (gamma = 0): the inverse of
// tool_pose_in_base (kinematics.hpp), P' = R0^T (p + R t - p0)  =>  p = R0 P' + p0 - R t.
pdcal::Vec6 platform_near(const pdcal::Geometry& g, const double tool[5]) {
  const pdcal::Mat3 R = g.R0 * pdcal::rot_xyz(tool[3], tool[4], 0.0);
  const pdcal::Vec3 p = g.R0 * pdcal::Vec3(tool[0], tool[1], tool[2]) + g.p0 - R * g.t;
  const pdcal::Vec3 eu = pdcal::euler_xyz(R);
  pdcal::Vec6 X;
  X << p, eu;
  return X;
}

}  // namespace

extern "C" {

pdcal_machine* pdcal_create(const char* mechanism_path, const char* calibration_path, char* msg, size_t msg_len) noexcept {
  return pdcal_create_ex(mechanism_path, calibration_path, 0, msg, msg_len);
}

pdcal_machine* pdcal_create_ex(const char* mechanism_path, const char* calibration_path, int flags, char* msg,
                               size_t msg_len) noexcept {
  put(msg, msg_len, "");
  try {
    const bool has_mech = mechanism_path && *mechanism_path;
    const bool has_cal = calibration_path && *calibration_path;
    auto m = std::make_unique<pdcal_machine>();
    pdcal::Calibration cal;
    if (has_cal) cal = pdcal::read_calibration(calibration_path);
    if (has_mech)
      m->mech = pdcal::Mechanism::from_file(mechanism_path);
    else if (has_cal && !cal.mechanism_json.empty())
      m->mech = pdcal::Mechanism::from_json(cal.mechanism_json, std::string(calibration_path) + ": mechanism");
    m->model = has_cal ? cal.model : pdcal::StructuralModel::Paper;
    pdcal::CompensationOptions co;  // model-based compensation, strokes checked, the second stage
    m->tables = (flags & PDCAL_NO_TABLES) == 0;
    co.apply_tables = m->tables;
    m->stage = cal.second_stage;
    m->comp = std::make_unique<pdcal::Compensator>(m->mech, cal, co);
    pdcal::KinematicsOptions ko;
    ko.model = m->model;
    ko.check_limits = false;  // forward is defined outside the strokes too
    m->kin = std::make_unique<pdcal::Kinematics>(m->mech, cal.errors, ko);
    // home: the nominal tool pose at the mechanism's home, and its compensated commands
    pdcal::MatrixXdR h(1, 5);
    h.row(0) = m->mech.home().transpose();
    const pdcal::MatrixXdR ht = pdcal::nominal_tool_targets(m->mech, m->model, h);
    m->home_tool = ht.block<1, 5>(0, 0).transpose();
    pdcal::CompensationDetail d;
    pdcal::KinStatus st = m->comp->solve(m->home_tool, &d);
    if (!st.ok()) throw pdcal::Error("the home pose cannot be compensated: " + st.message());
    m->home_q = d.q;
    m->home_X = d.X;
    int n_id = 0;
    for (bool b : cal.identified) n_id += b ? 1 : 0;
    m->description = has_cal ? std::string("calibration ") + calibration_path + ", model " +
                                   pdcal::to_string(m->model) + ", " + std::to_string(n_id) + " of " +
                                   std::to_string(pdcal::kNumErrors) + " errors identified"
                             : std::string("nominal machine (no calibration), model paper");
    if (has_mech) m->description += std::string(", mechanism ") + mechanism_path;
    if (!m->stage.empty())
      m->description += std::string(", second stage:") + (m->stage.has_tables() ? (m->tables ? " tables" : " tables (not applied)") : "") +
                        (m->stage.field.empty() ? "" : " field of degree " + std::to_string(m->stage.field.degree));
    return m.release();
  } catch (const std::exception& e) {
    put(msg, msg_len, e.what());
  } catch (...) {
    put(msg, msg_len, "pdcal_create: unknown error");
  }
  return nullptr;
}

void pdcal_destroy(pdcal_machine* m) noexcept { delete m; }

int pdcal_inverse(const pdcal_machine* m, const double tool[5], double joints[5], double* gamma,
                  pdcal_detail* detail) noexcept {
  if (detail) *detail = pdcal_detail{};
  if (!m || !tool || !joints) return fail(detail, PDCAL_NULL_ARGUMENT);
  pdcal::Vec5 t;
  for (int k = 0; k < 5; ++k) t[k] = tool[k];
  pdcal::CompensationDetail d;
  const pdcal::KinStatus st = m->comp->solve(t, &d);  // noexcept
  if (detail) {
    detail->iterations = d.iterations;
    detail->residual_mm = d.residual_mm;
  }
  if (!st.ok()) return from_status(st, detail);
  for (int k = 0; k < 5; ++k) {
    if (!std::isfinite(d.q[k])) return fail(detail, PDCAL_INTERNAL, 0, k + 1, d.q[k]);
  }
  for (int k = 0; k < 5; ++k) joints[k] = d.q[k];
  if (gamma) *gamma = d.gamma;
  return PDCAL_OK;
}

int pdcal_forward(const pdcal_machine* m, const double joints[5], const double seed[5], double tool[5],
                  double* gamma, pdcal_detail* detail) noexcept {
  if (detail) *detail = pdcal_detail{};
  if (!m || !joints || !tool) return fail(detail, PDCAL_NULL_ARGUMENT);
  pdcal::Vec5 q;
  for (int k = 0; k < 5; ++k) q[k] = joints[k];
  // the carriages stand where the tables say the commands take them
  if (m->tables)
    for (int k = 0; k < 5; ++k) q[k] += pdcal::table_error(m->stage.tables[k], q[k], 0);
  bool seeded = seed != nullptr;
  for (int k = 0; seeded && k < 5; ++k) seeded = std::isfinite(seed[k]);
  const pdcal::Vec6 start = seeded ? platform_near(m->kin->geometry(), seed) : m->home_X;
  pdcal::Kinematics::FkResult r;
  pdcal::KinStatus st = m->kin->fk_solve(q, &start, &r);  // noexcept, bounded
  int its = r.iterations;
  if (!st.ok() && seeded && st.code != pdcal::KinCode::InvalidInput && st.code != pdcal::KinCode::SubloopOpen) {
    r = pdcal::Kinematics::FkResult();
    st = m->kin->fk_solve(q, &m->home_X, &r);
    its += r.iterations;
  }
  if (detail) {
    detail->iterations = its;
    detail->residual_mm = r.residual;
  }
  if (!st.ok()) return from_status(st, detail);
  pdcal::Vec6 T = pdcal::tool_pose6(m->kin->geometry(), r.X);
  T.head<5>() += pdcal::field_residual(m->stage.field, T.head<5>());  // the residual field, when there is one
  for (int k = 0; k < 6; ++k) {
    if (!std::isfinite(T[k])) return fail(detail, PDCAL_INTERNAL, 0, 0, T[k]);
  }
  for (int k = 0; k < 5; ++k) tool[k] = T[k];
  if (gamma) *gamma = T[5];
  return PDCAL_OK;
}

const char* pdcal_status_text(int status) noexcept {
  switch (status) {
    case PDCAL_NULL_ARGUMENT: return "null argument";
    case PDCAL_INTERNAL: return "internal error";
    default:
      if (status >= 0 && status <= PDCAL_SINGULAR) return pdcal::to_string(static_cast<pdcal::KinCode>(status));
      return "unknown status";
  }
}

char* pdcal_format_detail(const pdcal_machine* m, const pdcal_detail* d, char* buf, size_t len) noexcept {
  if (!buf || len == 0) return buf;
  if (!d) {
    std::snprintf(buf, len, "no detail");
    return buf;
  }
  char limb[24] = "";
  if (d->limb > 0) std::snprintf(limb, sizeof limb, "limb %d: ", d->limb);
  switch (d->status) {
    case PDCAL_OK: std::snprintf(buf, len, "ok (%d iterations)", d->iterations); break;
    case PDCAL_INVALID_INPUT: std::snprintf(buf, len, "input is not a finite number"); break;
    case PDCAL_UNREACHABLE:
      std::snprintf(buf, len, "%sunreachable: the rod B1C1 (l1) cannot reach the rail (deficit %.6g mm^2)", limb,
                    d->value);
      break;
    case PDCAL_SUBLOOP_OPEN:
      std::snprintf(buf, len, "%sthe sub-closed loop cannot close (D-E-F triangle), at length %.6g mm", limb, d->value);
      break;
    case PDCAL_ACTUATOR_LIMIT: {
      const int a = d->actuator;
      if (m && a >= 1 && a <= 5)
        std::snprintf(buf, len, "actuator g%d = %.6f mm is outside its stroke [%g, %g] mm", a, d->value,
                      m->mech.nominal().q_lo[a - 1], m->mech.nominal().q_hi[a - 1]);
      else
        std::snprintf(buf, len, "actuator g%d = %.6f mm is outside its stroke", a, d->value);
      break;
    }
    case PDCAL_NOT_CONVERGED:
      std::snprintf(buf, len, "did not converge in %d iterations (residual %.3g)", d->iterations, d->value);
      break;
    case PDCAL_SINGULAR: std::snprintf(buf, len, "singular Jacobian (condition %.3g)", d->value); break;
    default: std::snprintf(buf, len, "%s", pdcal_status_text(d->status)); break;
  }
  return buf;
}

void pdcal_actuator_limits(const pdcal_machine* m, double lo[5], double hi[5]) noexcept {
  if (!m) return;
  for (int k = 0; k < 5; ++k) {
    if (lo) lo[k] = m->mech.nominal().q_lo[k];
    if (hi) hi[k] = m->mech.nominal().q_hi[k];
  }
}

int pdcal_home(const pdcal_machine* m, double tool[5], double joints[5]) noexcept {
  if (!m) return PDCAL_NULL_ARGUMENT;
  for (int k = 0; k < 5; ++k) {
    if (tool) tool[k] = m->home_tool[k];
    if (joints) joints[k] = m->home_q[k];
  }
  return PDCAL_OK;
}

const char* pdcal_describe(const pdcal_machine* m) noexcept { return m ? m->description.c_str() : "(null)"; }

}  // extern "C"
