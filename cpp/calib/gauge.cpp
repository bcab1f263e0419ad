// The identifiable set and the gauge (calib/gauge.hpp).
#include "calib/gauge.hpp"

#include <algorithm>
#include <cstdint>
#include <map>
#include <mutex>
#include <sstream>
#include <string>

#include "calib/bundle.hpp"
#include "pdcal/identifiability.hpp"

namespace pdcal {
namespace detail {

namespace {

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

// Generic configurations of the mechanism's grid (deterministic) for the structural rank.
std::vector<std::pair<Vec6, Vec5>> generic_configurations(const Mechanism& m, StructuralModel model, int count) {
  const Geometry g = make_geometry(m.nominal(), ErrorVector::Zero());
  const MatrixXdR poses = random_grid_poses(m, count, 1);  // the configurations planning's identifiable set uses
  std::vector<std::pair<Vec6, Vec5>> out;
  for (Eigen::Index r = 0; r < poses.rows(); ++r) {
    const Vec5 pose = poses.row(r).transpose();
    IkSolution s;
    if (!ik_solve(g, pose, model, &s).ok()) continue;
    Vec6 X;
    X << pose, s.gamma;
    out.push_back({X, s.q});
  }
  return out;
}

// The stacked Jacobian of the generic problem at `level`.
Eigen::MatrixXd generic_jacobian(const Mechanism& m, StructuralModel model, Level level) {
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
  return H;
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

// `order` without the errors the physical parameter set holds (paper model; not paper-linear,
// the paper's method).
std::vector<int> physical_columns(std::vector<int> order, int offset, const IdentifyOptions& o) {
  if (effective_fit(o.fit, o.method) != ParameterSet::Physical || o.model != StructuralModel::Paper ||
      o.method == IdentifyMethod::PaperLinear)
    return order;
  for (int e : paper_model_only_errors()) order.erase(std::remove(order.begin(), order.end(), e + offset), order.end());
  return order;
}

// The columns to analyse: `order`, or the non-error columns and identify_only's errors.
std::vector<int> candidate_columns(const std::vector<int>& order, int offset, const IdentifyOptions& o,
                                   const std::vector<int>& excluded) {
  if (o.identify_only.empty()) return physical_columns(order, offset, o);
  std::vector<int> cols;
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
  return cols;
}

// The data must determine what was asked for (identify_only), or all the generic problem determines.
void check_determined(const QrRank& qr, const std::vector<int>& cols, int offset, const std::vector<int>& structural_red,
                      const IdentifyOptions& o, int n_config) {
  if (!o.identify_only.empty()) {
    if (!qr.redundant.empty())
      throw Error("identify_only: the " + std::to_string(n_config) +
                  " identification configurations do not determine " + names_of(qr.redundant, offset) +
                  " (rank " + std::to_string(qr.rank) + " of " + std::to_string(cols.size()) + ")");
    return;
  }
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

}  // namespace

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
  std::vector<int> red = qr_redundant(generic_jacobian(m, model, level), order).redundant;
  std::sort(red.begin(), red.end());
  std::lock_guard<std::mutex> lk(mu);
  cache[key.str()] = red;
  return red;
}

std::vector<int> choose_free(const Eigen::MatrixXd& H, const std::vector<int>& order, int offset,
                             const std::vector<int>& structural_red, const IdentifyOptions& o, int n_config,
                             const std::vector<int>& excluded, int* rank) {
  const std::vector<int> cols = candidate_columns(order, offset, o, excluded);
  const QrRank qr = qr_redundant(H, cols);
  *rank = qr.rank;
  check_determined(qr, cols, offset, structural_red, o, n_config);
  std::vector<int> free;
  for (int c : cols)
    if (c >= offset && std::find(qr.redundant.begin(), qr.redundant.end(), c) == qr.redundant.end())
      free.push_back(c - offset);
  for (int x : excluded) free.erase(std::remove(free.begin(), free.end(), x), free.end());
  std::sort(free.begin(), free.end());
  return free;
}

void fix_bundle_gauge(const Prepared& p, const Eigen::Isometry3d& base_to_tracker, const std::vector<Vec6>& X,
                      MethodResult* r) {
  // With the tracker pose free, the base frame the fixed x0..c0 tie to the model frame floats
  // with the weakly determined combinations (e.g. all c_iz, b_iz and tz against the tracker
  // height). Fix it as the registration does (Eq. 39). G: old base -> new base.
  const Mechanism& m = *p.mechanism;
  ErrorVector& e = r->e;
  const int nid = p.nid();
  const MachineEval evb = evaluate_machine(e, p, p.id, X, false, "identified");
  Eigen::Matrix3Xd yt(3, nid), nb(3, nid);
  for (int j = 0; j < nid; ++j) {
    yt.col(j) = base_to_tracker * model_pose(m, e, evb.X[j]).P;
    nb.col(j) = p.nominal_tool[p.id[j]].P;
  }
  const Eigen::Isometry3d Tnew = register_points(yt, nb).T;
  const Eigen::Isometry3d G = Tnew * base_to_tracker;
  const Mat3 R0 = rot_xyz(e[err::a0], e[err::b0], e[err::c0]);
  const Vec3 p0(e[err::x0], e[err::y0], e[err::z0]);
  const Mat3 R0n = R0 * G.linear().transpose();
  const Vec3 p0n = p0 - R0 * G.linear().transpose() * G.translation();
  const Vec3 eu = euler_xyz<double>(R0n);
  for (int k = 0; k < 3; ++k) {
    e[err::x0 + k] = p0n[k];
    e[err::a0 + k] = eu[k];
  }
  r->T = Tnew;
}

}  // namespace detail
}  // namespace pdcal
