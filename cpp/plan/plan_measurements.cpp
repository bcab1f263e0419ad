// Measurement planning on the real mechanism (plan_measurements.hpp).
#include "plan/plan_measurements.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <numeric>

#include "core/parallel.hpp"
#include "core/random.hpp"
#include "model/grid_sampling.hpp"
#include "pdcal/kinematics.hpp"

namespace pdcal {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The setup as names in the run, and the checks that need no candidates.
JacobianMethod begin_run(const PlanSetup& s, PlanRun* r) {
  r->index = to_string(s.index);
  r->method = s.random ? "Random" : to_string(s.method);
  r->model = to_string(s.model);
  const JacobianMethod jm = plan_jacobian(s.jacobian, s.model);
  r->jacobian = to_string(jm);
  r->scaling = to_string(s.scaling);
  r->candidates_source = s.candidates_source;
  if (jm == JacobianMethod::Paper && s.model != StructuralModel::Paper)
    throw Error("jacobian: the paper's analytic Jacobian exists for the paper structural model only; use exact");
  if (s.n <= 0) throw Error("n: must be positive, got " + std::to_string(s.n));
  if (s.identifiability_n < 1) throw Error("identifiability_n: must be >= 1");
  return jm;
}

void check_candidates(const MatrixXdR& cand, const PlanSetup& s) {
  if (cand.cols() != 5) throw Error("candidates: expected 5 columns (x y z alpha beta)");
  if (cand.rows() < 1) throw Error(s.candidates_source + ": no candidate configurations");
  if (!cand.allFinite()) throw Error(s.candidates_source + ": a candidate holds a non-finite value");
  if (s.n > cand.rows())
    throw Error("n = " + std::to_string(s.n) + " is larger than the number of candidates (" +
                std::to_string(cand.rows()) + " in " + s.candidates_source + ")");
}

// ---- full rank -----------------------------------------------------------------------------
// A plan must determine every unknown of its index (a set below full rank cannot be identified:
// `pdcal identify` refuses it, and its predicted error does not exist). The fewest
// configurations that do, as the greedy search (rank first) finds them over the candidates;
// 0 when all the candidates together do not.
int full_rank_size(const MatrixXdR& blocks, int threads) {
  const int N = static_cast<int>(blocks.rows() / 6), p = static_cast<int>(blocks.cols());
  PlanOptions po;
  po.n = std::min(N, p);
  po.index = ObservabilityIndex::O1;
  po.method = PlanMethod::Greedy;
  po.threads = threads;
  const PlanResult g = plan_configurations(blocks, po);
  std::vector<int> prefix;
  for (int c : g.selected) {
    prefix.push_back(c);
    if (6 * static_cast<int>(prefix.size()) >= p && set_score_svd(blocks, prefix, po.index, po.rank_tol).rank == p)
      return static_cast<int>(prefix.size());
  }
  return 0;
}

}  // namespace

void check_plan_full_rank(const MatrixXdR& blocks, const PlanResult& res, bool by_i, const std::string& index,
                          const std::string& candidates_source, int threads) {
  const int p = static_cast<int>(blocks.cols()), rank = res.rank;
  if (rank >= p) return;
  const int n = static_cast<int>(res.selected.size());
  const std::string unknowns =
      by_i ? std::to_string(p) + " unknowns (" + std::to_string(p - 6) + " identifiable errors plus the 6 of the tracker pose)"
           : std::to_string(p) + " identifiable errors (the " + index + " index's columns)";
  std::string msg = "n: " + std::to_string(n) + " configurations give " + std::to_string(n) + " x 6 = " +
                    std::to_string(6 * n) + " equations, which determine only " + std::to_string(rank) + " of the " +
                    unknowns;
  const std::string& src = candidates_source;
  const std::string over = src == "workspace grid" ? "the workspace grid"
                           : src == "candidates"   ? "the candidates"
                                                   : "the candidates of " + src;
  const int need = full_rank_size(blocks, threads);
  if (need == 0)
    msg += "; " + over + " together do not determine them: give more varied ones";
  else
    msg += "; at least " + std::to_string(std::max(need, n + 1)) + " configurations are needed (the fewest with " +
           "which the greedy search over " + over + " determines them all)";
  throw Error(msg);
}

