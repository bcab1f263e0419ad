// Identification of the geometric errors from laser-tracker measurements.
//
// Frames. The tracker measures reflector points in its own frame. The base frame {O1'} of a
// calibration is defined by its registration: x_base = T x_tracker with T the SVD fit of the
// measured tool positions of the identification set to their nominal positions (paper Eq. 39;
// the nominal tool pose of a configuration is the tool pose of nominal FK at its commands,
// i.e. its target). The errors x0..c0 then say where the model frame {O1} lies in that
// registered frame. paper-linear and linear identify the errors in this frame with T fixed.
// The bundle frees T: the base errors are then the same unknown as T (exactly: both move
// every point rigidly), so they are held at the linear values, which keeps the base frame
// the registered one up to the (small) correction the bundle gives T; whatever else the
// identifiability analysis of the problem as posed finds redundant is held fixed as well.
//
// Weights of the pose-level rows (linear). A tool pose comes from the three reflector points
// (triangle_frame); each point coordinate carries sigma = a + b*distance. The position (the
// centroid) then has sigma/sqrt(3) per coordinate; the orientation is fixed by two directions:
// r_x = (M2 - M3)/|M2 - M3| (its transverse noise sigma*sqrt(2)/|M2 - M3|) and the median
// M1 - (M2 + M3)/2 (transverse noise sigma*sqrt(3/2)/(1.5 r) = sigma*sqrt(2)/|M2 - M3| for the
// equilateral layout): every rotation axis gets sigma_theta = sigma*sqrt(2)/|M2 - M3|
// (1.7e-4 rad = 0.0097 deg for 16.5 um and the 138.6 mm side). Averaging n repeats divides
// both by sqrt(n). Orientation residuals are rotation vectors log(R_measured R_model^T) in
// the base frame, whose Jacobian is exact_sensitivity's dTheta.
#include "pdcal/identification.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <sstream>

#include "pdcal/identifiability.hpp"
#include "core/parallel.hpp"

#ifndef PDCAL_VERSION
#define PDCAL_VERSION "unknown"
#endif

namespace pdcal {

using json = nlohmann::ordered_json;

// ---- names -------------------------------------------------------------------------------
std::string to_string(IdentifyMethod m) {
  switch (m) {
    case IdentifyMethod::PaperLinear: return "paper-linear";
    case IdentifyMethod::Linear: return "linear";
    case IdentifyMethod::Bundle: return "bundle";
  }
  return "bundle";
}
IdentifyMethod identify_method_from_string(const std::string& s) {
  if (s == "paper-linear") return IdentifyMethod::PaperLinear;
  if (s == "linear") return IdentifyMethod::Linear;
  if (s == "bundle") return IdentifyMethod::Bundle;
  throw Error("identification method '" + s + "': expected paper-linear, linear or bundle");
}

// ---- SHA-256 (FIPS 180-4) ------------------------------------------------------------------
std::string sha256_hex(const std::string& bytes) {
  static const uint32_t K[64] = {
      0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
      0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
      0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
      0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
      0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
      0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
      0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
      0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};
  uint32_t h[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
  std::string msg = bytes;
  const uint64_t bitlen = static_cast<uint64_t>(bytes.size()) * 8u;
  msg.push_back(static_cast<char>(0x80));
  while (msg.size() % 64 != 56) msg.push_back('\0');
  for (int i = 7; i >= 0; --i) msg.push_back(static_cast<char>((bitlen >> (8 * i)) & 0xffu));
  auto rotr = [](uint32_t x, int n) { return (x >> n) | (x << (32 - n)); };
  for (std::size_t off = 0; off < msg.size(); off += 64) {
    uint32_t w[64];
    for (int i = 0; i < 16; ++i) {
      w[i] = 0;
      for (int k = 0; k < 4; ++k) w[i] = (w[i] << 8) | static_cast<unsigned char>(msg[off + 4 * i + k]);
    }
    for (int i = 16; i < 64; ++i) {
      uint32_t s0 = rotr(w[i - 15], 7) ^ rotr(w[i - 15], 18) ^ (w[i - 15] >> 3);
      uint32_t s1 = rotr(w[i - 2], 17) ^ rotr(w[i - 2], 19) ^ (w[i - 2] >> 10);
      w[i] = w[i - 16] + s0 + w[i - 7] + s1;
    }
    uint32_t a = h[0], b = h[1], c = h[2], d = h[3], e = h[4], f = h[5], g = h[6], hh = h[7];
    for (int i = 0; i < 64; ++i) {
      uint32_t S1 = rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25);
      uint32_t ch = (e & f) ^ (~e & g);
      uint32_t t1 = hh + S1 + ch + K[i] + w[i];
      uint32_t S0 = rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22);
      uint32_t mj = (a & b) ^ (a & c) ^ (b & c);
      uint32_t t2 = S0 + mj;
      hh = g;
      g = f;
      f = e;
      e = d + t1;
      d = c;
      c = b;
      b = a;
      a = t1 + t2;
    }
    h[0] += a; h[1] += b; h[2] += c; h[3] += d; h[4] += e; h[5] += f; h[6] += g; h[7] += hh;
  }
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (uint32_t v : h)
    for (int i = 7; i >= 0; --i) out.push_back(hex[(v >> (4 * i)) & 0xfu]);
  return out;
}

