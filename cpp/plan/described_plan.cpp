// Measurement planning on a described mechanism (described_plan.hpp).
#include "plan/described_plan.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>

#include "core/parallel.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// f(i, data) for i in [0, n), one DescribedData per thread.
template <class F>
void for_each_configuration(const DescribedModel& m, std::size_t n, int threads, F&& f) {
  std::vector<DescribedData> datas;
  const int t = std::max(1, std::min<int>(resolve_threads(threads), static_cast<int>(std::max<std::size_t>(n, 1))));
  for (int k = 0; k < t; ++k) datas.push_back(m.make_data());
  parallel_chunks(n, t, [&](std::size_t b, std::size_t e, int th) {
    for (std::size_t i = b; i < e; ++i) f(i, datas[static_cast<std::size_t>(th)]);
  });
}

// IK from home of the rows `rows` of `poses`: the solutions and whether each converged.
void solve_rows(const DescribedModel& m, const Eigen::MatrixXd& poses, const std::vector<int>& rows, int threads,
                std::vector<Eigen::VectorXd>* q, std::vector<char>* ok) {
  q->assign(rows.size(), m.home());
  ok->assign(rows.size(), 0);
  for_each_configuration(m, rows.size(), threads, [&](std::size_t i, DescribedData& data) {
    (*ok)[i] = m.ik(poses.row(rows[i]).transpose(), (*q)[i], data).converged;
  });
}

// The first actuator outside its limits ({0, 0}: none), or -1.
int outside_limits(const Description& d, const Eigen::VectorXd& act) {
  for (Eigen::Index a = 0; a < act.size(); ++a) {
    const auto& lim = d.actuator_limits[a];
    if (!(lim[0] == 0.0 && lim[1] == 0.0) && (act[a] < lim[0] || act[a] > lim[1])) return static_cast<int>(a);
  }
  return -1;
}

// The value of an engine quantity in its file column's unit (degrees for *_deg).
double in_file_units(const std::string& column, double v) {
  return column.size() > 4 && column.compare(column.size() - 4, 4, "_deg") == 0 ? v / kDeg : v;
}

// The blocks of the candidates `which` (all when empty): f(J, data, block) fills each 6-row block.
template <class F>
MatrixXdR candidate_blocks(const DescribedModel& m, const DescribedCandidates& c, const std::vector<int>& which,
                           int columns, int threads, F&& f) {
  std::vector<int> idx = which;
  if (idx.empty()) {
    idx.resize(c.q.size());
    std::iota(idx.begin(), idx.end(), 0);
  }
  MatrixXdR blocks(6 * static_cast<Eigen::Index>(idx.size()), columns);
  for_each_configuration(m, idx.size(), threads, [&](std::size_t i, DescribedData& data) {
    const DescribedErrorJacobian J = described_error_jacobian(m, c.q[static_cast<std::size_t>(idx[i])], data);
    f(J, data, blocks.middleRows(6 * static_cast<Eigen::Index>(i), 6));
  });
  return blocks;
}

// The whitened point Jacobian (3K x (6 + errors)) of one configuration in the tracker frame: the
// tracker pose's rotation and translation columns (as the reference's bundle poses them), then the
// errors; each reflector's rows whitened by the noise at its place in the tracker frame.
Eigen::MatrixXd whitened_points(const DescribedModel& m, const DescribedErrorJacobian& J, const DescribedData& data,
                                const std::vector<int>& errors, const DesignModel& d) {
  const Description& desc = m.description();
  const int K = static_cast<int>(desc.reflectors.size()), k = static_cast<int>(errors.size());
  const Eigen::Isometry3d bt = d.tracker_pose_in_base.inverse();
  const Mat3 Rbt = bt.linear();
  Eigen::MatrixXd out(3 * K, 6 + k);
  for (int r = 0; r < K; ++r) {
    const Vec3 xb = data.oMl[desc.tool_link] * desc.reflectors[r];
    Eigen::Matrix<double, 3, Eigen::Dynamic> rows(3, 6 + k);
    rows.leftCols<3>() = -skew<double>(Vec3(Rbt * xb));
    rows.middleCols<3>(3).setIdentity();
    for (int c = 0; c < k; ++c) rows.col(6 + c) = Rbt * J.points.block<3, 1>(3 * r, errors[c]);
    out.middleRows(3 * r, 3) = d.noise.whitening(bt * xb) * rows;
  }
  return out;
}

