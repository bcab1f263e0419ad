#include "app/commands_second_stage.hpp"

#include <cstdio>
#include <sstream>

#include "pdcal/described_second_stage_fit.hpp"
#include "pdcal/measurement.hpp"

namespace pdcal {

SecondStageOptions second_stage_options(const SecondStageCommand& c) {
  SecondStageOptions o;
  o.tables = o.field = false;
  std::stringstream ss(c.forms);
  std::string f;
  int n = 0;
  while (std::getline(ss, f, ',')) {
    ++n;
    if (f == "tables")
      o.tables = true;
    else if (f == "field")
      o.field = true;
    else
      throw Error("--forms: unknown form '" + f + "' (expected tables, field or tables,field)");
  }
  if (n == 0) throw Error("--forms: expected tables, field or tables,field");
  o.folds = c.folds;
  o.max_degree = c.max_degree;
  return o;
}

std::string format_second_stage_fit(const SecondStageFit& f) {
  std::ostringstream s;
  char buf[300];
  std::snprintf(buf, sizeof buf,
                "second stage on %d identification configurations (weighted RMS residual per coordinate, 1 rad = "
                "100 mm):\n  geometric calibration alone %.4f mm, after the tables %.4f mm, after both %.4f mm (in sample)\n",
                f.n_configurations, f.rms_before, f.rms_after_tables, f.rms_after);
  s << buf;
  s << "  cross-validation (one-standard-error rule):\n";
  for (const auto& c : f.candidates) {
    std::string what = c.form == "tables" ? (c.size ? std::to_string(c.size) + " nodes" : std::string("no table")) +
                                                (c.backlash ? " + backlash" : "")
                                          : (c.size < 0 ? std::string("no field") : "degree " + std::to_string(c.size));
    std::snprintf(buf, sizeof buf, "    %-7s %-22s %4d parameters  CV %.4f +- %.4f mm%s\n", c.form.c_str(), what.c_str(),
                  c.parameters, c.cv_rms, c.cv_se, c.chosen ? "  <- chosen" : "");
    s << buf;
  }
  return s.str();
}

std::string format_described_second_stage_fit(const DescribedSecondStageFit& f) {
  SecondStageFit summary;  // the reference's summary of the same numbers
  summary.candidates = f.candidates;
  summary.n_configurations = f.n_configurations;
  summary.rms_before = f.rms_before;
  summary.rms_after_tables = f.rms_after_tables;
  summary.rms_after = f.rms_after;
  return format_second_stage_fit(summary);
}

namespace {

// second-stage --mechanism DESCRIPTION: the described calibration with its stage.
std::string command_described_second_stage(const CommonOptions& o, const SecondStageCommand& c,
                                           const SecondStageOptions& so) {
  const DescribedModel m = load_described_mechanism(o);
  DescribedCalibration cal = read_described_calibration(c.calibration);
  const DescribedMeasurementTable t = read_described_measurements(m.description(), c.measurements);
  const DescribedSecondStageFit f = fit_described_second_stage(m, cal, t, so, c.calibration);
  cal.second_stage = f.stage;
  write_file_atomic(c.output, described_calibration_to_json(cal));
  return format_described_second_stage_fit(f) + "  wrote " + c.output +
         (cal.second_stage.empty() ? " (no terms chosen: no second_stage key)\n" : " (with its second_stage)\n");
}

}  // namespace

std::string command_second_stage(const CommonOptions& o, const SecondStageCommand& c) {
  if (c.measurements.empty()) throw Error("second-stage: a measurement file is required");
  if (c.calibration.empty()) throw Error("second-stage: a calibration file (--calibration) is required");
  if (c.output.empty()) throw Error("second-stage: an output file (-o) is required");
  const SecondStageOptions so = second_stage_options(c);
  if (is_description(o.mechanism)) return command_described_second_stage(o, c, so);
  Calibration cal = read_calibration(c.calibration);
  const Mechanism m = !o.mechanism.empty()          ? Mechanism::from_file(o.mechanism)
                      : !cal.mechanism_json.empty() ? Mechanism::from_json(cal.mechanism_json, c.calibration + ": mechanism")
                                                    : Mechanism::reference();
  const MeasurementTable t = read_measurements(c.measurements);
  const SecondStageFit f = fit_second_stage(m, cal, t, so);
  cal.second_stage = f.stage;
  write_file_atomic(c.output, calibration_to_json(cal));
  return format_second_stage_fit(f) + "  wrote " + c.output + (cal.second_stage.empty() ? " (no terms chosen: version 1)\n" : " (version 2)\n");
}

}  // namespace pdcal