// ---- helpers shared with the bundle ------------------------------------------------------------
std::vector<int> paper_qr_order() {
  std::vector<int> o;
  for (int i = 0; i < kNumErrors; ++i) o.push_back(i);
  // l2 l3 l4 l5 -> l4 l5 l2 l3 ; l6 l7 l8 l9 -> l8 l9 l6 l7
  o[err::l2] = err::l4;
  o[err::l3] = err::l5;
  o[err::l4] = err::l2;
  o[err::l5] = err::l3;
  o[err::l6] = err::l8;
  o[err::l7] = err::l9;
  o[err::l8] = err::l6;
  o[err::l9] = err::l7;
  return o;
}

Eigen::Matrix<double, 9, 6 + kNumErrors> point_jacobian(const ExactSensitivity& s, const Mat3& layout,
                                                        const Eigen::Isometry3d& base_to_tracker) {
  Eigen::Matrix<double, 9, 6 + kNumErrors> J;
  const Mat3 Rbt = base_to_tracker.linear();
  const Eigen::Matrix<double, 3, kNumErrors> dP = s.dtool.topRows<3>();
  for (int k = 0; k < 3; ++k) {
    const Vec3 RM = s.R * layout.col(k);
    const Vec3 xb = s.P + RM;
    J.block<3, 3>(3 * k, 0) = -skew<double>(Rbt * xb);
    J.block<3, 3>(3 * k, 3) = Mat3::Identity();
    J.block<3, kNumErrors>(3 * k, 6) = Rbt * (dP - skew<double>(RM) * s.dTheta);
  }
  return J;
}

double triangle_angle_sigma(const Mat3& layout, double sigma_mm) {
  const double side = (layout.col(1) - layout.col(2)).norm();
  return sigma_mm * std::sqrt(2.0) / side;
}