namespace {

void check_full_rank(const MatrixXdR& blocks, const PlanSetup& s, const PlanRun& r) {
  check_plan_full_rank(blocks, r.result, s.index == ObservabilityIndex::I, r.index, s.candidates_source, s.threads);
}

// Step 1: the identifiable errors (columns, keys, redundant names) on seeded grid configurations.
void identifiable_columns(const Mechanism& m, const PlanSetup& s, PlanRun* r) {
  ModelIdentifiabilityOptions mio;
  mio.model = s.model;
  mio.method = r->jacobian == "paper" ? "paper" : "exact";
  mio.order = paper_reordered_names();
  mio.threads = s.threads;
  const int n_id = static_cast<int>(std::min<std::uint64_t>(s.identifiability_n, grid_size(m.nominal().grid)));
  const ModelIdentifiability mi = model_identifiability(m, random_grid_poses(m, n_id, s.identifiability_seed), mio);
  for (int j : mi.result.identifiable_indices) r->columns.push_back(mi.order[j]);
  std::sort(r->columns.begin(), r->columns.end());
  for (int c : r->columns) r->column_keys.push_back(error_key(c));
  r->redundant = mi.result.redundant;
  if (r->columns.empty()) throw Error("identifiability: no identifiable error");
}

// Step 2: the candidates' nominal IK with the actuator limits ([gamma, g1..g5] per row).
MatrixXdR candidate_ik(const Kinematics& kin, const MatrixXdR& cand, const PlanSetup& s) {
  try {
    return kin.ik_batch(cand);
  } catch (const Error& e) {
    throw Error(s.candidates_source + ": " + e.what());
  }
}

// Step 4: the multiplier of each column of the candidates' blocks.
std::vector<double> plan_column_scales(const MatrixXdR& blocks, const PlanSetup& s, const PlanRun& r) {
  const int k = static_cast<int>(r.columns.size());
  std::vector<double> scales(k, 1.0);
  if (s.scaling == PlanScaling::Rms) {
    const int t = resolve_threads(s.threads);
    std::vector<Eigen::VectorXd> partial(t, Eigen::VectorXd::Zero(k));
    parallel_chunks(static_cast<std::size_t>(blocks.rows()), t, [&](std::size_t b, std::size_t e, int th) {
      for (std::size_t i = b; i < e; ++i) partial[th] += blocks.row(static_cast<Eigen::Index>(i)).transpose().cwiseAbs2();
    });
    Eigen::VectorXd ss = Eigen::VectorXd::Zero(k);
    for (auto& p : partial) ss += p;
    for (int j = 0; j < k; ++j) {
      const double rms = std::sqrt(ss(j) / r.n_candidates);
      if (!(rms > 0)) throw Error("scaling rms: column " + r.column_keys[j] + " is zero on every candidate");
      scales[j] = 1.0 / rms;
    }
  } else if (s.scaling == PlanScaling::Expected) {
    const IdentifiabilityOptions sizes;  // the expected error sizes of the identifiability analysis
    for (int j = 0; j < k; ++j)
      scales[j] = error_table()[r.columns[j]].angle ? sizes.expected_angle_deg * kDeg : sizes.expected_length_mm;
  }
  return scales;
}

// Steps 3 and 4: the blocks of the identifiable columns, scaled in place.
MatrixXdR candidate_blocks(const Mechanism& m, const MatrixXdR& cand, const PlanSetup& s, JacobianMethod jm,
                           PlanRun* r) {
  MatrixXdR blocks;
  try {
    blocks = identification_jacobians(m, cand, s.model, jm, r->columns, s.threads);
  } catch (const Error& e) {
    throw Error(s.candidates_source + ": " + e.what());
  }
  r->column_scales = plan_column_scales(blocks, s, *r);
  if (s.scaling != PlanScaling::None) {
    const Eigen::Map<const Eigen::RowVectorXd> sc(r->column_scales.data(), static_cast<Eigen::Index>(r->columns.size()));
    parallel_for(static_cast<std::size_t>(blocks.rows()), s.threads, [&](std::size_t i) {
      blocks.row(static_cast<Eigen::Index>(i)).array() *= sc.array();
    });
  }
  return blocks;
}

}  // namespace

