// The C API's described mechanism (pdcal_c.h): a handle on the engine's DescribedCompensator
// (pdcal/described_compensation.hpp), the description read with read_description and the
// calibration with read_described_calibration. No kinematics of its own.
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <string>

#include "pdcal/described_compensation.hpp"
#include "pdcal_c.h"

struct pdcal_described {
  std::unique_ptr<pdcal::DescribedCompensator> comp;
  std::string description;
};

namespace {

void put(char* buf, size_t len, const std::string& s) {
  if (!buf || len == 0) return;
  std::snprintf(buf, len, "%s", s.c_str());
}

int to_c(const pdcal::KinStatus& st, const pdcal::DescribedCompensationDetail& det, pdcal_detail* d) {
  const int code = static_cast<int>(st.code);
  if (d) {
    d->status = code;
    d->limb = 0;
    d->actuator = st.actuator;
    d->value = st.value;
    d->iterations = det.iterations;
    d->residual_mm = det.residual;
  }
  return code;
}

int null_argument(pdcal_detail* d) {
  if (d) {
    *d = pdcal_detail{};
    d->status = PDCAL_NULL_ARGUMENT;
  }
  return PDCAL_NULL_ARGUMENT;
}

bool angular(const pdcal::DescribedModel& m, int i) {
  return m.description().joints[m.description().actuated[i]].type != pdcal::JointType::Prismatic;
}

}  // namespace

extern "C" {

pdcal_described* pdcal_described_create(const char* urdf_path, const char* closures_path, const char* calibration_path,
                                        char* msg, size_t msg_len) noexcept {
  put(msg, msg_len, "");
  try {
    if (!urdf_path || !*urdf_path) throw pdcal::Error("pdcal_described_create: no URDF file given");
    const pdcal::DescribedModel nominal(
        pdcal::read_description(urdf_path, closures_path && *closures_path ? closures_path : ""));
    if (nominal.num_actuators() > PDCAL_DESCRIBED_MAX || nominal.num_commanded() > PDCAL_DESCRIBED_MAX)
      throw pdcal::Error(std::string(urdf_path) + ": " + std::to_string(nominal.num_actuators()) +
                         " actuators: the C API takes at most " + std::to_string(PDCAL_DESCRIBED_MAX));
    auto m = std::make_unique<pdcal_described>();
    const bool has_cal = calibration_path && *calibration_path;
    m->description = nominal.description().name;
    if (has_cal) {
      const pdcal::DescribedCalibration cal = pdcal::read_calibration_for(nominal, calibration_path);
      m->comp = std::make_unique<pdcal::DescribedCompensator>(nominal, cal, calibration_path);
      m->description += std::string(" (calibration ") + calibration_path + ", " +
                        std::to_string(cal.identified_names().size()) + " of " + std::to_string(cal.error_names.size()) +
                        " errors identified)";
    } else {
      m->comp = std::make_unique<pdcal::DescribedCompensator>(nominal, Eigen::VectorXd());
      m->description += " (nominal machine, no calibration)";
    }
    return m.release();
  } catch (const std::exception& e) {
    put(msg, msg_len, e.what());
  } catch (...) {
    put(msg, msg_len, "pdcal_described_create: unknown error");
  }
  return nullptr;
}

void pdcal_described_destroy(pdcal_described* m) noexcept { delete m; }

int pdcal_described_num_actuators(const pdcal_described* m) noexcept { return m ? m->comp->num_actuators() : 0; }
int pdcal_described_num_commanded(const pdcal_described* m) noexcept { return m ? m->comp->num_commanded() : 0; }

int pdcal_described_commanded(const pdcal_described* m, int i) noexcept {
  if (!m || i < 0 || i >= m->comp->num_commanded()) return -1;
  return m->comp->model().description().commanded[i];
}

int pdcal_described_actuator_is_angular(const pdcal_described* m, int i) noexcept {
  if (!m || i < 0 || i >= m->comp->num_actuators()) return -1;
  return angular(m->comp->model(), i) ? 1 : 0;
}

const char* pdcal_described_actuator_name(const pdcal_described* m, int i) noexcept {
  if (!m || i < 0 || i >= m->comp->num_actuators()) return "";
  const pdcal::Description& d = m->comp->model().description();
  return d.joints[d.actuated[i]].name.c_str();
}

void pdcal_described_actuator_limits(const pdcal_described* m, double* lo, double* hi) noexcept {
  if (!m) return;
  const auto& lim = m->comp->model().description().actuator_limits;
  for (int i = 0; i < m->comp->num_actuators(); ++i) {
    if (lo) lo[i] = lim[i][0];
    if (hi) hi[i] = lim[i][1];
  }
}

int pdcal_described_home(const pdcal_described* m, double* commanded, double* actuators) noexcept {
  if (!m) return PDCAL_NULL_ARGUMENT;
  for (int i = 0; commanded && i < m->comp->num_commanded(); ++i) commanded[i] = m->comp->home_commanded()[i];
  for (int i = 0; actuators && i < m->comp->num_actuators(); ++i) actuators[i] = m->comp->home_actuators()[i];
  return PDCAL_OK;
}

int pdcal_described_inverse(pdcal_described* m, const double* commanded, double* actuators,
                            pdcal_detail* detail) noexcept {
  if (!m || !commanded || !actuators) return null_argument(detail);
  pdcal::DescribedCompensationDetail det;
  const pdcal::KinStatus st = m->comp->solve(commanded, actuators, &det);  // noexcept
  return to_c(st, det, detail);
}

int pdcal_described_forward(pdcal_described* m, const double* actuators, double* commanded,
                            pdcal_detail* detail) noexcept {
  if (!m || !commanded || !actuators) return null_argument(detail);
  pdcal::DescribedCompensationDetail det;
  const pdcal::KinStatus st = m->comp->forward(actuators, commanded, &det);  // noexcept
  return to_c(st, det, detail);
}

char* pdcal_described_format_detail(const pdcal_described* m, const pdcal_detail* d, char* buf, size_t len) noexcept {
  if (!buf || len == 0) return buf;
  if (!d) {
    std::snprintf(buf, len, "no detail");
    return buf;
  }
  const int a = d->actuator;
  switch (d->status) {
    case PDCAL_OK: std::snprintf(buf, len, "ok (%d iterations)", d->iterations); break;
    case PDCAL_INVALID_INPUT: std::snprintf(buf, len, "input is not a finite number"); break;
    case PDCAL_NOT_CONVERGED:
      std::snprintf(buf, len, "did not converge in %d iterations (residual %.3g): out of reach, or past a singularity?",
                    d->iterations, d->value);
      break;
    case PDCAL_ACTUATOR_LIMIT:
      if (m && a >= 1 && a <= m->comp->num_actuators()) {
        const bool deg = angular(m->comp->model(), a - 1);
        const double f = deg ? 180.0 / 3.14159265358979323846 : 1.0;
        const auto& lim = m->comp->model().description().actuator_limits[a - 1];
        std::snprintf(buf, len, "actuator %s = %.6f %s is outside its limits [%g, %g] %s",
                      pdcal_described_actuator_name(m, a - 1), f * d->value, deg ? "deg" : "mm", f * lim[0], f * lim[1],
                      deg ? "deg" : "mm");
      } else {
        std::snprintf(buf, len, "actuator %d = %.6f is outside its limits", a, d->value);
      }
      break;
    default: std::snprintf(buf, len, "%s", pdcal_status_text(d->status)); break;
  }
  return buf;
}

const char* pdcal_described_describe(const pdcal_described* m) noexcept {
  return m ? m->description.c_str() : "(null)";
}

}  // extern "C"