namespace {

std::string cfg_name(const std::string& set, int config) { return set + " config " + std::to_string(config); }

// Rank analysis by plain QR (no pivoting) in the given column order, by the identifiability
// area (analyze_identifiability, unit column scaling): a column is redundant when it depends
// linearly on the columns before it.
struct QrRank {
  std::vector<int> redundant;  // column indices of H
  int rank = 0;
};
QrRank qr_redundant(const Eigen::MatrixXd& H, const std::vector<int>& order) {
  Eigen::MatrixXd Hp(H.rows(), static_cast<Eigen::Index>(order.size()));
  std::vector<std::string> names;
  for (std::size_t c = 0; c < order.size(); ++c) {
    Hp.col(static_cast<Eigen::Index>(c)) = H.col(order[c]);
    names.push_back("c" + std::to_string(order[c]));
  }
  IdentifiabilityOptions io;
  io.scaling = ColumnScaling::Unit;
  const IdentifiabilityResult r = analyze_identifiability(Hp, names, io);
  QrRank out;
  out.rank = r.rank;
  for (int i : r.redundant_indices) out.redundant.push_back(order[i]);
  return out;
}

Vec3 rotation_log(const Mat3& R) {
  Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// Generic configurations of the mechanism's grid (deterministic) for the structural rank.
std::vector<std::pair<Vec6, Vec5>> generic_configurations(const Mechanism& m, StructuralModel model, int count) {
  const Nominal& n = m.nominal();
  const Geometry g = make_geometry(n, ErrorVector::Zero());
  std::vector<std::pair<Vec6, Vec5>> out;
  uint64_t state = 0x9E3779B97F4A7C15ull;
  for (int tries = 0; tries < 50 * count && static_cast<int>(out.size()) < count; ++tries) {
    Vec5 pose;
    for (int k = 0; k < 5; ++k) {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      const int idx = static_cast<int>((state >> 33) % static_cast<uint64_t>(std::max(1, n.grid[k].count)));
      pose[k] = n.grid[k].value(idx);
    }
    IkSolution s;
    if (!ik_solve(g, pose, model, &s).ok()) continue;
    Vec6 X;
    X << pose, s.gamma;
    out.push_back({X, s.q});
  }
  return out;
}

// Redundant columns of the generic (structural) problem, cached per mechanism and model.
enum class Level { PoseExact, PosePaper, Point };
std::vector<int> structural_redundant(const Mechanism& m, StructuralModel model, Level level,
                                      const std::vector<int>& order) {
  static std::mutex mu;
  static std::map<std::string, std::vector<int>> cache;
  std::ostringstream key;
  key << m.to_json() << '|' << static_cast<int>(model) << '|' << static_cast<int>(level) << '|';
  for (int c : order) key << c << ',';
  {
    std::lock_guard<std::mutex> lk(mu);
    auto it = cache.find(key.str());
    if (it != cache.end()) return it->second;
  }
  const auto cfgs = generic_configurations(m, model, 60);
  const Nominal& n = m.nominal();
  const Geometry g0 = make_geometry(n, ErrorVector::Zero());
  const int rows_per = level == Level::Point ? 9 : 6;
  const int cols = level == Level::Point ? 6 + kNumErrors : kNumErrors;
  Eigen::MatrixXd H(rows_per * static_cast<int>(cfgs.size()), cols);
  for (std::size_t i = 0; i < cfgs.size(); ++i) {
    const int r0 = rows_per * static_cast<int>(i);
    if (level == Level::PosePaper) {
      H.block(r0, 0, 6, cols) = paper_identification_jacobian(g0, cfgs[i].first, cfgs[i].second);
      continue;
    }
    const ExactSensitivity s = exact_sensitivity(n, ErrorVector::Zero(), cfgs[i].first, cfgs[i].second, model);
    if (level == Level::PoseExact) {
      H.block(r0, 0, 3, cols) = s.dtool.topRows<3>();
      H.block(r0 + 3, 0, 3, cols) = s.dTheta * 100.0;
    } else {
      H.block(r0, 0, 9, cols) = point_jacobian(s, n.reflectors, Eigen::Isometry3d::Identity());
    }
  }
  std::vector<int> red = qr_redundant(H, order).redundant;
  std::sort(red.begin(), red.end());
  std::lock_guard<std::mutex> lk(mu);
  cache[key.str()] = red;
  return red;
}

std::string names_of(const std::vector<int>& idx, int offset = 0) {
  std::string s;
  for (int i : idx) {
    if (!s.empty()) s += ", ";
    const int e = i - offset;
    s += e >= 0 ? std::string(error_table()[e].name) : std::string("tracker pose");
  }
  return s;
}

// Poses measured and predicted, one configuration.
struct Pose {
  Vec3 P = Vec3::Zero();
  Mat3 R = Mat3::Identity();
};
void pose_error(const Pose& measured, const Pose& model, double* dp, double* dom, double* dab) {
  Vec6 a, b;
  a << measured.P, euler_xyz<double>(measured.R);
  b << model.P, euler_xyz<double>(model.R);
  tool_pose_error(a, b, dp, dom, dab);
}

struct Prepared {
  std::vector<ConfigMeasurement> cm;        // identify first, then verify
  std::vector<std::vector<Mat3>> repeats;   // raw points of the used repeats
  std::vector<Vec6> X_nom;                  // nominal FK
  std::vector<Pose> nominal_tool;           // nominal tool pose (base frame) = target
  std::vector<int> id, ver;
};

json options_to_json(const IdentifyOptions& o) {
  json j;
  j["model"] = to_string(o.model);
  j["method"] = to_string(o.method);
  j["tracker_noise"] = {{"a_mm", o.noise.a_mm}, {"b_mm_per_m", o.noise.b_mm_per_m}};
  j["robust_loss"] = o.robust_loss;
  j["robust_scale"] = o.robust_scale;
  j["triangle_tolerance_mm"] = o.triangle_tolerance_mm;
  j["drop_bad_triangles"] = o.drop_bad_triangles;
  j["max_iterations"] = o.max_iterations;
  j["step_tolerance"] = o.step_tolerance;
  j["identify_only"] = o.identify_only;
  j["threads"] = o.threads;
  return j;
}

void validate_options(const IdentifyOptions& o) {
  if (!(o.noise.a_mm > 0) || !std::isfinite(o.noise.a_mm))
    throw Error("option tracker noise a_mm: must be a positive number of mm, got " + format_double(o.noise.a_mm));
  if (!(o.noise.b_mm_per_m >= 0) || !std::isfinite(o.noise.b_mm_per_m))
    throw Error("option tracker noise b_mm_per_m: must be a non-negative number, got " +
                format_double(o.noise.b_mm_per_m));
  if (o.robust_loss != "none" && o.robust_loss != "huber" && o.robust_loss != "cauchy")
    throw Error("option robust_loss '" + o.robust_loss + "': expected none, huber or cauchy");
  if (!(o.robust_scale > 0) || !std::isfinite(o.robust_scale))
    throw Error("option robust_scale: must be a positive number of sigmas, got " + format_double(o.robust_scale));
  if (o.max_iterations < 1) throw Error("option max_iterations: must be at least 1");
  if (!(o.step_tolerance > 0)) throw Error("option step_tolerance: must be positive");
  if (o.threads < 0) throw Error("option threads: must not be negative");
}

void check_table_finite(const MeasurementTable& t) {
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    const MeasurementRow& r = t.rows[i];
    const std::string where = t.source + ":" + (r.line > 0 ? std::to_string(r.line) : "row " + std::to_string(i));
    if (!r.target.allFinite()) throw Error(where + ": target pose is not finite (NaN or inf)");
    if (!r.q.allFinite()) throw Error(where + ": actuator commands are not finite (NaN or inf)");
    if (!r.points.allFinite()) throw Error(where + ": reflector points are not finite (NaN or inf)");
    if (r.set != "identify" && r.set != "verify")
      throw Error(where + ": set '" + r.set + "' is not a set, expected identify or verify");
  }
}

Prepared prepare(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o) {
  if (table.rows.empty()) throw Error(table.source + ": no measurements");
  check_table_finite(table);
  const Nominal& n = m.nominal();
  check_actuator_limits(table, n.q_lo, n.q_hi);
  Prepared p;
  p.cm = average_repeats(table, n.reflectors, o.triangle_tolerance_mm, o.drop_bad_triangles);
  // Raw repeats per configuration, in repeat order, with the checks' verdicts.
  std::map<std::pair<std::string, int>, std::vector<const MeasurementRow*>> groups;
  for (const auto& r : table.rows) groups[{r.set, r.config}].push_back(&r);
  KinematicsOptions ko;
  ko.model = o.model;
  ko.check_limits = false;
  const Kinematics nom(m, ErrorVector::Zero(), ko);
  for (std::size_t i = 0; i < p.cm.size(); ++i) {
    const ConfigMeasurement& c = p.cm[i];
    auto rows = groups[{c.set, c.config}];
    std::stable_sort(rows.begin(), rows.end(),
                     [](const MeasurementRow* a, const MeasurementRow* b) { return a->repeat < b->repeat; });
    std::vector<Mat3> used;
    for (std::size_t k = 0; k < rows.size(); ++k)
      if (k >= c.checks.size() || c.checks[k].ok) used.push_back(rows[k]->points);
    p.repeats.push_back(used);
    Vec6 start;
    start << c.target, 0.0;
    Kinematics::FkResult fk;
    KinStatus st = nom.fk_solve(c.q, &start, &fk);
    if (!st.ok())
      throw Error(table.source + ": " + cfg_name(c.set, c.config) +
                  ": nominal forward kinematics of the commands failed: " + st.message());
    p.X_nom.push_back(fk.X);
    Pose tp;
    Vec6 t6 = nom.tool_pose(fk.X);
    tp.P = t6.head<3>();
    tp.R = rot_xyz(t6[3], t6[4], t6[5]);
    p.nominal_tool.push_back(tp);
    (c.set == "identify" ? p.id : p.ver).push_back(static_cast<int>(i));
  }
  if (p.id.empty()) throw Error(table.source + ": no configurations of set identify");
  return p;
}

Pose measured_in_base(const ConfigMeasurement& c, const Eigen::Isometry3d& T) {
  const Eigen::Isometry3d b = T * c.tool_pose_tracker;
  Pose ps;
  ps.P = b.translation();
  ps.R = b.linear();
  return ps;
}

// The machine with errors e at each configuration: FK (from `starts`), and the sensitivity
// when asked. Multithreaded; the first failure (lowest index) is thrown.
struct MachineEval {
  std::vector<Vec6> X;
  std::vector<ExactSensitivity> s;
};
MachineEval evaluate_machine(const Mechanism& m, const ErrorVector& e, const IdentifyOptions& o, const Prepared& p,
                             const std::vector<int>& which, const std::vector<Vec6>& starts, bool sens,
                             const std::string& what) {
  KinematicsOptions ko;
  ko.model = o.model;
  ko.check_limits = false;
  const Kinematics k(m, e, ko);
  MachineEval out;
  out.X.resize(which.size());
  if (sens) out.s.resize(which.size());
  std::vector<KinStatus> st(which.size());
  parallel_for(which.size(), o.threads, [&](std::size_t j) {
    const ConfigMeasurement& c = p.cm[which[j]];
    Kinematics::FkResult fk;
    st[j] = k.fk_solve(c.q, &starts[j], &fk);
    if (!st[j].ok()) return;
    out.X[j] = fk.X;
    if (sens) out.s[j] = exact_sensitivity(m.nominal(), e, fk.X, c.q, o.model);
  });
  for (std::size_t j = 0; j < which.size(); ++j)
    if (!st[j].ok())
      throw Error(cfg_name(p.cm[which[j]].set, p.cm[which[j]].config) + ": forward kinematics of the " + what +
                  " machine failed: " + st[j].message());
  return out;
}

Pose model_pose(const Mechanism& m, const ErrorVector& e, const Vec6& X) {
  const Geometry g = make_geometry(m.nominal(), e);
  Pose ps;
  tool_pose_in_base(g, X.data(), &ps.P, &ps.R);
  return ps;
}

// Sigma of the pose rows of configuration c (position, angle), from the tracker noise model.
std::pair<double, double> pose_sigmas(const ConfigMeasurement& c, const Mat3& layout, const TrackerNoise& noise) {
  double dist = 0;
  for (int k = 0; k < 3; ++k) dist += c.mean_points.col(k).norm() / 3.0;
  const double sp = noise.sigma(dist);
  const double nrep = std::max(1, c.n_repeats);
  return {sp / std::sqrt(3.0 * nrep), triangle_angle_sigma(layout, sp) / std::sqrt(nrep)};
}

// Free (identifiable) columns: from identify_only, or all minus the redundant ones of the
// data's QR; the data must determine everything the generic problem determines.
std::vector<int> choose_free(const Eigen::MatrixXd& H, const std::vector<int>& order, int offset,
                             const std::vector<int>& structural_red, const IdentifyOptions& o, int n_config,
                             const std::vector<int>& excluded, int* rank) {
  std::vector<int> cols = order;
  if (!o.identify_only.empty()) {
    cols.clear();
    for (int c : order)
      if (c < offset) cols.push_back(c);
    for (const auto& name : o.identify_only) {
      const int idx = error_index(name);
      if (std::find(excluded.begin(), excluded.end(), idx) != excluded.end())
        throw Error("identify_only: error " + name +
                    " cannot be identified with this method (the tracker pose block takes its place)");
      if (std::find(cols.begin(), cols.end(), idx + offset) != cols.end())
        throw Error("identify_only: error " + name + " is listed twice");
      cols.push_back(idx + offset);
    }
  }
  const QrRank qr = qr_redundant(H, cols);
  *rank = qr.rank;
  if (!o.identify_only.empty()) {
    if (!qr.redundant.empty())
      throw Error("identify_only: the " + std::to_string(n_config) +
                  " identification configurations do not determine " + names_of(qr.redundant, offset) +
                  " (rank " + std::to_string(qr.rank) + " of " + std::to_string(cols.size()) + ")");
  } else {
    std::vector<int> extra;
    for (int c : qr.redundant)
      if (!std::binary_search(structural_red.begin(), structural_red.end(), c)) extra.push_back(c);
    if (!extra.empty())
      throw Error("rank-deficient identification: the " + std::to_string(n_config) +
                  " identification configurations give rank " + std::to_string(qr.rank) + " where the model has " +
                  std::to_string(static_cast<int>(cols.size()) - static_cast<int>(structural_red.size())) +
                  " identifiable parameters; they do not determine " + names_of(extra, offset) +
                  " (measure more, or more varied, configurations)");
  }
  std::vector<int> free;
  for (int c : cols)
    if (c >= offset && std::find(qr.redundant.begin(), qr.redundant.end(), c) == qr.redundant.end())
      free.push_back(c - offset);
  for (int x : excluded) free.erase(std::remove(free.begin(), free.end(), x), free.end());
  std::sort(free.begin(), free.end());
  return free;
}

// Column-scaled least squares min |J x - r|; also (J^T J)^-1 through the same factorisation.
Eigen::VectorXd lstsq(const Eigen::MatrixXd& J, const Eigen::VectorXd& r, Eigen::MatrixXd* inv_normal) {
  Eigen::VectorXd scale = J.colwise().norm().transpose();
  for (Eigen::Index i = 0; i < scale.size(); ++i)
    if (!(scale[i] > 0)) scale[i] = 1;
  const Eigen::MatrixXd Js = J * scale.cwiseInverse().asDiagonal();
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(Js);
  Eigen::VectorXd x = qr.solve(r).cwiseQuotient(scale);
  if (inv_normal) {
    const Eigen::MatrixXd Rm = qr.matrixR().topLeftCorner(J.cols(), J.cols()).triangularView<Eigen::Upper>();
    Eigen::MatrixXd Rinv = Rm.triangularView<Eigen::Upper>().solve(Eigen::MatrixXd::Identity(J.cols(), J.cols()));
    Eigen::MatrixXd C = Rinv * Rinv.transpose();  // (Js^T Js)^-1 in the permuted order
    Eigen::MatrixXd Cp = qr.colsPermutation() * C * qr.colsPermutation().transpose();
    *inv_normal = scale.cwiseInverse().asDiagonal() * Cp * scale.cwiseInverse().asDiagonal();
  }
  return x;
}

}  // namespace