PlanResult random_plan(const Eigen::Ref<const MatrixXdR>& blocks, ObservabilityIndex index, const Eigen::MatrixXd& weight,
                       int n, unsigned seed, double rank_tol) {
  const int n_candidates = static_cast<int>(blocks.rows() / 6);
  Rng rng = Rng::unmixed(seed);
  PlanResult res;
  for (std::uint64_t c : distinct_indices(rng, n, static_cast<std::uint64_t>(n_candidates), IndexDraw::Modulo))
    res.selected.push_back(static_cast<int>(c));
  const SetScore sc = set_score_svd(blocks, res.selected, index, rank_tol);
  res.index_value = index == ObservabilityIndex::I ? i_index(blocks, weight, res.selected) : sc.value;
  res.rank = sc.rank;
  res.exact_evaluations = 0;
  res.pruned = 0;
  return res;
}

namespace {

// Step 5: the search (or the baseline); with a target error, the I search up to
// target_max_n that stops at the first set whose predicted position error reaches it.
PlanResult search(const MatrixXdR& blocks, const PlanSetup& s, const DesignWeights& w, int n_candidates,
                  const std::function<void(const PlanProgress&)>& progress) {
  PlanOptions po = plan_search_options(s.n, s.index, s.method, s.threads, s.max_cycles, progress, w.total);
  if (s.random) return random_plan(blocks, s.index, po.weight, s.n, s.seed, po.rank_tol);
  if (!(s.target_error_mm > 0)) return plan_configurations(blocks, po);
  po.n = std::min(n_candidates, s.target_max_n);
  auto reached = [&](const std::vector<int>& set) {
    return predicted_error(blocks, w, set).position_mm <= s.target_error_mm;
  };
  PlanResult r = plan_i_optimal_until(blocks, po, reached);
  if (!reached(r.selected))
    throw Error("target-error: " + std::to_string(s.target_error_mm) + " mm is not reached with " +
                std::to_string(r.selected.size()) + " configurations (predicted " +
                std::to_string(predicted_error(blocks, w, r.selected).position_mm) + " mm)");
  return r;
}

// The chosen set's index on the unscaled Jacobian.
double unscaled_index(const Mechanism& m, const MatrixXdR& cand, const PlanSetup& s, JacobianMethod jm,
                      const PlanRun& r) {
  if (s.scaling == PlanScaling::None) return r.result.index_value;
  const std::size_t n = r.result.selected.size();
  MatrixXdR sel(static_cast<Eigen::Index>(n), 5);
  for (std::size_t i = 0; i < n; ++i) sel.row(i) = cand.row(r.result.selected[i]);
  const MatrixXdR H = identification_jacobians(m, sel, s.model, jm, r.columns, s.threads);
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  return set_observability_svd(H, all, s.index, PlanOptions().rank_tol);
}

// Step 6: the run order from the home pose's commands, and the plan's rows in it.
void order_plan(const Mechanism& m, const Kinematics& kin, const MatrixXdR& cand, const MatrixXdR& cand_ik,
                PlanRun* r) {
  const int n = static_cast<int>(r->result.selected.size());
  MatrixXdR q(n, 5);
  for (int i = 0; i < n; ++i) q.row(i) = cand_ik.row(r->result.selected[i]).tail<5>();
  const Vec5 home_q = kin.ik(m.home(), "home pose").q;
  r->run_order = actuator_tour(q, home_q);
  std::vector<int> sel_order(n);
  std::iota(sel_order.begin(), sel_order.end(), 0);
  r->travel_run_order_mm = path_length(q, home_q, r->run_order);
  r->travel_selection_order_mm = path_length(q, home_q, sel_order);
  r->poses.resize(n, 5);
  r->ik.resize(n, 6);
  for (int i = 0; i < n; ++i) {
    const int c = r->result.selected[r->run_order[i]];
    r->candidate.push_back(c);
    r->poses.row(i) = cand.row(c);
    r->ik.row(i) = cand_ik.row(c);
  }
}

// The design model of the setup (its structural model and threads), recorded in the run.
DesignModel design_model(const PlanSetup& s, PlanRun* r) {
  DesignModel d = s.design;
  d.model = s.model;
  d.threads = s.threads;
  if (d.repeats < 1) throw Error("repeats: must be >= 1, got " + std::to_string(d.repeats));
  if (!(d.lever_mm >= 0) || !std::isfinite(d.lever_mm)) throw Error("lever-mm: must be finite and >= 0");
  validate_tracker_noise(d.noise, "tracker noise");
  if (s.target_error_mm > 0 && s.index != ObservabilityIndex::I)
    throw Error("target-error: the predicted error is the I index's: use --index I");
  if (s.index == ObservabilityIndex::I && s.scaling != PlanScaling::None)
    throw Error("scaling: the I index is in physical units (the tracker's noise); scaling applies to OT and O1..O5");
  r->lever_mm = d.lever_mm;
  r->repeats = d.repeats;
  r->noise = d.noise;
  r->target_error_mm = s.target_error_mm;
  return d;
}

// Step 1, for the I index and the prediction: the unknowns beside the tracker pose.
std::vector<int> design_unknowns(const Mechanism& m, const PlanSetup& s, const DesignModel& d, PlanRun* r) {
  const int n_id = static_cast<int>(std::min<std::uint64_t>(s.identifiability_n, grid_size(m.nominal().grid)));
  const std::vector<int> errors = design_errors(m, random_grid_poses(m, n_id, s.identifiability_seed), d);
  r->design_columns = design_column_names(errors);
  return errors;
}

// The predicted error of a set chosen on another index: the design blocks of its poses.
PredictedError selection_prediction(const Mechanism& m, const MatrixXdR& cand, const MatrixXdR& cand_ik,
                                    const std::vector<int>& unknowns, const DesignModel& d, const DesignWeights& w,
                                    const std::vector<int>& selected) {
  const int n = static_cast<int>(selected.size());
  MatrixXdR poses(n, 5), ik(n, 6);
  for (int i = 0; i < n; ++i) {
    poses.row(i) = cand.row(selected[i]);
    ik.row(i) = cand_ik.row(selected[i]);
  }
  std::vector<int> all(n);
  std::iota(all.begin(), all.end(), 0);
  return predicted_error(design_blocks(m, poses, ik, unknowns, d), w, all);
}

// The relaxation of the search's own criterion (O1: D; I: I) and the chosen set's efficiency;
// with a target error, the relaxation on the position weight bounds n from below.
void certify(const MatrixXdR& blocks, const PlanSetup& s, const DesignWeights& w, PlanRun* r) {
  const bool by_i = s.index == ObservabilityIndex::I;
  if (!s.certificate || !(by_i || s.index == ObservabilityIndex::O1)) return;
  r->certificate = plan_certificate(blocks, s.index, w.total, r->result.selected, s.certificate_tolerance, s.threads);
  if (!(s.target_error_mm > 0)) return;
  RelaxationOptions ro;
  ro.criterion = DesignCriterion::I;
  ro.tolerance = s.certificate_tolerance;
  ro.start = r->result.selected;
  ro.threads = s.threads;
  ro.weight = w.position;
  const Relaxation pos = relax_design(blocks, ro);
  const int by_count = static_cast<int>((blocks.cols() + 5) / 6);  // 6 equations per configuration
  r->target_n_min = std::max(by_count, static_cast<int>(std::ceil(pos.bound / (s.target_error_mm * s.target_error_mm) - 1e-9)));
}

Kinematics nominal_kinematics(const Mechanism& m, const PlanSetup& s) {
  KinematicsOptions ko;
  ko.model = s.model;
  ko.threads = s.threads;
  ko.check_limits = true;
  return Kinematics(m, ErrorVector::Zero(), ko);
}

}  // namespace

