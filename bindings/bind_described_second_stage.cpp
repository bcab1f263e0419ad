// The second compensation stage of a described mechanism (pdcal/described_second_stage_fit.hpp):
// DescribedMechanism.second_stage, as `pdcal second-stage --mechanism DESCRIPTION`.
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "app/commands_second_stage.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

py::dict second_stage_dict(const DescribedModel& d, const std::string& measurements, const std::string& calibration,
                           const std::string& forms, int folds, int max_degree) {
  SecondStageCommand c;
  c.forms = forms;
  c.folds = folds;
  c.max_degree = max_degree;
  const SecondStageOptions o = second_stage_options(c);
  const bool cal_text = calibration.find('{') != std::string::npos;
  DescribedCalibration cal = cal_text ? described_calibration_from_json(calibration, "<calibration>")
                                      : read_described_calibration(calibration);
  const DescribedMeasurementTable t = measurements.find('\n') != std::string::npos
                                          ? parse_described_measurements(d.description(), measurements, "<measurements>")
                                          : read_described_measurements(d.description(), measurements);
  const DescribedSecondStageFit f = fit_described_second_stage(d, cal, t, o, cal_text ? "<calibration>" : calibration);
  cal.second_stage = f.stage;
  using namespace pybind11::literals;
  py::list cands;
  for (const CvCandidate& k : f.candidates)
    cands.append(py::dict("form"_a = k.form, "size"_a = k.size, "backlash"_a = k.backlash, "parameters"_a = k.parameters,
                          "cv_rms_mm"_a = k.cv_rms, "cv_se_mm"_a = k.cv_se, "chosen"_a = k.chosen));
  py::list tables;
  for (const ActuatorTable& a : f.stage.tables)
    tables.append(py::dict("position"_a = a.position_mm, "error"_a = a.error_mm, "backlash"_a = a.backlash_mm));
  return py::dict("calibration"_a = described_calibration_to_json(cal), "n_configurations"_a = f.n_configurations,
                  "rms_before_mm"_a = f.rms_before, "rms_after_tables_mm"_a = f.rms_after_tables,
                  "rms_after_mm"_a = f.rms_after, "tables"_a = tables, "field_degree"_a = f.stage.field.empty() ? -1 : f.stage.field.degree,
                  "candidates"_a = cands, "summary"_a = format_described_second_stage_fit(f));
}

void BindDescribedSecondStage(py::module_& m) {
  auto cls = py::reinterpret_borrow<py::class_<DescribedModel>>(m.attr("DescribedMechanism"));
  cls.def("second_stage", &second_stage_dict, py::arg("measurements"), py::arg("calibration"),
          py::arg("forms") = "tables,field", py::arg("folds") = SecondStageOptions{}.folds,
          py::arg("max_degree") = SecondStageOptions{}.max_degree,
          "The second compensation stage, as `pdcal second-stage --mechanism`: per actuated joint an error table "
          "(nodes and a lost motion), a residual field over the commanded coordinates, sizes by k-fold "
          "cross-validation with the one-standard-error rule, on what the described calibration (a path or its JSON "
          "text) leaves of the measurements (a CSV path or its text). A dict: calibration (the file's JSON text with "
          "its second_stage), n_configurations, rms_before_mm, rms_after_tables_mm, rms_after_mm (weighted, in "
          "sample), tables (per actuator position, error, backlash; engine units), field_degree (-1: none), "
          "candidates and summary.");
}

pdcal_py::Register reg(16, &BindDescribedSecondStage);
}  // namespace
