#include "app/commands_plan.hpp"

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>

#include "pdcal/errormodel.hpp"
#include "pdcal/simulation.hpp"
#include "core/parallel.hpp"
#include "core/random.hpp"
#include "plan/space_filling.hpp"
#include "core/table.hpp"

namespace pdcal {

namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}
std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

JacobianMethod resolve_jacobian(const std::string& name, StructuralModel model) {
  if (name == "auto") return model == StructuralModel::Paper ? JacobianMethod::Paper : JacobianMethod::Exact;
  if (name == "paper" || name == "exact") return jacobian_method_from_string(name);
  throw Error("jacobian: unknown value '" + name + "' (expected auto, paper or exact)");
}

nlohmann::ordered_json finite_or_null(double v) {
  if (std::isfinite(v)) return v;
  return nullptr;
}

}  // namespace

// ---- run order ---------------------------------------------------------------------------

double path_length(const MatrixXdR& q, const Vec5& start, const std::vector<int>& order) {
  double len = 0;
  Vec5 prev = start;
  for (int i : order) {
    const Vec5 cur = q.row(i).transpose();
    len += (cur - prev).norm();
    prev = cur;
  }
  return len;
}

std::vector<int> actuator_tour(const MatrixXdR& q, const Vec5& start) {
  const int n = static_cast<int>(q.rows());
  if (q.cols() != 5) throw Error("actuator_tour: commands must be n x 5");
  std::vector<int> order;
  std::vector<char> used(n, 0);
  Vec5 cur = start;
  for (int step = 0; step < n; ++step) {
    int best = -1;
    double bd = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n; ++i) {
      if (used[i]) continue;
      const double d = (q.row(i).transpose() - cur).norm();
      if (d < bd) {
        bd = d;
        best = i;
      }
    }
    used[best] = 1;
    order.push_back(best);
    cur = q.row(best).transpose();
  }
  // 2-opt on the open path with the start (home) fixed: node 0 is the start.
  auto pt = [&](int pos) -> Vec5 { return pos < 0 ? start : Vec5(q.row(order[pos]).transpose()); };
  bool improved = true;
  for (int pass = 0; improved && pass < 100; ++pass) {
    improved = false;
    for (int i = 0; i < n - 1; ++i) {
      for (int j = i + 1; j < n; ++j) {
        // Reverse order[i..j]: edges (i-1, i) and (j, j+1) become (i-1, j) and (i, j+1).
        const Vec5 a = pt(i - 1), b = pt(i), c = pt(j);
        double before = (b - a).norm(), after = (c - a).norm();
        if (j + 1 < n) {
          const Vec5 d = pt(j + 1);
          before += (d - c).norm();
          after += (d - b).norm();
        }
        if (after < before - 1e-9) {
          std::reverse(order.begin() + i, order.begin() + j + 1);
          improved = true;
        }
      }
    }
  }
  return order;
}

// ---- planning ----------------------------------------------------------------------------

