#include "app/commands_identify.hpp"

#include <cstdio>
#include <iostream>
#include <sstream>

#include "app/commands_described.hpp"
#include "core/sha256.hpp"

namespace pdcal {

namespace {
std::string f(double v, int prec) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}
}  // namespace

TrackerNoise command_noise_model(const IdentifyCommandOptions& io, bool* estimate) {
  TrackerNoise n = io.noise;
  *estimate = io.noise_model == "estimated";
  n.kind = *estimate || io.noise_model == "fixed" ? NoiseModelKind::Anisotropic : noise_model_from_string(io.noise_model);
  return n;
}

IdentifyOptions identify_options(const CommonOptions& o, const IdentifyCommandOptions& io) {
  IdentifyOptions p;
  p.model = structural_model_from_string(o.model);
  p.method = identify_method_from_string(io.method);
  p.robust_loss = io.robust;
  p.robust_scale = io.robust_scale;
  p.drop_bad_triangles = io.drop_bad_triangles;
  p.triangle_tolerance_mm = io.triangle_tolerance_mm;
  p.noise = command_noise_model(io, &p.estimate_noise);
  p.reject_outliers = !io.keep_outliers;
  p.max_iterations = io.max_iterations;
  p.compute_covariance = !io.no_covariance;
  p.fit = parameter_set_from_string(io.fit);
  if (!io.prior.empty()) p.prior = read_tolerances(io.prior);
  p.threads = o.threads;
  p.drift.rotation = io.drift_rotation;
  p.drift.warning_mm = io.drift_warning_mm;
  return p;
}

std::string format_calibration_summary(const Calibration& c) {
  std::ostringstream s;
  s << "calibration: method " << c.method << ", structural model " << to_string(c.model) << ", "
    << c.identified_indices.size() << " errors identified (rank " << c.rank
    << (c.method == "bundle" ? " with the 6 unknowns of the tracker pose)\n" : ")\n");
  s << "registration rms " << f(c.registration_rms_mm, 4) << " mm; repeats rejected " << c.n_rejected
    << "; rms point residual " << f(c.rms_point_residual_mm, 4) << " mm\n\n";
  s << "set       errors   mean |dp| mm  max |dp| mm  mean |dO| deg  max |dO| deg  mean a,b deg  max a,b deg\n";
  for (const char* set : {"identify", "verify"}) {
    for (int k = 0; k < 2; ++k) {
      const PoseErrors& pe = k == 0 ? c.before : c.after;
      bool any = false;
      for (const auto& x : pe.set) any = any || x == set;
      if (!any) continue;
      const ErrorStats st = error_stats(pe, set);
      char line[256];
      std::snprintf(line, sizeof line, "%-9s %-7s %13.4f %12.4f %14.4f %13.4f %13.4f %12.4f\n", set,
                    k == 0 ? "before" : "after", st.mean_position_mm, st.max_position_mm, st.mean_orientation_deg,
                    st.max_orientation_deg, st.mean_alpha_beta_deg, st.max_alpha_beta_deg);
      s << line;
    }
  }
  s << "(before: measured vs target; after: measured vs the identified model's prediction)\n\n";
  s << "solver: " << c.summary.method << ", " << c.summary.iterations << " iterations, cost "
    << f(c.summary.initial_cost, 3) << " -> " << f(c.summary.final_cost, 3) << ", " << c.summary.termination
    << ", " << f(c.summary.time_s * 1000, 1) << " ms\n";
  if (c.drift.estimated) {
    const Vec3& u = c.drift.translation_mm_per_h;
    s << "tracker drift (" << c.drift.time_s.size() << " reference repeats, time from " << c.drift.time_basis
      << "): " << f(u.norm() * 1000, 2) << " um/h (" << f(u.x() * 1000, 2) << ", " << f(u.y() * 1000, 2) << ", "
      << f(u.z() * 1000, 2) << "), " << f(c.drift.max_displacement_mm * 1000, 2)
      << " um over the campaign; removed before identifying\n";
  }
  if (c.noise.available) {
    s << describe_noise_estimate(c.noise) << "\n";
    if (c.noise.repeat_dof > 0)
      s << "tracker repeatability (" << c.noise.repeat_dof << " repeat dof): radial " << f(c.noise.repeat_radial_mm * 1000, 1)
        << " µm, transverse " << f(c.noise.repeat_transverse_mm * 1000, 1) << " µm\n";
  }
  s << "fixed (values held, not estimated):";
  for (int i = 0; i < kNumErrors; ++i)
    if (!c.identified[i])
      s << " " << error_table()[i].name << (c.fixed_source[i].empty() ? "" : " (" + c.fixed_source[i] + ")");
  s << "\n";
  for (const auto& n : c.observations.notes) s << "observations: " << n << "\n";
  for (const auto& p : c.outliers)
    s << "outlier: identify config " << p.config << " repeat " << p.repeat << " reflector M" << p.reflector << " (line "
      << p.line << "): " << f(p.sigmas, 1) << " sigmas\n";
  return s.str();
}

std::string command_identify(const CommonOptions& o, const std::string& measurements, const IdentifyCommandOptions& io,
                             const std::string& out) {
  if (is_description(o.mechanism)) return command_described_identify(o, measurements, io, out);
  if (!io.error_set.empty()) throw Error("--error-set " + io.error_set + ": error sets belong to a described mechanism");
  if (out.empty()) throw Error("identify: no output file (-o CAL.json)");
  const Mechanism m = load_mechanism(o);
  const IdentifyOptions p = identify_options(o, io);
  const std::string text = read_file(measurements);
  const MeasurementTable t = parse_measurements(text, measurements);
  Calibration c = identify(m, t, p);
  c.input_sha256 = sha256_hex(text);
  write_file_atomic(out, calibration_to_json(c));
  if (!c.summary.converged)
    std::cerr << "warning: identify: the solver did not converge (" << c.summary.termination << " after "
              << c.summary.iterations << " iterations); " << out
              << " is written with solver.converged = false: raise --max-iterations or check the data\n";
  for (const std::string& w : c.warnings) std::cerr << "warning: identify: " << w << "; " << out << " is written\n";
  if (c.drift.warning)
    std::fprintf(stderr, "warning: the tracker drifted %.4f mm over the campaign (threshold %.4f mm)\n",
                 c.drift.max_displacement_mm, c.drift.warning_mm);
  return out == "-" ? std::string() : format_calibration_summary(c);
}

}  // namespace pdcal