// ---- identify ----------------------------------------------------------------------------------
Calibration identify(const Mechanism& m, const MeasurementTable& table, const IdentifyOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  validate_options(o);
  const Nominal& n = m.nominal();
  const Mat3& layout = n.reflectors;
  Prepared p = prepare(m, table, o);
  const int nid = static_cast<int>(p.id.size());

  Calibration cal;
  cal.model = o.model;
  cal.method = to_string(o.method);
  cal.options_json = options_to_json(o).dump();
  cal.mechanism_json = m.to_json();
  {
    // Provenance of a table: SHA-256 of its canonical binary form (per row: set, config,
    // repeat, then target, q, points as IEEE doubles in memory order). The file-level
    // commands replace it with the SHA-256 of the file's bytes.
    std::string bytes;
    bytes.reserve(table.rows.size() * 200);
    for (const auto& r : table.rows) {
      bytes += r.set;
      bytes.push_back('\0');
      bytes.append(reinterpret_cast<const char*>(&r.config), sizeof r.config);
      bytes.append(reinterpret_cast<const char*>(&r.repeat), sizeof r.repeat);
      bytes.append(reinterpret_cast<const char*>(r.target.data()), 5 * sizeof(double));
      bytes.append(reinterpret_cast<const char*>(r.q.data()), 5 * sizeof(double));
      bytes.append(reinterpret_cast<const char*>(r.points.data()), 9 * sizeof(double));
    }
    cal.input_sha256 = sha256_hex(bytes);
  }
  for (const auto& c : p.cm) cal.n_rejected += c.n_rejected;

  // Registration (Eq. 39): measured tool positions (tracker) to nominal ones (base).
  Eigen::Matrix3Xd tp(3, nid), bp(3, nid);
  for (int j = 0; j < nid; ++j) {
    tp.col(j) = p.cm[p.id[j]].tool_pose_tracker.translation();
    bp.col(j) = p.nominal_tool[p.id[j]].P;
  }
  Registration reg;
  try {
    reg = register_points(tp, bp);
  } catch (const Error& e) {
    throw Error(table.source + ": registration of the tracker frame to the base frame: " + e.what());
  }
  cal.registration_rms_mm = reg.rms_mm;
  Eigen::Isometry3d T = reg.T;  // tracker -> base

  // Before: measured (registered) against nominal = target.
  const std::size_t N = p.cm.size();
  auto make_pe = [&]() {
    PoseErrors pe;
    pe.position_mm.resize(N);
    pe.orientation_deg.resize(N);
    pe.alpha_beta_deg.resize(N);
    for (const auto& c : p.cm) {
      pe.set.push_back(c.set);
      pe.config.push_back(c.config);
    }
    return pe;
  };
  cal.before = make_pe();
  cal.repeat_spread_mm.resize(N);
  for (std::size_t i = 0; i < N; ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    pose_error(measured_in_base(p.cm[i], T), p.nominal_tool[i], &cal.before.position_mm[k],
               &cal.before.orientation_deg[k], &cal.before.alpha_beta_deg[k]);
    cal.repeat_spread_mm[k] = p.cm[i].spread_mm;
  }

  // Pose-level data at the nominal machine.
  std::vector<Vec6> Xid(nid);
  for (int j = 0; j < nid; ++j) Xid[j] = p.X_nom[p.id[j]];
  std::vector<Pose> meas(nid);
  std::vector<std::pair<double, double>> sig(nid);
  for (int j = 0; j < nid; ++j) {
    meas[j] = measured_in_base(p.cm[p.id[j]], T);
    sig[j] = pose_sigmas(p.cm[p.id[j]], layout, o.noise);
  }
  const std::vector<int> order = paper_qr_order();
  ErrorVector e = ErrorVector::Zero();
  std::vector<int> free;
  SolverSummary& sum = cal.summary;
  Eigen::MatrixXd bundle_joint_cov;  // bundle: [free errors, pose tangent] (Ceres' quaternion tangent)
  Vec3 bundle_t_old = Vec3::Zero();  // the solved base-to-tracker translation (before the gauge fix)
  sum.method = to_string(o.method);
  Eigen::MatrixXd cov;

  const bool paper_jac = o.method == IdentifyMethod::PaperLinear && o.model == StructuralModel::Paper;
  if (o.method == IdentifyMethod::PaperLinear) {
    // One step of Eq. (36): dE = (J^T J)^-1 J^T dX with the paper's Jacobian at nominal
    // (joint-axes model: the exact Jacobian at nominal), Euler-angle differences.
    const Geometry g0 = make_geometry(n, ErrorVector::Zero());
    Eigen::MatrixXd H(6 * nid, kNumErrors);
    Eigen::VectorXd r(6 * nid), sd(6 * nid);
    std::vector<ExactSensitivity> sens(paper_jac ? 0 : nid);
    parallel_for(static_cast<std::size_t>(nid), o.threads, [&](std::size_t j) {
      if (!paper_jac) sens[j] = exact_sensitivity(n, ErrorVector::Zero(), Xid[j], p.cm[p.id[j]].q, o.model);
    });
    for (int j = 0; j < nid; ++j) {
      const ConfigMeasurement& c = p.cm[p.id[j]];
      H.block(6 * j, 0, 6, kNumErrors) =
          paper_jac ? Eigen::MatrixXd(paper_identification_jacobian(g0, Xid[j], c.q)) : Eigen::MatrixXd(sens[j].dtool);
      const Pose& nt = p.nominal_tool[p.id[j]];
      r.segment<3>(6 * j) = meas[j].P - nt.P;
      r.segment<3>(6 * j + 3) = euler_xyz<double>(meas[j].R) - euler_xyz<double>(nt.R);
      sd.segment<3>(6 * j).setConstant(sig[j].first);
      sd.segment<3>(6 * j + 3).setConstant(sig[j].second);
    }
    const std::vector<int> sred = structural_redundant(m, o.model, paper_jac ? Level::PosePaper : Level::PoseExact, order);
    free = choose_free(H, order, 0, sred, o, nid, {}, &cal.rank);
    Eigen::MatrixXd Jf(6 * nid, free.size());
    for (std::size_t c = 0; c < free.size(); ++c) Jf.col(static_cast<Eigen::Index>(c)) = H.col(free[c]);
    Eigen::MatrixXd inv;
    const Eigen::VectorXd x = lstsq(Jf, r, &inv);
    for (std::size_t c = 0; c < free.size(); ++c) e[free[c]] = x[static_cast<Eigen::Index>(c)];
    // Covariance of this (unweighted) estimator under the noise model: sandwich formula.
    const Eigen::MatrixXd JtS = Jf.transpose() * sd.cwiseAbs2().asDiagonal();
    cov = inv * (JtS * Jf) * inv;
    sum.iterations = 1;
    sum.initial_cost = 0.5 * r.cwiseQuotient(sd).squaredNorm();
    sum.final_cost = 0.5 * (r - Jf * x).cwiseQuotient(sd).squaredNorm();
    sum.termination = "ONE_STEP";
    sum.converged = true;
  } else {
    // Gauss-Newton on the exact model, rows weighted by the noise model.
    std::vector<Vec6> X = Xid;
    double prev_step = 1e300;
    std::vector<ExactSensitivity> s_nominal;  // iteration 0: the nominal machine
    // As the bundle's start, a looser stop: Ceres refines.
    const double tol = o.method == IdentifyMethod::Bundle ? std::max(o.step_tolerance, 1e-4) : o.step_tolerance;
    for (int it = 0; it < o.max_iterations; ++it) {
      MachineEval ev = evaluate_machine(m, e, o, p, p.id, X, true, "identified");
      X = ev.X;
      Eigen::MatrixXd H(6 * nid, kNumErrors);
      Eigen::VectorXd r(6 * nid);
      for (int j = 0; j < nid; ++j) {
        const ExactSensitivity& s = ev.s[j];
        H.block(6 * j, 0, 3, kNumErrors) = s.dtool.topRows<3>() / sig[j].first;
        H.block(6 * j + 3, 0, 3, kNumErrors) = s.dTheta / sig[j].second;
        r.segment<3>(6 * j) = (meas[j].P - s.P) / sig[j].first;
        r.segment<3>(6 * j + 3) = rotation_log(meas[j].R * s.R.transpose()) / sig[j].second;
      }
      if (it == 0) {
        s_nominal = ev.s;
        const std::vector<int> sred = structural_redundant(m, o.model, Level::PoseExact, order);
        free = choose_free(H, order, 0, sred, o, nid, {}, &cal.rank);
        sum.initial_cost = 0.5 * r.squaredNorm();
      }
      Eigen::MatrixXd Jf(6 * nid, free.size());
      for (std::size_t c = 0; c < free.size(); ++c) Jf.col(static_cast<Eigen::Index>(c)) = H.col(free[c]);
      Eigen::MatrixXd inv;
      const Eigen::VectorXd dx = lstsq(Jf, r, &inv);
      cov = inv;
      sum.final_cost = 0.5 * r.squaredNorm();
      const double step = (Jf * dx).norm();  // change of the weighted residual, in sigmas
      sum.iterations = it + 1;
      for (std::size_t c = 0; c < free.size(); ++c) e[free[c]] += dx[static_cast<Eigen::Index>(c)];
      if (!e.allFinite()) throw Error("linear identification diverged (non-finite errors)");
      if (step <= tol * std::max(1.0, r.norm())) {
        sum.termination = "CONVERGENCE";
        sum.converged = true;
        break;
      }
      if (step < 1e-6 && step > 0.5 * prev_step) {  // at the floor of the FK tolerance
        sum.termination = "CONVERGENCE (step at the numerical floor)";
        sum.converged = true;
        break;
      }
      prev_step = step;
    }
    if (!sum.converged) sum.termination = "NO_CONVERGENCE (max_iterations)";
    // Final cost at the solution.
    MachineEval ev = evaluate_machine(m, e, o, p, p.id, X, false, "identified");
    double cst = 0;
    for (int j = 0; j < nid; ++j) {
      const Pose mp = model_pose(m, e, ev.X[j]);
      cst += ((meas[j].P - mp.P) / sig[j].first).squaredNorm() +
             (rotation_log(meas[j].R * mp.R.transpose()) / sig[j].second).squaredNorm();
    }
    sum.final_cost = 0.5 * cst;

    if (o.method == IdentifyMethod::Bundle) {
      // Identifiability of the problem as posed: [tracker pose (6), 44 errors], point level.
      // (decided at the nominal machine, where the structural dependencies are exact).
      const Eigen::Isometry3d Tbt = T.inverse();
      const std::vector<ExactSensitivity>& s0 = s_nominal;
      Eigen::MatrixXd H(9 * nid, 6 + kNumErrors);
      for (int j = 0; j < nid; ++j) H.block(9 * j, 0, 9, 6 + kNumErrors) = point_jacobian(s0[j], layout, Tbt);
      std::vector<int> border = {0, 1, 2, 3, 4, 5};
      for (int c : order) border.push_back(c + 6);
      const std::vector<int> sred = structural_redundant(m, o.model, Level::Point, border);
      const std::vector<int> base = {err::x0, err::y0, err::z0, err::a0, err::b0, err::c0};
      free = choose_free(H, border, 6, sred, o, nid, base, &cal.rank);
      detail::BundleInput in;
      in.mechanism = &m;
      in.model = o.model;
      in.layout = layout;
      in.options = o;
      in.e0 = e;
      in.free = free;
      in.base_to_tracker0 = Tbt;
      for (int j = 0; j < nid; ++j) {
        detail::BundleConfig bc;
        bc.q = p.cm[p.id[j]].q;
        bc.X0 = ev.X[j];
        bc.repeats = p.repeats[p.id[j]];
        in.configs.push_back(bc);
      }
      detail::BundleOutput out = detail::run_bundle(in);
      e = out.e;
      cov = out.covariance;
      sum = out.summary;
      sum.method = "bundle";
      bundle_joint_cov = out.joint_covariance;
      bundle_t_old = out.base_to_tracker.translation();
      // The gauge. With the tracker pose free, the base frame the fixed x0..c0 tie to the model
      // frame floats with the weakly determined combinations (e.g. all c_iz, b_iz and tz against
      // the tracker height). Fix it as the registration does (Eq. 39): the base frame is the one
      // in which the predicted tool positions of the identification set best fit their nominal
      // positions. G (old base -> new base) moves the base errors and the tracker pose together;
      // every predicted tracker-frame point is unchanged.
      MachineEval evb = evaluate_machine(m, e, o, p, p.id, ev.X, false, "identified");
      Eigen::Matrix3Xd yt(3, nid), nb(3, nid);
      for (int j = 0; j < nid; ++j) {
        yt.col(j) = out.base_to_tracker * model_pose(m, e, evb.X[j]).P;
        nb.col(j) = p.nominal_tool[p.id[j]].P;
      }
      const Eigen::Isometry3d Tnew = register_points(yt, nb).T;
      const Eigen::Isometry3d G = Tnew * out.base_to_tracker;
      const Mat3 R0 = rot_xyz(e[err::a0], e[err::b0], e[err::c0]);
      const Vec3 p0(e[err::x0], e[err::y0], e[err::z0]);
      const Mat3 R0n = R0 * G.linear().transpose();
      const Vec3 p0n = p0 - R0 * G.linear().transpose() * G.translation();
      const Vec3 eu = euler_xyz<double>(R0n);
      for (int k = 0; k < 3; ++k) {
        e[err::x0 + k] = p0n[k];
        e[err::a0 + k] = eu[k];
      }
      T = Tnew;
    }
  }

  // Result: errors, flags, covariance.
  cal.errors = e;
  cal.identified_indices = free;
  for (int i : free) cal.identified[i] = true;
  cal.covariance = cov;
  cal.correlation = cov;
  for (std::size_t a = 0; a < free.size(); ++a) {
    const Eigen::Index ia = static_cast<Eigen::Index>(a);
    cal.stddev[free[a]] = std::sqrt(std::max(0.0, cov(ia, ia)));
  }
  for (Eigen::Index a = 0; a < cov.rows(); ++a)
    for (Eigen::Index b = 0; b < cov.cols(); ++b) {
      const double d = std::sqrt(std::max(0.0, cov(a, a) * cov(b, b)));
      cal.correlation(a, b) = d > 0 ? cov(a, b) / d : 0.0;
    }
  cal.tracker_to_base = T;
  if (!cal.errors.allFinite() || !cal.covariance.allFinite() || !T.matrix().allFinite())
    throw Error("identification produced non-finite values (ill-posed data)");

  // After: prediction of the identified model against the measurement, both sets.
  std::vector<int> all(N);
  std::vector<Vec6> starts(N);
  for (std::size_t i = 0; i < N; ++i) {
    all[i] = static_cast<int>(i);
    starts[i] = p.X_nom[i];
  }
  MachineEval fin = evaluate_machine(m, e, o, p, all, starts, true, "identified");
  cal.after = make_pe();
  cal.predicted_sd = make_pe();
  const Eigen::Index nfree = static_cast<Eigen::Index>(free.size());
  for (std::size_t i = 0; i < N; ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    if (bundle_joint_cov.size() == 0) {
      // Pose-level methods: the base frame is fixed by the registration; the prediction's
      // covariance in it, Euler-angle rows.
      Eigen::MatrixXd Jp(6, nfree);
      for (Eigen::Index c = 0; c < nfree; ++c) Jp.col(c) = fin.s[i].dtool.col(free[static_cast<std::size_t>(c)]);
      const Eigen::MatrixXd C = Jp * cov * Jp.transpose();
      cal.predicted_sd.position_mm[k] = std::sqrt(std::max(0.0, C.topLeftCorner<3, 3>().trace()));
      cal.predicted_sd.orientation_deg[k] = std::sqrt(std::max(0.0, C.bottomRightCorner<3, 3>().trace())) / kDeg;
      cal.predicted_sd.alpha_beta_deg[k] = std::sqrt(std::max(0.0, C(3, 3) + C(4, 4))) / kDeg;
      continue;
    }
    // Bundle: the tool pose predicted in the tracker frame (the physical frame), with the
    // joint covariance of the errors and the tracker pose. Ceres' quaternion tangent delta is
    // half the rotation vector (Plus = [cos|d|, sin|d| d/|d|] * q), hence the factors 2.
    const Mat3 Rbt = T.inverse().linear();
    const Vec3 y = T.inverse() * model_pose(m, e, fin.X[i]).P;
    Eigen::MatrixXd Gp = Eigen::MatrixXd::Zero(3, nfree + 6), Gr = Eigen::MatrixXd::Zero(3, nfree + 6);
    for (Eigen::Index c = 0; c < nfree; ++c) {
      const int ei = free[static_cast<std::size_t>(c)];
      Gp.col(c) = Rbt * fin.s[i].dtool.col(ei).head<3>();
      Gr.col(c) = Rbt * fin.s[i].dTheta.col(ei);
    }
    Gp.block<3, 3>(0, nfree) = -2.0 * skew<double>(Vec3(y - bundle_t_old));
    Gp.block<3, 3>(0, nfree + 3) = Mat3::Identity();
    Gr.block<3, 3>(0, nfree) = 2.0 * Mat3::Identity();
    const Eigen::Matrix3d Cp = Gp * bundle_joint_cov * Gp.transpose();
    const Eigen::Matrix3d Cr = T.linear() * (Gr * bundle_joint_cov * Gr.transpose()) * T.linear().transpose();
    cal.predicted_sd.position_mm[k] = std::sqrt(std::max(0.0, Cp.trace()));
    cal.predicted_sd.orientation_deg[k] = std::sqrt(std::max(0.0, Cr.trace())) / kDeg;
    cal.predicted_sd.alpha_beta_deg[k] = std::sqrt(std::max(0.0, Cr(0, 0) + Cr(1, 1))) / kDeg;
  }
  cal.point_residuals_mm.resize(3 * nid, 3);
  const Eigen::Isometry3d Tbt = T.inverse();
  double ss = 0;
  int np = 0;
  for (std::size_t i = 0; i < N; ++i) {
    const Eigen::Index k = static_cast<Eigen::Index>(i);
    const Pose mp = model_pose(m, e, fin.X[i]);
    pose_error(measured_in_base(p.cm[i], T), mp, &cal.after.position_mm[k], &cal.after.orientation_deg[k],
               &cal.after.alpha_beta_deg[k]);
  }
  for (int j = 0; j < nid; ++j) {
    const int i = p.id[j];
    const Pose mp = model_pose(m, e, fin.X[i]);
    for (int r = 0; r < 3; ++r) {
      const Vec3 pred = Tbt * (mp.P + mp.R * layout.col(r));
      const Vec3 d = pred - p.cm[i].mean_points.col(r);
      cal.point_residuals_mm.row(3 * j + r) = d.transpose();
    }
    for (const Mat3& rep : p.repeats[i])
      for (int r = 0; r < 3; ++r) {
        ss += (Tbt * (mp.P + mp.R * layout.col(r)) - rep.col(r)).squaredNorm() / 3.0;
        ++np;
      }
  }
  cal.rms_point_residual_mm = np > 0 ? std::sqrt(ss / np) : 0.0;
  sum.time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return cal;
}

}  // namespace pdcal