PlanOptions plan_search_options(int n, ObservabilityIndex index, PlanMethod method, int threads, int max_cycles,
                                const std::function<void(const PlanProgress&)>& progress, const Eigen::MatrixXd& weight) {
  PlanOptions po;
  po.n = n;
  po.index = index;
  po.method = method;
  po.threads = threads;
  po.max_cycles = max_cycles;
  po.progress = progress;
  if (index == ObservabilityIndex::I) po.weight = weight;
  return po;
}

PlanCertificate plan_certificate(const Eigen::Ref<const MatrixXdR>& blocks, ObservabilityIndex index,
                                 const Eigen::MatrixXd& weight, const std::vector<int>& selected, double tolerance,
                                 int threads) {
  const bool by_i = index == ObservabilityIndex::I;
  RelaxationOptions ro;
  ro.criterion = by_i ? DesignCriterion::I : DesignCriterion::D;
  if (by_i) ro.weight = weight;
  ro.tolerance = tolerance;
  ro.start = selected;
  ro.threads = threads;
  PlanCertificate c;
  c.relaxation = relax_design(blocks, ro);
  c.done = true;
  c.criterion = to_string(ro.criterion);
  c.efficiency = design_efficiency(blocks, selected, c.relaxation, ro.weight);
  const double n = static_cast<double>(selected.size());
  c.bound_per_n = by_i ? c.relaxation.bound : std::exp(c.relaxation.bound / (2.0 * c.relaxation.p));
  c.best_index = by_i ? c.bound_per_n / n : std::sqrt(n) * c.bound_per_n;
  return c;
}