// The design blocks of the candidates `which` (all when empty).
MatrixXdR design_blocks_of(const DescribedModel& m, const DescribedCandidates& c, const std::vector<int>& which,
                           const std::vector<int>& errors, const DesignModel& d) {
  return candidate_blocks(m, c, which, 6 + static_cast<int>(errors.size()), d.threads,
                          [&](const DescribedErrorJacobian& J, const DescribedData& data, Eigen::Ref<MatrixXdR> block) {
                            information_block(whitened_points(m, J, data, errors, d), d.repeats, block);
                          });
}

void check_setup(const DescribedPlanSetup& s) {
  if (s.n <= 0) throw Error("n: must be positive, got " + std::to_string(s.n));
  if (s.identifiability_n < 1) throw Error("identifiability_n: must be >= 1");
  if (s.design.repeats < 1) throw Error("repeats: must be >= 1, got " + std::to_string(s.design.repeats));
  if (!(s.design.lever_mm >= 0) || !std::isfinite(s.design.lever_mm)) throw Error("lever-mm: must be finite and >= 0");
  if (s.design.workspace_n < 1) throw Error("workspace-n: must be >= 1, got " + std::to_string(s.design.workspace_n));
  validate_tracker_noise(s.design.noise, "tracker noise");
}

// The search (or the baseline) on the blocks.
PlanResult search(const MatrixXdR& blocks, const DescribedPlanSetup& s, const DesignWeights& w,
                  const std::function<void(const PlanProgress&)>& progress) {
  const PlanOptions po = plan_search_options(s.n, s.index, s.method, s.threads, s.max_cycles, progress, w.total);
  if (s.random) return random_plan(blocks, s.index, po.weight, s.n, s.seed, po.rank_tol);
  return plan_configurations(blocks, po);
}

// The run order from the home configuration's actuators (file units: mm and deg), and the rows.
void order_plan(const DescribedModel& m, const DescribedCandidates& c, DescribedPlanRun* r) {
  const int n = static_cast<int>(r->result.selected.size()), na = m.num_actuators();
  const Eigen::VectorXd home = m.actuators(m.home());
  MatrixXdR q(n, na);
  Eigen::VectorXd start(na);
  for (int a = 0; a < na; ++a) {
    start[a] = in_file_units(r->actuator_columns[a], home[a]);
    for (int i = 0; i < n; ++i) q(i, a) = in_file_units(r->actuator_columns[a], c.actuators(r->result.selected[i], a));
  }
  r->run_order = actuator_tour(q, start);
  std::vector<int> sel_order(n);
  std::iota(sel_order.begin(), sel_order.end(), 0);
  r->travel_run_order_mm = path_length(q, start, r->run_order);
  r->travel_selection_order_mm = path_length(q, start, sel_order);
  r->poses.resize(n, c.poses.cols());
  r->actuators.resize(n, na);
  for (int i = 0; i < n; ++i) {
    const int k = r->result.selected[r->run_order[i]];
    r->candidate.push_back(k);
    r->source_row.push_back(c.rows[k]);
    r->poses.row(i) = c.poses.row(k);
    r->actuators.row(i) = c.actuators.row(k);
  }
}

// The setup checked and recorded in the run.
DescribedPlanRun begin_run(const DescribedModel& m, const DescribedPlanSetup& s) {
  check_setup(s);
  const Description& d = m.description();
  described_error_set(d, s.error_set.empty() ? "full" : s.error_set);  // an unknown set: before any work
  DescribedPlanRun r;
  r.mechanism = d.name;
  r.index = to_string(s.index);
  r.method = s.random ? "Random" : to_string(s.method);
  r.error_set = s.error_set.empty() ? "full" : s.error_set;
  r.candidates_source = s.candidates_source;
  r.lever_mm = s.design.lever_mm;
  r.repeats = s.design.repeats;
  r.noise = s.design.noise;
  for (int c : d.commanded) r.pose_columns.push_back(pose_column(c));
  for (int a = 0; a < m.num_actuators(); ++a) r.actuator_columns.push_back(actuator_column(d, a));
  return r;
}

}  // namespace