namespace {

// The setup as names in the run, and the checks that need no candidates.
JacobianMethod begin_run(const PlanSetup& s, PlanRun* r) {
  r->index = to_string(s.index);
  r->method = s.random ? "Random" : to_string(s.method);
  r->model = to_string(s.model);
  const JacobianMethod jm = resolve_jacobian(s.jacobian, s.model);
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

// ---- full rank (issue 25) ------------------------------------------------------------------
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

// The chosen set below full rank: an error in the user's terms (the equations, the unknowns,
// how many configurations are needed).
void check_full_rank(const MatrixXdR& blocks, const PlanSetup& s, const PlanRun& r) {
  const int p = static_cast<int>(blocks.cols()), rank = r.result.rank;
  if (rank >= p) return;
  const int n = static_cast<int>(r.result.selected.size());
  const std::string unknowns =
      s.index == ObservabilityIndex::I
          ? std::to_string(p) + " unknowns (" + std::to_string(p - 6) + " identifiable errors plus the 6 of the tracker pose)"
          : std::to_string(p) + " identifiable errors (the " + r.index + " index's columns)";
  std::string msg = "n: " + std::to_string(n) + " configurations give " + std::to_string(n) + " x 6 = " +
                    std::to_string(6 * n) + " equations, which determine only " + std::to_string(rank) + " of the " +
                    unknowns;
  const std::string& src = s.candidates_source;
  const std::string over = src == "workspace grid" ? "the workspace grid"
                           : src == "candidates"   ? "the candidates"
                                                   : "the candidates of " + src;
  const int need = full_rank_size(blocks, s.threads);
  if (need == 0)
    msg += "; " + over + " together do not determine them: give more varied ones";
  else
    msg += "; at least " + std::to_string(std::max(need, n + 1)) + " configurations are needed (the fewest with " +
           "which the greedy search over " + over + " determines them all)";
  throw Error(msg);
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

// The seeded baseline: n distinct candidates (Rng::unmixed(seed), index = bits() % N,
// repeats drawn again), scored by a full SVD.
PlanResult random_baseline(const MatrixXdR& blocks, const PlanSetup& s, int n_candidates, const PlanOptions& po) {
  Rng rng = Rng::unmixed(s.seed);
  PlanResult res;
  for (std::uint64_t c : distinct_indices(rng, s.n, static_cast<std::uint64_t>(n_candidates), IndexDraw::Modulo))
    res.selected.push_back(static_cast<int>(c));
  const SetScore sc = set_score_svd(blocks, res.selected, s.index, po.rank_tol);
  res.index_value = s.index == ObservabilityIndex::I ? i_index(blocks, po.weight, res.selected) : sc.value;
  res.rank = sc.rank;
  res.exact_evaluations = 0;
  res.pruned = 0;
  return res;
}

// Step 5: the search (or the baseline); with a target error, the I search up to
// target_max_n that stops at the first set whose predicted position error reaches it.
PlanResult search(const MatrixXdR& blocks, const PlanSetup& s, const DesignWeights& w, int n_candidates,
                  const std::function<void(const PlanProgress&)>& progress) {
  PlanOptions po;
  po.n = s.n;
  po.index = s.index;
  po.method = s.method;
  po.threads = s.threads;
  po.max_cycles = s.max_cycles;
  po.progress = progress;
  if (s.index == ObservabilityIndex::I) po.weight = w.total;
  if (s.random) return random_baseline(blocks, s, n_candidates, po);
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
  RelaxationOptions ro;
  ro.criterion = by_i ? DesignCriterion::I : DesignCriterion::D;
  if (by_i) ro.weight = w.total;
  ro.tolerance = s.certificate_tolerance;
  ro.start = r->result.selected;
  ro.threads = s.threads;
  PlanCertificate& c = r->certificate;
  c.relaxation = relax_design(blocks, ro);
  c.done = true;
  c.criterion = to_string(ro.criterion);
  c.efficiency = design_efficiency(blocks, r->result.selected, c.relaxation, ro.weight);
  const double n = static_cast<double>(r->result.selected.size());
  c.bound_per_n = by_i ? c.relaxation.bound : std::exp(c.relaxation.bound / (2.0 * c.relaxation.p));
  c.best_index = by_i ? c.bound_per_n / n : std::sqrt(n) * c.bound_per_n;
  if (!(s.target_error_mm > 0)) return;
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

// ---- outputs -----------------------------------------------------------------------------

std::string plan_to_csv(const PlanRun& r) {
  Table t;
  t.source = "plan";
  const int n = static_cast<int>(r.run_order.size());
  std::vector<std::string> cols{"step", "selection_order", "candidate"};
  MatrixXdR idx(n, 3);
  for (int i = 0; i < n; ++i) {
    idx(i, 0) = i + 1;
    idx(i, 1) = r.run_order[i] + 1;
    idx(i, 2) = r.candidate[i];
  }
  set_table_columns(&t, cols, idx);
  set_table_columns(&t, pose5_columns(), r.poses);
  std::vector<std::string> qc{"gamma_deg"};
  for (auto& c : q_columns()) qc.push_back(c);
  set_table_columns(&t, qc, r.ik);
  return format_table(t);
}

std::string plan_with_drift_checks(const std::string& plan_csv, const Mechanism& m, int every) {
  const Table t = parse_table(plan_csv, "plan");
  const int n = static_cast<int>(t.data.rows());
  const std::vector<int> at = drift_check_positions(n, every);
  const Eigen::Index nc = static_cast<Eigen::Index>(t.columns.size());
  // The home row: its pose and nominal IK, in the plan's units (degrees in the file).
  KinematicsOptions ko;
  ko.check_limits = true;
  const IkSolution home_ik = Kinematics(m, ErrorVector::Zero(), ko).ik(m.home(), "home pose");
  Table home;
  home.columns = t.columns;
  home.data = MatrixXdR::Zero(1, nc);
  set_table_columns(&home, pose5_columns(), m.home().transpose());
  std::vector<std::string> qc{"gamma_deg"};
  for (auto& c : q_columns()) qc.push_back(c);
  Eigen::RowVectorXd g(6);
  g << home_ik.gamma, home_ik.q.transpose();
  set_table_columns(&home, qc, g);
  home.data(0, home.column("candidate")) = -1;
  Table out;
  out.columns = t.columns;
  out.columns.push_back("drift_check");
  out.data = MatrixXdR::Zero(n + static_cast<Eigen::Index>(at.size()), nc + 1);
  Eigen::Index row = 0;
  for (int i = 0, k = 0; i <= n; ++i) {
    for (; k < static_cast<int>(at.size()) && at[static_cast<std::size_t>(k)] == i; ++k, ++row)
      out.data.row(row) << home.data.row(0), 1.0;
    if (i < n) out.data.row(row++) << t.data.row(i), 0.0;
  }
  for (Eigen::Index i = 0; i < out.data.rows(); ++i) out.data(i, out.column("step")) = static_cast<double>(i + 1);
  return format_table(out);
}

namespace {

// The predicted error, the certificate and the target of the summary JSON.
void design_json(const PlanRun& r, nlohmann::ordered_json& j) {
  nlohmann::ordered_json pe;
  pe["position_mm"] = finite_or_null(r.predicted.position_mm);
  pe["orientation_deg"] = finite_or_null(r.predicted.orientation_deg);
  pe["lever_mm"] = r.lever_mm;
  pe["repeats"] = r.repeats;
  pe["tracker_noise"] = nlohmann::ordered_json::parse(tracker_noise_json(r.noise));
  pe["unknowns"] = r.design_columns;
  j["predicted_error"] = pe;
  const PlanCertificate& c = r.certificate;
  if (c.done) {
    const Relaxation& x = c.relaxation;
    nlohmann::ordered_json cj;
    cj["criterion"] = c.criterion;
    cj["efficiency"] = finite_or_null(c.efficiency.upper);
    cj["efficiency_lower"] = finite_or_null(c.efficiency.lower);
    cj["best_index"] = finite_or_null(c.best_index);
    cj["bound_per_n"] = finite_or_null(c.bound_per_n);
    cj["relaxation"] = {{"value", finite_or_null(x.value)}, {"bound", finite_or_null(x.bound)},
                        {"gap", finite_or_null(x.gap)},     {"tolerance", x.tolerance},
                        {"converged", x.converged},         {"rounds", x.rounds},
                        {"iterations", x.iterations},       {"active", x.support.size()}};
    j["certificate"] = cj;
  } else {
    j["certificate"] = nullptr;
  }
  if (r.target_error_mm > 0)
    j["target_error"] = {{"target_mm", r.target_error_mm}, {"n", r.result.selected.size()}, {"n_min", r.target_n_min}};
  else
    j["target_error"] = nullptr;
}

// The predicted error, the certificate and the target for the terminal.
void design_text(const PlanRun& r, std::ostringstream& o) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "  predicted mean error after calibration: %.4f mm / %.4f deg (workspace RMS; bundle, tracker pose free, "
                "%d repeats, tracker noise %s, lever %g mm)\n",
                r.predicted.position_mm, r.predicted.orientation_deg, r.repeats, describe_tracker_noise(r.noise).c_str(),
                r.lever_mm);
  if (!std::isfinite(r.predicted.position_mm))
    std::snprintf(buf, sizeof buf, "  predicted mean error after calibration: none (the bundle, tracker pose free, "
                                   "cannot determine every unknown from these configurations)\n");
  o << buf;
  const PlanCertificate& c = r.certificate;
  if (c.done) {
    std::snprintf(buf, sizeof buf,
                  "  %s-efficiency %.3f of the best possible design of %zu (certified >= %.3f; relaxation gap %.2g, "
                  "%d rounds)\n",
                  c.criterion.c_str(), c.efficiency.upper, r.result.selected.size(), c.efficiency.lower,
                  c.relaxation.gap, c.relaxation.rounds);
    o << buf;
  }
  if (r.target_error_mm > 0) {
    std::snprintf(buf, sizeof buf, "  target error %g mm: n = %zu (predicted %.4f mm); no design of fewer than %d reaches it\n",
                  r.target_error_mm, r.result.selected.size(), r.predicted.position_mm, r.target_n_min);
    o << buf;
  }
}

}  // namespace

std::string plan_to_json(const PlanRun& r) {
  nlohmann::ordered_json j;
  j["index"] = r.index;
  j["value"] = finite_or_null(r.result.index_value);
  j["value_unscaled"] = finite_or_null(r.index_value_unscaled);
  j["rank"] = r.result.rank;
  j["n"] = static_cast<int>(r.result.selected.size());
  j["method"] = r.method;
  j["model"] = r.model;
  j["jacobian"] = r.jacobian;
  j["candidates"] = r.candidates_source;
  j["n_candidates"] = r.n_candidates;
  nlohmann::ordered_json sc;
  sc["kind"] = r.scaling;
  nlohmann::ordered_json scales = nlohmann::ordered_json::object();
  for (std::size_t i = 0; i < r.column_keys.size(); ++i) scales[r.column_keys[i]] = r.column_scales[i];
  sc["column_scales"] = scales;
  j["scaling"] = sc;
  j["identifiable"] = r.column_keys;
  j["redundant"] = r.redundant;
  nlohmann::ordered_json hist = nlohmann::ordered_json::array();
  for (const PlanCycle& c : r.result.cycles) {
    nlohmann::ordered_json h;
    h["cycle"] = c.cycle;
    h["set_size"] = c.set_size;
    h["index_after_add"] = finite_or_null(c.index_after_add);
    h["index_best_delete"] = finite_or_null(c.index_best_delete);
    h["deleted"] = c.deleted;
    hist.push_back(h);
  }
  j["history"] = hist;
  j["selected"] = r.result.selected;
  j["run_order"] = r.run_order;
  j["travel_run_order_mm"] = r.travel_run_order_mm;
  j["travel_selection_order_mm"] = r.travel_selection_order_mm;
  j["exact_evaluations"] = r.result.exact_evaluations;
  j["pruned"] = r.result.pruned;
  design_json(r, j);
  nlohmann::ordered_json tm;
  tm["identifiability_s"] = r.time_identifiability_s;
  tm["ik_s"] = r.time_ik_s;
  tm["jacobians_s"] = r.time_jacobians_s;
  tm["search_s"] = r.time_search_s;
  tm["order_s"] = r.time_order_s;
  tm["certificate_s"] = r.time_certificate_s;
  tm["total_s"] = r.time_total_s;
  j["timings"] = tm;
  return j.dump(2) + "\n";
}

std::string format_plan_summary(const PlanRun& r) {
  std::ostringstream o;
  char buf[512];
  const std::string unknowns =
      r.index == "I" ? std::to_string(r.design_columns.size()) + " unknowns (the tracker pose and " +
                           std::to_string(r.design_columns.size() - 6) + " errors)"
                     : std::to_string(r.columns.size()) + " identifiable errors";
  std::snprintf(buf, sizeof buf, "plan: %d of %d candidates (%s), %s on %s, %s, scaling %s\n",
                static_cast<int>(r.result.selected.size()), r.n_candidates, r.candidates_source.c_str(),
                r.method.c_str(), r.index.c_str(), unknowns.c_str(), r.scaling.c_str());
  o << buf;
  std::snprintf(buf, sizeof buf, "  %s = %.6g (rank %d)", r.index.c_str(), r.result.index_value, r.result.rank);
  o << buf;
  if (r.scaling != "none") {
    std::snprintf(buf, sizeof buf, "; unscaled (mm, rad): %.6g", r.index_value_unscaled);
    o << buf;
  }
  o << "\n";
  if (r.index == "OT" && r.scaling == "none")
    o << "  note: OT on unscaled columns (mm and rad) chose sets that identify worse than random ones in the\n"
         "        Monte Carlo of docs/planning.md; --index O1 chose sets that identify better\n";
  design_text(r, o);
  std::snprintf(buf, sizeof buf, "  cycles: %zu, exact evaluations: %lld, pruned: %lld\n", r.result.cycles.size(),
                r.result.exact_evaluations, r.result.pruned);
  o << buf;
  std::snprintf(buf, sizeof buf, "  actuator travel from home: %.1f mm in run order (%.1f mm in selection order)\n",
                r.travel_run_order_mm, r.travel_selection_order_mm);
  o << buf;
  std::snprintf(buf, sizeof buf,
                "  time: identifiability %.2f s, ik %.2f s, jacobians %.2f s, search %.2f s, certificate %.2f s, "
                "total %.2f s\n",
                r.time_identifiability_s, r.time_ik_s, r.time_jacobians_s, r.time_search_s, r.time_certificate_s,
                r.time_total_s);
  o << buf;
  return o.str();
}

// ---- the command ---------------------------------------------------------------------------

PlanSetup plan_setup(const CommonOptions& o, const PlanArgs& a) {
  PlanSetup s;
  s.n = a.n;
  if (a.n <= 0) throw Error("n: must be positive, got " + std::to_string(a.n));
  try {
    s.index = observability_index_from_string(upper(a.index));
  } catch (const Error&) {
    throw Error("index: unknown observability index '" + a.index + "' (expected OT, O1, O2, O3, O4, O5 or I)");
  }
  s.design = a.design;
  s.design.noise.kind = noise_model_from_string(a.noise_model);
  if (!a.tracker_pose.empty()) s.design.tracker_pose_in_base = parse_tracker_pose(a.tracker_pose);
  s.target_error_mm = a.target_error_mm;
  if (a.target_error_mm < 0 || !std::isfinite(a.target_error_mm))
    throw Error("target-error: must be a positive number of mm");
  s.certificate = a.certificate;
  const std::string me = lower(a.method);
  if (me == "sffs")
    s.method = PlanMethod::SFFS;
  else if (me == "greedy")
    s.method = PlanMethod::Greedy;
  else if (me == "exchange")
    s.method = PlanMethod::Exchange;
  else if (me == "random")
    s.random = true;
  else
    throw Error("method: unknown planning method '" + a.method + "' (expected sffs, greedy, exchange, random or maximin)");
  s.seed = a.seed;
  s.model = structural_model_from_string(o.model);
  s.jacobian = a.jacobian;
  resolve_jacobian(a.jacobian, s.model);
  s.scaling = plan_scaling_from_string(a.scaling);
  s.threads = o.threads;
  s.candidates_source = a.candidates.empty() ? "workspace grid" : a.candidates;
  return s;
}

std::string plan_summary_path(const PlanArgs& a) {
  if (!a.summary.empty()) return a.summary;
  if (a.output.empty() || a.output == "-") return "";
  const std::string& p = a.output;
  const std::size_t slash = p.find_last_of('/');
  const std::size_t dot = p.find_last_of('.');
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash)) return p.substr(0, dot) + ".json";
  return p + ".json";
}

