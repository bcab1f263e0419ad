#include "app/commands_model.hpp"

#include <filesystem>
#include <sstream>

#include "core/table.hpp"

namespace pdcal {

std::vector<std::string> parse_name_list(const std::string& s, const std::string& what) {
  std::vector<std::string> names;
  if (s.empty()) return names;
  std::stringstream ss(s);
  std::string item;
  int k = 0;
  while (std::getline(ss, item, ',')) {
    ++k;
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    if (b == std::string::npos) throw Error(what + ": empty name at position " + std::to_string(k));
    names.push_back(item.substr(b, e - b + 1));
  }
  if (!s.empty() && s.back() == ',') throw Error(what + ": empty name at position " + std::to_string(k + 1));
  return names;
}

namespace {

// --error-set names a description's error set: an Error with the reference mechanism.
void refuse_error_set(const std::string& set) {
  if (!set.empty())
    throw Error("--error-set " + set + ": error sets belong to a described mechanism (--mechanism FILE.urdf or " +
                "a shipped name); the reference mechanism has its 44 errors");
}

}  // namespace

ModelIdentifiability run_identifiability(const CommonOptions& o, const IdentifiabilityArgs& a) {
  refuse_error_set(a.error_set);
  if (!a.prior.empty())
    throw Error("--prior " + a.prior + ": identifiability takes a prior on a described mechanism's generic errors; the "
                "reference mechanism's prior goes to identify --prior");
  const Mechanism m = load_mechanism(o);
  ModelIdentifiabilityOptions mo;
  mo.model = structural_model_from_string(o.model);
  mo.threads = o.threads;
  if (a.method != "auto" && a.method != "paper" && a.method != "exact")
    throw Error("method: unknown value '" + a.method + "' (expected auto, paper or exact)");
  mo.method = a.method;
  mo.order = a.order == "paper-reordered" ? paper_reordered_names() : parse_name_list(a.order, "order");
  // Check the names before any work, so that the message names the flag.
  column_order_from_names(mo.order, error_names());
  mo.analysis.scaling = column_scaling_from_string(a.scaling);
  if (a.relative_tolerance < 0) throw Error("tolerance: must be >= 0");
  mo.analysis.relative_tolerance = a.relative_tolerance;
  MatrixXdR poses;
  if (!a.configurations.empty()) {
    const Table t = read_table(a.configurations);
    poses = table_columns(t, pose5_columns());
    if (poses.rows() < 1) throw Error(a.configurations + ": no configurations");
    for (int i = 0; i < poses.rows(); ++i)
      if (!poses.row(i).allFinite())
        throw Error(a.configurations + ": row " + std::to_string(i + 1) + ": non-finite value");
  } else {
    poses = random_grid_poses(m, a.n, a.seed);
  }
  try {
    return model_identifiability(m, poses, mo);
  } catch (const Error& e) {
    if (a.configurations.empty()) throw;
    throw Error(a.configurations + ": " + e.what());
  }
}

DescribedIdentifiability run_described_identifiability(const CommonOptions& o, const IdentifiabilityArgs& a) {
  if (a.method != "auto") throw Error("--method " + a.method + ": the reference mechanism's (a description has one Jacobian)");
  const DescribedModel m = load_described_mechanism(o);
  DescribedIdentifiabilityOptions d;
  d.error_set = a.error_set.empty() ? "full" : a.error_set;
  d.n = a.n;
  d.seed = a.seed;
  d.order = parse_name_list(a.order, "order");
  d.analysis.scaling = column_scaling_from_string(a.scaling);
  if (a.relative_tolerance < 0) throw Error("tolerance: must be >= 0");
  d.analysis.relative_tolerance = a.relative_tolerance;
  if (!a.prior.empty()) {
    d.prior_sigma = read_described_tolerances(m.description(), a.prior).sigma;
    d.prior_source = a.prior;
  }
  if (!a.configurations.empty()) {
    std::vector<std::string> cols;
    for (int c : m.description().commanded) cols.push_back(pose_column(c));
    const Table t = read_table(a.configurations);
    d.poses = table_columns(t, cols);  // *_deg columns in radians
    if (d.poses.rows() < 1) throw Error(a.configurations + ": no configurations");
    if (!d.poses.allFinite()) throw Error(a.configurations + ": non-finite value");
  }
  try {
    return described_identifiability(m, d);
  } catch (const Error& e) {
    if (a.configurations.empty() || std::string(e.what()).rfind("configurations:", 0) != 0) throw;
    throw Error(a.configurations + ": " + e.what());
  }
}

std::string command_identifiability(const CommonOptions& o, const IdentifiabilityArgs& a) {
  if (is_description(o.mechanism)) {
    const DescribedIdentifiability r = run_described_identifiability(o, a);
    if (!a.output.empty()) write_file_atomic(a.output, described_identifiability_to_json(r));
    return described_identifiability_summary(r);
  }
  const ModelIdentifiability r = run_identifiability(o, a);
  std::ostringstream out;
  out << "identifiability: model " << r.model << ", " << r.method << " Jacobian, " << r.n_configurations
      << " configurations, scaling " << r.result.scaling << "\n";
  out << r.result.summary();
  if (!a.output.empty()) write_file_atomic(a.output, identifiability_to_json(r));
  return out.str();
}

ValidationResult run_validate_model(const CommonOptions& o, unsigned seed) {
  ValidationOptions vo;
  vo.model = structural_model_from_string(o.model);
  vo.seed = seed;
  vo.threads = o.threads;
  return validate_model(load_mechanism(o), vo);
}

namespace {

std::filesystem::path output_directory(const std::string& out_dir) {
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) throw Error(out_dir + ": cannot create the directory (" + ec.message() + ")");
  return std::filesystem::path(out_dir);
}

std::string command_described_validate_model(const CommonOptions& o, const ValidateModelArgs& a) {
  DescribedValidationOptions vo;
  vo.seed = a.seed;
  vo.n = a.n;
  if (!a.error_set.empty()) vo.error_set = a.error_set;
  const DescribedValidation v = validate_described_model(load_described_mechanism(o), vo);
  std::string text = described_validation_summary(v);
  if (!a.out.empty()) {
    const std::filesystem::path dir = output_directory(a.out);
    write_file_atomic((dir / "validation.json").string(), described_validation_to_json(v));
    write_file_atomic((dir / "validation_described.csv").string(), described_validation_csv(v));
    text += "wrote " + (dir / "validation.json").string() + " and validation_described.csv\n";
  }
  return text;
}

}  // namespace

std::string command_validate_model(const CommonOptions& o, const ValidateModelArgs& a) {
  if (is_description(o.mechanism)) return command_described_validate_model(o, a);
  refuse_error_set(a.error_set);
  const ValidationResult r = run_validate_model(o, a.seed);
  std::string text = r.summary();
  if (!a.out.empty()) {
    const std::filesystem::path dir = output_directory(a.out);
    write_file_atomic((dir / "validation.json").string(), validation_to_json(r));
    for (const auto& c : r.cases) write_file_atomic((dir / ("validation_" + c.name + ".csv")).string(), validation_case_csv(c));
    text += "wrote " + (dir / "validation.json").string() + " and validation_<case>.csv\n";
  }
  return text;
}

}  // namespace pdcal