DescribedCandidates described_plan_candidates(const DescribedModel& m, const Eigen::MatrixXd* poses,
                                              const std::string& source, int threads) {
  const Description& d = m.description();
  const int nc = m.num_commanded(), na = m.num_actuators();
  DescribedCandidates c;
  Eigen::MatrixXd all;
  if (poses) {
    if (poses->cols() != nc) throw Error(source + ": expected " + std::to_string(nc) + " commanded coordinates");
    if (poses->rows() < 1) throw Error(source + ": no candidate configurations");
    all = *poses;
    c.rows.resize(static_cast<std::size_t>(all.rows()));
    std::iota(c.rows.begin(), c.rows.end(), 0);
  } else {
    const DescribedWorkspaceCheck w = check_described_workspace(m);
    all = w.table.leftCols(nc);
    for (Eigen::Index i = 0; i < w.table.rows(); ++i)
      if (w.table(i, nc + na + 1) == 0) c.rows.push_back(static_cast<int>(i));
    if (c.rows.empty()) throw Error(d.name + ": no configuration of the workspace grid is reachable within the limits");
  }
  std::vector<char> ok;
  solve_rows(m, all, c.rows, threads, &c.q, &ok);
  c.poses.resize(static_cast<Eigen::Index>(c.rows.size()), nc);
  c.actuators.resize(static_cast<Eigen::Index>(c.rows.size()), na);
  for (std::size_t i = 0; i < c.rows.size(); ++i) {
    const std::string row = source + ": row " + std::to_string(c.rows[i] + 1);
    if (!all.row(c.rows[i]).allFinite()) throw Error(row + ": a non-finite value");
    if (!ok[i]) throw Error(row + ": IK did not converge from home (out of reach, or past a singularity?)");
    const Eigen::VectorXd act = m.actuators(c.q[i]);
    const int bad = outside_limits(d, act);
    if (bad >= 0) {
      const std::string col = actuator_column(d, bad);
      throw Error(row + ": " + col + " = " + format_double(in_file_units(col, act[bad])) + " is outside its limits [" +
                  format_double(in_file_units(col, d.actuator_limits[bad][0])) + ", " +
                  format_double(in_file_units(col, d.actuator_limits[bad][1])) + "]");
    }
    c.poses.row(static_cast<Eigen::Index>(i)) = all.row(c.rows[i]);
    c.actuators.row(static_cast<Eigen::Index>(i)) = act.transpose();
  }
  return c;
}

std::vector<int> described_plan_errors(const DescribedModel& m, const DescribedPlanSetup& s,
                                       DescribedIdentifiability* analysis) {
  DescribedIdentifiabilityOptions o;
  o.error_set = s.error_set.empty() ? "full" : s.error_set;
  o.n = s.identifiability_n;
  o.seed = s.identifiability_seed;
  const DescribedIdentifiability a = described_identifiability(m, o);
  const std::vector<std::string> names = described_error_names(m.description());
  std::map<std::string, int> index;
  for (std::size_t i = 0; i < names.size(); ++i) index[names[i]] = static_cast<int>(i);
  std::vector<int> errors;
  for (const std::string& e : a.identifiable) errors.push_back(index.at(e));
  std::sort(errors.begin(), errors.end());
  if (errors.empty()) throw Error("identifiability: no identifiable error in the error set " + o.error_set);
  if (analysis) *analysis = a;
  return errors;
}

MatrixXdR described_tool_blocks(const DescribedModel& m, const DescribedCandidates& c, const std::vector<int>& errors,
                                int threads) {
  return candidate_blocks(m, c, {}, static_cast<int>(errors.size()), threads,
                          [&](const DescribedErrorJacobian& J, const DescribedData&, Eigen::Ref<MatrixXdR> block) {
                            for (std::size_t e = 0; e < errors.size(); ++e)
                              block.col(static_cast<Eigen::Index>(e)) = J.tool.col(errors[e]);
                          });
}

MatrixXdR described_design_blocks(const DescribedModel& m, const DescribedCandidates& c,
                                  const std::vector<int>& errors, const DesignModel& d) {
  return design_blocks_of(m, c, {}, errors, d);
}

DesignWeights described_design_weights(const DescribedModel& m, const std::vector<int>& errors, const DesignModel& d) {
  Eigen::MatrixXd poses;
  const std::vector<Eigen::VectorXd> qs =
      described_configurations(m, Eigen::MatrixXd(), d.workspace_n, d.workspace_seed, &poses);
  const int k = static_cast<int>(errors.size());
  const Mat3 Rt = d.tracker_pose_in_base.linear();
  bool angles = false;  // the orientation counts when the description commands an angle
  for (int c : m.description().commanded) angles = angles || c >= 3;
  std::vector<Eigen::Matrix<double, 6, Eigen::Dynamic>> jt(qs.size());
  for_each_configuration(m, qs.size(), d.threads, [&](std::size_t i, DescribedData& data) {
    const DescribedErrorJacobian J = described_error_jacobian(m, qs[i], data);
    const Vec6 pose = m.tool_pose(data);
    const Mat3 E = euler_rate_matrix(pose[3], pose[4]);  // d(alpha beta gamma) -> the rotation vector
    Eigen::Matrix<double, 6, Eigen::Dynamic>& Ji = jt[i];
    Ji.setZero(6, 6 + k);
    // the point the campaign calibrates: the tool's origin, or with fewer than three reflectors the
    // first reflector, whose orientation nothing measures (described_identification.hpp)
    const bool origin = m.description().reflectors.size() >= 3;
    const Vec3 P = origin ? Vec3(pose.head<3>()) : Vec3(data.oMl[m.description().tool_link] * m.description().reflectors[0]);
    Ji.leftCols<6>() = tracker_pose_tool_columns(Rt, P);
    for (int c = 0; c < k; ++c) {
      Ji.block<3, 1>(0, 6 + c) = origin ? J.tool.block<3, 1>(0, errors[c]) : J.points.block<3, 1>(0, errors[c]);
      Ji.block<3, 1>(3, 6 + c) = E * J.tool.block<3, 1>(3, errors[c]);
    }
    if (!angles || !origin) Ji.bottomRows<3>().setZero();
    for (int a = 0; a < 3; ++a)  // a position coordinate the description does not command
      if (std::find(m.description().commanded.begin(), m.description().commanded.end(), a) == m.description().commanded.end())
        Ji.row(a).setZero();
  });
  return weights_from_tool_jacobians(jt, d.lever_mm);
}