JacobianMethod plan_jacobian(const std::string& name, StructuralModel model) {
  if (name == "auto") return model == StructuralModel::Paper ? JacobianMethod::Paper : JacobianMethod::Exact;
  if (name == "paper" || name == "exact") return jacobian_method_from_string(name);
  throw Error("jacobian: unknown value '" + name + "' (expected auto, paper or exact)");
}

PlanRun plan_measurements(const Mechanism& m, const MatrixXdR* candidates, const PlanSetup& s,
                          const std::function<void(const PlanProgress&)>& progress, const PlanStageFn& stage) {
  const auto t_total = Clock::now();
  auto say = [&](const std::string& st, const std::string& detail) {
    if (stage) stage(st, detail);
  };
  PlanRun r;
  const JacobianMethod jm = begin_run(s, &r);
  const MatrixXdR grid = candidates ? MatrixXdR() : workspace_grid(m);
  const MatrixXdR& cand = candidates ? *candidates : grid;
  check_candidates(cand, s);
  r.n_candidates = static_cast<int>(cand.rows());
  const DesignModel d = design_model(s, &r);

  say("identifiability", std::to_string(s.identifiability_n) + " random grid configurations");
  auto t0 = Clock::now();
  identifiable_columns(m, s, &r);
  const std::vector<int> unknowns = design_unknowns(m, s, d, &r);
  const DesignWeights w = design_weights(m, unknowns, d);
  r.time_identifiability_s = seconds_since(t0);

  say("ik", std::to_string(r.n_candidates) + " candidates");
  t0 = Clock::now();
  const Kinematics kin = nominal_kinematics(m, s);
  const MatrixXdR cand_ik = candidate_ik(kin, cand, s);
  r.time_ik_s = seconds_since(t0);

  const bool by_i = s.index == ObservabilityIndex::I;
  say("jacobians", std::to_string(r.n_candidates) + " x 6 x " +
                       std::to_string(by_i ? r.design_columns.size() : r.columns.size()));
  t0 = Clock::now();
  if (by_i) r.column_scales.assign(r.columns.size(), 1.0);
  MatrixXdR blocks = by_i ? design_blocks(m, cand, cand_ik, unknowns, d) : candidate_blocks(m, cand, s, jm, &r);
  r.time_jacobians_s = seconds_since(t0);

  say("search", r.method + " for " + (s.target_error_mm > 0 ? "a target error" : std::to_string(s.n)) +
                    " configurations on " + r.index);
  t0 = Clock::now();
  r.result = search(blocks, s, w, r.n_candidates, progress);
  check_full_rank(blocks, s, r);
  r.time_search_s = seconds_since(t0);
  r.index_value_unscaled = by_i ? r.result.index_value : unscaled_index(m, cand, s, jm, r);
  r.predicted = by_i ? predicted_error(blocks, w, r.result.selected)
                     : selection_prediction(m, cand, cand_ik, unknowns, d, w, r.result.selected);

  say("certificate", "the continuous relaxation over all candidates");
  t0 = Clock::now();
  certify(blocks, s, w, &r);
  r.time_certificate_s = seconds_since(t0);
  blocks.resize(0, 0);

  say("order", "nearest-neighbour tour in actuator space");
  t0 = Clock::now();
  order_plan(m, kin, cand, cand_ik, &r);
  r.time_order_s = seconds_since(t0);
  r.time_total_s = seconds_since(t_total);
  return r;
}

}  // namespace pdcal
