// The readers of outside data on the inputs the fuzzers found (tests/fuzz, docs/fuzzing.md):
// each gives a pdcal::Error naming the file, never another exception or a non-finite number.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <map>
#include <string>

#include "core/table.hpp"
#include "pdcal/calibration.hpp"
#include "pdcal/identification.hpp"
#include "pdcal/import_points.hpp"
#include "pdcal/nongeometric.hpp"
#include "pdcal/measurement.hpp"
#include "pdcal/mechanism.hpp"

using namespace pdcal;

namespace {
// The message of the pdcal::Error that reader(text, source) throws ("" when it does not throw).
std::string error_of(const std::function<void(const std::string&, const std::string&)>& reader,
                     const std::string& text, const std::string& source) {
  try {
    reader(text, source);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}
using Reader = std::function<void(const std::string&, const std::string&)>;
const std::map<std::string, Reader>& readers() {
  static const std::map<std::string, Reader> r{
      {"measurements", [](const std::string& t, const std::string& s) { parse_measurements(t, s); }},
      {"poses", [](const std::string& t, const std::string& s) { table_columns(parse_table(t, s), pose5_columns()); }},
      {"actuators", [](const std::string& t, const std::string& s) { table_columns(parse_table(t, s), q_columns()); }},
      {"targets",
       [](const std::string& t, const std::string& s) { table_columns(parse_table(t, s), tool_target_columns()); }},
      {"plan", [](const std::string& t, const std::string& s) { table_columns(parse_table(t, s), pose5_columns()); }},
      {"mechanism", [](const std::string& t, const std::string& s) { Mechanism::from_json(t, s); }},
      {"errors", [](const std::string& t, const std::string& s) { EXPECT_TRUE(errors_from_json(t, s).allFinite()); }},
      {"calibration", [](const std::string& t, const std::string& s) { calibration_from_json(t, s); }},
      {"tolerances", [](const std::string& t, const std::string& s) { tolerances_from_json(t, s); }},
      {"nongeometric", [](const std::string& t, const std::string& s) { nongeometric_from_json(t, s); }},
      {"points",
       [](const std::string& t, const std::string& s) {
         const std::string plan =
             "x_mm,y_mm,z_mm,alpha_deg,beta_deg,g1_mm,g2_mm,g3_mm,g4_mm,g5_mm,drift_check\n"
             "0,0,700,0,0,200,460,460,237,237,1\n10,-20,690,5,-5,201,455,462,236,238,0\n"
             "-30,25,710,-8,6,199,465,457,238,236,0\n";
         ImportPointsOptions o;
         o.allow_missing = true;
         import_points(t, s, plan, "plan.csv", o);
       }},
  };
  return r;
}
}  // namespace

// Every file of the fuzz corpora (seeds and findings) through its reader: a result or a
// pdcal::Error naming the file; any other exception fails the test.
TEST(Readers, FuzzCorporaGiveAResultOrAnErrorNamingTheFile) {
  const std::filesystem::path root = std::filesystem::path(PDCAL_SOURCE_DIR) / "tests" / "fuzz" / "corpus";
  int files = 0;
  for (const auto& [name, reader] : readers()) {
    ASSERT_TRUE(std::filesystem::is_directory(root / name)) << root / name;
    for (const auto& f : std::filesystem::directory_iterator(root / name)) {
      const std::string path = f.path().string();
      std::string err;
      try {
        err = error_of(reader, read_file(path), path);
      } catch (const std::exception& e) {
        ADD_FAILURE() << path << ": an exception other than pdcal::Error: " << e.what();
        continue;
      }
      if (!err.empty()) {
        EXPECT_NE(err.find(path), std::string::npos) << err;
      }
      ++files;
    }
  }
  EXPECT_GT(files, 20);
}

// Issue 14: a number out of the range of a double in an errors file was nlohmann's
// out_of_range.406 (exit 1 from the Python CLI); now an error naming the file and the place.
TEST(Readers, ErrorsFileWithANumberOutOfRange) {
  const std::string err = error_of(readers().at("errors"), "{\"errors\": {\n  \"g1_mm\": 0.011e9999}}", "E.json");
  EXPECT_NE(err.find("E.json: malformed JSON at line 2, column 12"), std::string::npos) << err;
  EXPECT_NE(err.find("0.011e9999"), std::string::npos) << err;
  const std::string m = error_of(readers().at("mechanism"), "[1e400]", "M.json");
  EXPECT_NE(m.find("M.json: malformed JSON at line 1, column 2"), std::string::npos) << m;
}

// A tolerances file whose format is not a string (nlohmann's value() would throw type_error).
TEST(Readers, TolerancesFormatNotAString) {
  const std::string err = error_of(readers().at("tolerances"), R"({"format": 1, "version": 1, "tolerances": {}})", "T.json");
  EXPECT_NE(err.find("T.json: key 'format': expected \"pdcal-tolerances\""), std::string::npos) << err;
}

// Nesting deeper than kMaxJsonDepth: a calibration's options or mechanism nested 200,000 deep
// overflowed the stack (nlohmann's dump recurses) or took gigabytes (dump with indentation).
TEST(Readers, JsonNestedTooDeep) {
  const std::string deep = std::string(200000, '[') + std::string(200000, ']');
  const std::string cal = read_file(std::string(PDCAL_SOURCE_DIR) + "/tests/fuzz/corpus/calibration/small.json");
  const std::string with_options = cal.substr(0, cal.rfind('}')) + ", \"provenance\": {\"options\": " + deep + "}}";
  const std::string err = error_of(readers().at("calibration"), with_options, "C.json");
  EXPECT_NE(err.find("C.json: malformed JSON: nesting deeper than 64 levels"), std::string::npos) << err;
  EXPECT_NE(error_of(readers().at("errors"), "{\"errors\": " + deep + "}", "E.json").find("E.json: malformed JSON"),
            std::string::npos);
}

// A workspace count past the largest grid was cast to int (undefined behaviour) and the grid's
// size overflowed.
TEST(Readers, MechanismWorkspaceCountTooLarge) {
  const std::string mech = read_file(std::string(PDCAL_SOURCE_DIR) + "/tests/fuzz/corpus/mechanism/reference.json");
  const std::string count = mech.substr(0, mech.find("\"x_mm\"")) + "\"x_mm\": [-100, 100, 1e10]" +
                            mech.substr(mech.find(']', mech.find("\"x_mm\"")) + 1);
  const std::string err = error_of(readers().at("mechanism"), count, "M.json");
  EXPECT_NE(err.find("M.json: key 'workspace.x_mm': the count must not exceed 100000000"), std::string::npos) << err;
}

// A header without data rows: the columns of no rows were Eigen blocks of a null pointer.
TEST(Readers, TableWithoutRows) {
  const Table t = parse_table("x_mm,y_mm,z_mm,alpha_deg,beta_deg\n", "P.csv");
  EXPECT_EQ(table_columns(t, pose5_columns()).rows(), 0);
}

// A section that is not an object ("tool": "reference"): nlohmann's invalid_iterator.207 escaped
// from the check of its keys.
TEST(Readers, MechanismSectionNotAnObject) {
  const std::string f = std::string(PDCAL_SOURCE_DIR) + "/tests/fuzz/corpus/mechanism/finding-tool-not-an-object.json";
  const std::string err = error_of(readers().at("mechanism"), read_file(f), "M.json");
  EXPECT_NE(err.find("M.json: key 'tool': expected an object"), std::string::npos) << err;
}

// A key holding a newline ("actm-\nu332uator_limits_mm", a JSON escape) made a message of two
// lines; every pdcal::Error now writes control characters as escapes.
TEST(Readers, ErrorMessagesAreOneLine) {
  const std::string f = std::string(PDCAL_SOURCE_DIR) + "/tests/fuzz/corpus/mechanism/finding-key-with-a-newline.json";
  const std::string err = error_of(readers().at("mechanism"), read_file(f), "M.json");
  EXPECT_NE(err.find("M.json: unknown key 'actm-\\nu332uator_limits_mm'"), std::string::npos) << err;
  const std::string csv = error_of(readers().at("poses"), "x_mm\n1\r2\x01\n", "P.csv");
  EXPECT_NE(csv.find("P.csv:2: column x_mm: '1\\r2\\x01' is not a number"), std::string::npos) << csv;
  EXPECT_EQ(std::string(Error("a\nb\tc").what()), "a\\nb\\tc");
}