MatrixXdR read_plan_candidates(const std::string& path) {
  const MatrixXdR cand = table_columns(read_table(path), pose5_columns());
  if (cand.rows() < 1) throw Error(path + ": no candidate configurations (no data rows)");
  for (Eigen::Index i = 0; i < cand.rows(); ++i)
    if (!cand.row(i).allFinite()) throw Error(path + ": row " + std::to_string(i + 1) + " holds a non-finite value");
  return cand;
}

PlanRun run_plan_command(const CommonOptions& o, const PlanArgs& a,
                         const std::function<void(const PlanProgress&)>& progress, const PlanStageFn& stage) {
  if (a.output.empty()) throw Error("plan: an output CSV is required (-o PLAN.csv)");
  const PlanSetup s = plan_setup(o, a);
  const Mechanism m = load_mechanism(o);
  const MatrixXdR cand = a.candidates.empty() ? MatrixXdR() : read_plan_candidates(a.candidates);
  PlanRun r = plan_measurements(m, a.candidates.empty() ? nullptr : &cand, s, progress, stage);
  const std::string csv = a.drift_check_every > 0 ? plan_with_drift_checks(plan_to_csv(r), m, a.drift_check_every)
                                                  : plan_to_csv(r);
  const std::string json = plan_to_json(r);
  write_file_atomic(a.output, csv);
  const std::string sp = plan_summary_path(a);
  if (!sp.empty()) write_file_atomic(sp, json);
  return r;
}

std::string command_plan(const CommonOptions& o, const PlanArgs& a,
                         const std::function<void(const PlanProgress&)>& progress, const PlanStageFn& stage) {
  if (lower(a.method) == "maximin") return command_plan_space_filling(o, a);  // plan/space_filling.hpp
  const PlanRun r = run_plan_command(o, a, progress, stage);
  std::string text = format_plan_summary(r);
  const std::string sp = plan_summary_path(a);
  text += "  wrote " + a.output + (sp.empty() ? "" : " and " + sp) + "\n";
  return text;
}

}  // namespace pdcal
