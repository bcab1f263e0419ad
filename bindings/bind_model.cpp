// Identifiability analysis and the validation of the error model (model.py wraps these).
#include <pybind11/eigen.h>
#include <pybind11/stl.h>

#include "app/commands_model.hpp"
#include "pdcal/identifiability.hpp"
#include "core/table.hpp"
#include "pdcal/validation.hpp"
#include "model/validation_table.hpp"
#include "registry.hpp"

namespace py = pybind11;
using namespace pdcal;

namespace {

py::dict result_dict(const IdentifiabilityResult& r) {
  py::dict d;
  d["n_rows"] = r.n_rows;
  d["n_columns"] = r.n_columns;
  d["column_names"] = r.column_names;
  d["scaling"] = r.scaling;
  d["column_scales"] = r.column_scales;
  d["column_norms"] = r.column_norms;
  d["rank"] = r.rank;
  d["r_diagonal"] = r.r_diagonal;
  d["r_relative"] = r.r_relative;
  d["zero_diagonal_columns"] = r.zero_diagonal_columns;
  d["zero_columns"] = r.zero_columns;
  d["redundant_indices"] = r.redundant_indices;
  d["identifiable_indices"] = r.identifiable_indices;
  d["redundant"] = r.redundant;
  d["identifiable"] = r.identifiable;
  d["relative_tolerance"] = r.relative_tolerance;
  d["tolerance"] = r.tolerance;
  d["qr_smallest_kept"] = r.qr_smallest_kept;
  d["qr_largest_dropped"] = r.qr_largest_dropped;
  d["pivoted_rank"] = r.pivoted_rank;
  d["pivot_order"] = r.pivot_order;
  d["pivoted_diagonal"] = r.pivoted_diagonal;
  d["singular_values"] = r.singular_values;
  d["svd_rank"] = r.svd_rank;
  d["svd_tolerance"] = r.svd_tolerance;
  d["gap"] = r.gap;
  d["condition_number"] = r.condition_number;
  d["text"] = r.summary();
  return d;
}

IdentifiabilityOptions analysis_options(const std::string& scaling, const std::vector<double>& sizes, double rtol) {
  IdentifiabilityOptions o;
  o.scaling = column_scaling_from_string(scaling);
  o.expected_sizes = sizes;
  o.relative_tolerance = rtol;
  return o;
}

py::dict validation_dict(const ValidationResult& r) {
  py::dict d;
  d["model"] = r.model;
  d["seed"] = r.seed;
  d["errors"] = Eigen::VectorXd(r.errors);
  py::list cases;
  for (const auto& c : r.cases) {
    py::dict cd;
    cd["name"] = c.name;
    cd["description"] = c.description;
    cd["machine"] = c.machine;
    cd["linear_model"] = c.linear;
    cd["max_dp_percent"] = c.max_dp_percent;
    cd["max_dOmega_percent"] = c.max_dOmega_percent;
    py::list poses;
    for (const auto& p : c.per_pose) {
      py::dict pd;
      pd["pose"] = p.pose;
      pd["alpha"] = p.alpha;
      pd["beta"] = p.beta;
      pd["dp_deviation"] = p.dp_deviation;
      pd["dp_percent"] = p.dp_percent;
      pd["dOmega_deviation"] = p.dOmega_deviation;
      pd["dOmega_percent"] = p.dOmega_percent;
      pd["dp_vector_deviation"] = p.dp_vector_deviation;
      pd["dOmega_vector_deviation"] = p.dOmega_vector_deviation;
      poses.append(pd);
    }
    cd["per_pose"] = poses;
    const Table t = validation_case_table(c);
    cd["columns"] = t.columns;
    cd["table"] = t.data;
    cd["csv"] = format_table(t);
    cases.append(cd);
  }
  d["cases"] = cases;
  d["text"] = r.summary();
  d["json"] = validation_to_json(r);
  return d;
}

CommonOptions common(const std::string& mechanism, const std::string& model, int threads) {
  CommonOptions o;
  o.mechanism = mechanism;
  o.model = model;
  o.threads = threads;
  return o;
}

void BindModel(py::module_& m) {
  m.def("analyze_identifiability",
        [](const Eigen::MatrixXd& H, const std::vector<std::string>& names, const std::string& scaling,
           const std::vector<double>& sizes, double rtol) {
          const IdentifiabilityOptions o = analysis_options(scaling, sizes, rtol);
          IdentifiabilityResult r;
          {
            py::gil_scoped_release nogil;
            r = analyze_identifiability(H, names, o);
          }
          return result_dict(r);
        },
        py::arg("H"), py::arg("column_names"), py::arg("scaling") = "none",
        py::arg("expected_sizes") = std::vector<double>{}, py::arg("relative_tolerance") = 0.0,
        "Plain QR (given order), pivoted QR and SVD of a stacked Jacobian.");
  m.def("random_grid_poses", &random_grid_poses, py::arg("mechanism"), py::arg("n"), py::arg("seed"));
  m.def("paper_reordered_names", &paper_reordered_names);
  m.def("column_order_from_names", &column_order_from_names, py::arg("order"), py::arg("names"));
  m.def("model_identifiability",
        [](const Mechanism& mech, const MatrixXdR& poses, const std::string& model, const std::string& method,
           const std::vector<std::string>& order, const std::string& scaling, const std::vector<double>& sizes,
           double rtol, int threads) {
          ModelIdentifiabilityOptions o;
          o.model = structural_model_from_string(model);
          if (method != "auto" && method != "paper" && method != "exact")
            throw Error("method: unknown value '" + method + "' (expected auto, paper or exact)");
          o.method = method;
          o.order = order;
          o.analysis = analysis_options(scaling, sizes, rtol);
          o.threads = threads;
          ModelIdentifiability r;
          {
            py::gil_scoped_release nogil;
            r = model_identifiability(mech, poses, o);
          }
          py::dict d = result_dict(r.result);
          d["model"] = r.model;
          d["method"] = r.method;
          d["n_configurations"] = r.n_configurations;
          d["order"] = r.order;
          d["json"] = identifiability_to_json(r);
          return d;
        },
        py::arg("mechanism"), py::arg("poses"), py::arg("model") = "paper", py::arg("method") = "auto",
        py::arg("order") = std::vector<std::string>{}, py::arg("scaling") = "none",
        py::arg("expected_sizes") = std::vector<double>{}, py::arg("relative_tolerance") = 0.0,
        py::arg("threads") = 0);
  m.def("command_identifiability",
        [](const std::string& mechanism, const std::string& model, int threads, int n, unsigned seed,
           const std::string& configurations, const std::string& order, const std::string& scaling,
           const std::string& method, double rtol, const std::string& output) {
          IdentifiabilityArgs a;
          a.n = n;
          a.seed = seed;
          a.configurations = configurations;
          a.order = order;
          a.scaling = scaling;
          a.method = method;
          a.relative_tolerance = rtol;
          a.output = output;
          py::gil_scoped_release nogil;
          return command_identifiability(common(mechanism, model, threads), a);
        },
        py::arg("mechanism"), py::arg("model"), py::arg("threads"), py::arg("n"), py::arg("seed"),
        py::arg("configurations"), py::arg("order"), py::arg("scaling"), py::arg("method"),
        py::arg("relative_tolerance"), py::arg("output"));
  m.def("validate_model",
        [](const Mechanism& mech, const std::string& model, unsigned seed, double length_mm, double angle_deg,
           int threads) {
          ValidationOptions o;
          o.model = structural_model_from_string(model);
          o.seed = seed;
          if (!(length_mm > 0) || !(angle_deg > 0)) throw Error("validate-model: error ranges must be > 0");
          o.length_mm = length_mm;
          o.angle_deg = angle_deg;
          o.threads = threads;
          ValidationResult r;
          {
            py::gil_scoped_release nogil;
            r = validate_model(mech, o);
          }
          return validation_dict(r);
        },
        py::arg("mechanism"), py::arg("model") = "paper", py::arg("seed") = 1, py::arg("length_mm") = 0.2,
        py::arg("angle_deg") = 0.02, py::arg("threads") = 0);
  m.def("command_validate_model",
        [](const std::string& mechanism, const std::string& model, int threads, unsigned seed,
           const std::string& out_dir) {
          py::gil_scoped_release nogil;
          return command_validate_model(common(mechanism, model, threads), seed, out_dir);
        },
        py::arg("mechanism"), py::arg("model"), py::arg("threads"), py::arg("seed"), py::arg("out_dir"));
}
pdcal_py::Register reg(30, &BindModel);
}  // namespace
