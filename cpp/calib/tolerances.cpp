// The tolerances file (format pdcal-tolerances) and the names of the parameter sets
// (pdcal/identification.hpp): readers of outside data, without Ceres.
#include <nlohmann/json.hpp>

#include "calib/tolerances_document.hpp"
#include "core/json.hpp"
#include "pdcal/identification.hpp"

namespace pdcal {

using json = nlohmann::ordered_json;

std::string to_string(ParameterSet f) {
  return f == ParameterSet::Paper ? "paper" : f == ParameterSet::Physical ? "physical" : "auto";
}
ParameterSet parameter_set_from_string(const std::string& s) {
  if (s == "auto") return ParameterSet::Auto;
  if (s == "physical") return ParameterSet::Physical;
  if (s == "paper") return ParameterSet::Paper;
  throw Error("parameter set (--fit) '" + s + "': expected auto, physical or paper");
}
ParameterSet effective_fit(ParameterSet f, IdentifyMethod m) {
  if (f != ParameterSet::Auto) return f;
  return m == IdentifyMethod::Bundle ? ParameterSet::Physical : ParameterSet::Paper;
}
std::vector<int> paper_model_only_errors() { return {err::tx, err::tz, err::x0, err::z0, err::c0}; }

namespace {

// One section of the tolerances file as an error vector (the errors file's rules for keys).
ErrorVector section(const json& j, const std::string& key, const std::string& source) {
  if (!j.contains(key)) return ErrorVector::Zero();
  if (!j[key].is_object()) throw Error(source + ": key '" + key + "': expected an object");
  json wrapped;
  wrapped["errors"] = j[key];
  try {
    return errors_from_json(wrapped.dump(), source);
  } catch (const Error& e) {
    std::string msg = e.what();
    const std::string from = "'errors.";
    const auto at = msg.find(from);
    if (at != std::string::npos) msg.replace(at, from.size(), "'" + key + ".");
    throw Error(msg);
  }
}

}  // namespace

json detail::tolerances_document(const std::string& text, const std::string& source) {
  json j = parse_json(text, source);
  if (!j.is_object() || !j.contains("format") || j["format"] != "pdcal-tolerances")
    throw Error(source + ": key 'format': expected \"pdcal-tolerances\"");
  if (!j.contains("version") || j["version"] != 1) throw Error(source + ": key 'version': expected 1");
  if (!j.contains("tolerances")) throw Error(source + ": missing key 'tolerances'");
  return j;
}

ErrorPrior tolerances_from_json(const std::string& text, const std::string& source) {
  const json j = detail::tolerances_document(text, source);
  ErrorPrior p;
  p.source = source;
  p.sigma = section(j, "tolerances", source);
  p.mean = section(j, "mean", source);
  for (int i = 0; i < kNumErrors; ++i)
    if (p.sigma[i] < 0) throw Error(source + ": key 'tolerances." + error_key(i) + "': must not be negative");
  if (p.empty()) throw Error(source + ": key 'tolerances': no positive tolerance given");
  return p;
}

ErrorPrior read_tolerances(const std::string& path) { return tolerances_from_json(read_file(path), path); }

}  // namespace pdcal