DescribedPlanRun plan_described(const DescribedModel& m, const Eigen::MatrixXd* candidates,
                                const DescribedPlanSetup& s, const std::function<void(const PlanProgress&)>& progress,
                                const PlanStageFn& stage) {
  const auto t_total = Clock::now();
  auto say = [&](const std::string& st, const std::string& detail) {
    if (stage) stage(st, detail);
  };
  const Description& d = m.description();
  DescribedPlanRun r = begin_run(m, s);
  DesignModel dm = s.design;
  dm.threads = s.threads;

  say("ik", r.candidates_source);
  auto t0 = Clock::now();
  const DescribedCandidates c = described_plan_candidates(m, candidates, s.candidates_source, s.threads);
  r.n_candidates = static_cast<int>(c.rows.size());
  if (s.n > r.n_candidates)
    throw Error("n = " + std::to_string(s.n) + " is larger than the number of candidates (" +
                std::to_string(r.n_candidates) + " in " + s.candidates_source + ")");
  r.time_candidates_s = seconds_since(t0);

  say("identifiability", std::to_string(s.identifiability_n) + " random grid configurations, error set " + r.error_set);
  t0 = Clock::now();
  DescribedIdentifiability analysis;
  r.errors = described_plan_errors(m, s, &analysis);
  for (const auto& red : analysis.redundant) r.redundant.push_back(red.name);
  r.breaks_closure = analysis.breaks_closure;
  const std::vector<std::string> names = described_error_names(d);
  r.design_columns = design_column_names({});
  for (int e : r.errors) {
    r.error_names.push_back(names[e]);
    r.design_columns.push_back(names[e]);
  }
  const DesignWeights w = described_design_weights(m, r.errors, dm);
  r.time_identifiability_s = seconds_since(t0);

  const bool by_i = s.index == ObservabilityIndex::I;
  say("jacobians", std::to_string(r.n_candidates) + " x 6 x " +
                       std::to_string(by_i ? r.design_columns.size() : r.errors.size()));
  t0 = Clock::now();
  const MatrixXdR blocks = by_i ? design_blocks_of(m, c, {}, r.errors, dm) : described_tool_blocks(m, c, r.errors, s.threads);
  r.time_jacobians_s = seconds_since(t0);

  say("search", r.method + " for " + std::to_string(s.n) + " configurations on " + r.index);
  t0 = Clock::now();
  r.result = search(blocks, s, w, progress);
  check_plan_full_rank(blocks, r.result, by_i, r.index, s.candidates_source, s.threads);
  r.time_search_s = seconds_since(t0);
  if (by_i) {
    r.predicted = predicted_error(blocks, w, r.result.selected);
  } else {
    const MatrixXdR sel = design_blocks_of(m, c, r.result.selected, r.errors, dm);
    std::vector<int> all(r.result.selected.size());
    std::iota(all.begin(), all.end(), 0);
    r.predicted = predicted_error(sel, w, all);
  }

  say("certificate", "the continuous relaxation over all candidates");
  t0 = Clock::now();
  if (s.certificate && (by_i || s.index == ObservabilityIndex::O1))
    r.certificate = plan_certificate(blocks, s.index, w.total, r.result.selected, s.certificate_tolerance, s.threads);
  r.time_certificate_s = seconds_since(t0);

  say("order", "nearest-neighbour tour in actuator space");
  t0 = Clock::now();
  order_plan(m, c, &r);
  r.time_order_s = seconds_since(t0);
  r.time_total_s = seconds_since(t_total);
  return r;
}

}  // namespace pdcal
