// Tests of the controller-facing calls of the runtime library (pdcal::runtime):
// Compensator::compensate (both methods), ik_solve and Kinematics::fk_solve allocate nothing,
// run a bounded number of iterations, and answer non-finite input with KinCode::InvalidInput
// without writing anything (so no NaN reaches a controller).
//
// Allocations are counted by a replaced global operator new (all forms) and, for Eigen's
// dynamic matrices, which call malloc directly, by the linker's --wrap=malloc/calloc/realloc
// (CMakeLists.txt). Both count only on the calling thread and only inside a CountAllocations
// scope, so every other test of pdcal_tests allocates as before.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <vector>

#include "pdcal/compensation.hpp"
#include "pdcal/described_compensation.hpp"
#include "pdcal/described_errors.hpp"
#include "pdcal/described_kinematics.hpp"
#include "pdcal/simulation.hpp"

namespace {

thread_local bool t_counting = false;
thread_local long long t_allocations = 0;

inline void note_allocation() {
  if (t_counting) ++t_allocations;
}

void* checked(void* p) {
  if (!p) throw std::bad_alloc();
  return p;
}

// Counts the allocations made on this thread while it lives.
class CountAllocations {
 public:
  CountAllocations() {
    t_allocations = 0;
    t_counting = true;
  }
  ~CountAllocations() { t_counting = false; }
  long long count() const { return t_allocations; }
};

}  // namespace

// ---- the replaced allocation functions (counting only inside CountAllocations) ----------
void* operator new(std::size_t n) {
  note_allocation();
  return checked(std::malloc(n ? n : 1));
}
void* operator new[](std::size_t n) {
  note_allocation();
  return checked(std::malloc(n ? n : 1));
}
void* operator new(std::size_t n, std::align_val_t a) {
  note_allocation();
  const std::size_t al = static_cast<std::size_t>(a);
  return checked(std::aligned_alloc(al, (n + al - 1) / al * al));
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
// The nothrow forms too (std::stable_sort's temporary buffer uses them): every new of the
// program then pairs with the free below; the sanitizers report a mismatch otherwise.
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  note_allocation();
  return std::malloc(n ? n : 1);
}
void* operator new[](std::size_t n, const std::nothrow_t& t) noexcept { return operator new(n, t); }
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  note_allocation();
  const std::size_t al = static_cast<std::size_t>(a);
  return std::aligned_alloc(al, (n + al - 1) / al * al);
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t& t) noexcept {
  return operator new(n, a, t);
}
void operator delete(void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t, const std::nothrow_t&) noexcept { std::free(p); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

#ifdef PDCAL_TEST_WRAP_MALLOC
// -Wl,--wrap=malloc: every malloc of the statically linked code (the engine, Eigen's
// aligned_malloc, the tests) comes here first.
extern "C" {
void* __real_malloc(std::size_t n);
void* __real_calloc(std::size_t n, std::size_t s);
void* __real_realloc(void* p, std::size_t n);
void* __wrap_malloc(std::size_t n) {
  note_allocation();
  return __real_malloc(n);
}
void* __wrap_calloc(std::size_t n, std::size_t s) {
  note_allocation();
  return __real_calloc(n, s);
}
void* __wrap_realloc(void* p, std::size_t n) {
  note_allocation();
  return __real_realloc(p, n);
}
}
#endif

using namespace pdcal;

namespace {

constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
constexpr double kInfinity = std::numeric_limits<double>::infinity();

struct Machine {
  Mechanism m;
  ErrorVector e = random_errors(3);
  MatrixXdR poses;    // N x 5 configurations X' of {O2}
  MatrixXdR targets;  // N x 6 nominal tool targets (base frame)
  Machine() {
    poses = random_grid_configurations(m, 200, 11);
    targets = nominal_tool_targets(m, StructuralModel::Paper, poses);
  }
};

const Machine& machine() {
  static const Machine s;
  return s;
}

// Keeps the compiler from eliding an allocation whose memory is not otherwise used.
void escape(const void* p) { asm volatile("" : : "g"(p) : "memory"); }

bool all_finite(const double* v, int n) {
  for (int i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

}  // namespace

TEST(Runtime, AllocationCounterSeesAllocations) {
  // The counter itself works: a vector and an Eigen dynamic matrix are seen.
  long long n_vector = 0, n_eigen = 0;
  {
    CountAllocations c;
    std::vector<double> v(10);
    v[0] = 1;
    escape(v.data());
    n_vector = c.count();
  }
  EXPECT_GE(n_vector, 1);
  {
    CountAllocations c;
    Eigen::MatrixXd a = Eigen::MatrixXd::Zero(7, 7);
    a(0, 0) = 1;
    escape(a.data());
    n_eigen = c.count();
  }
#ifdef PDCAL_TEST_WRAP_MALLOC
  EXPECT_GE(n_eigen, 1);
#else
  (void)n_eigen;  // without --wrap=malloc only operator new is seen
#endif
}

TEST(Runtime, CompensateAllocatesNothingAndIsBounded) {
  const Machine& s = machine();
  for (CompensationMethod meth : {CompensationMethod::Model, CompensationMethod::Paper}) {
    for (StructuralModel model : {StructuralModel::Paper, StructuralModel::JointAxes}) {
      CompensationOptions o;
      o.method = meth;
      o.max_iterations = 12;
      const Compensator comp(s.m, s.e, model, o);  // allocates here, once
      int ok = 0, failed = 0;
      long long allocations = 0;
      {
        CountAllocations count;
        for (Eigen::Index i = 0; i < s.targets.rows(); ++i) {
          double t[5], q[5], g = 0;
          for (int k = 0; k < 5; ++k) t[k] = s.targets(i, k);
          const int rc = comp.compensate(t, q, &g);
          if (rc == 0) {
            ++ok;
            if (!all_finite(q, 5) || !std::isfinite(g)) ++failed;
          }
          CompensationDetail d;
          const KinStatus st = comp.solve(Eigen::Map<const Vec5>(t), &d);
          if (st.ok() && d.iterations > o.max_iterations) ++failed;
        }
        double far[5] = {0, 550, 5000, 0, 0}, q[5] = {1, 2, 3, 4, 5}, g = 7;
        const int rc = comp.compensate(far, q, &g);
        if (rc == 0 || q[0] != 1 || g != 7) ++failed;
        allocations = count.count();
      }
      EXPECT_EQ(allocations, 0) << to_string(meth) << ", " << to_string(model);
      EXPECT_EQ(failed, 0) << to_string(meth) << ", " << to_string(model);
      EXPECT_EQ(ok, s.targets.rows()) << to_string(meth) << ", " << to_string(model);
    }
  }
}

TEST(Runtime, UnreachableTargetReturnsACodeWithinTheIterationBound) {
  const Machine& s = machine();
  Vec5 far;
  far << 0, 550, 5000, 0, 0;
  for (CompensationMethod meth : {CompensationMethod::Model, CompensationMethod::Paper}) {
    CompensationOptions o;
    o.method = meth;
    const Compensator comp(s.m, s.e, StructuralModel::Paper, o);
    CompensationDetail d;
    d.iterations = -1;
    KinStatus st;
    long long allocations = 0;
    {
      CountAllocations count;
      st = comp.solve(far, &d);
      allocations = count.count();
    }
    EXPECT_EQ(allocations, 0);
    EXPECT_FALSE(st.ok());
    EXPECT_NE(static_cast<int>(st.code), 0);
    EXPECT_EQ(d.iterations, -1);  // nothing written on failure
  }
}

TEST(Runtime, InverseAndForwardKinematicsAllocateNothing) {
  const Machine& s = machine();
  const Kinematics k(s.m, s.e);
  const Geometry& g = k.geometry();
  const Nominal& n = s.m.nominal();
  int failed = 0;
  long long allocations = 0;
  {
    CountAllocations count;
    for (Eigen::Index i = 0; i < s.poses.rows(); ++i) {
      const Vec5 pose = s.poses.row(i).transpose();
      IkSolution ik;
      if (!ik_solve(g, pose, StructuralModel::Paper, &ik, &n.q_lo, &n.q_hi).ok()) {
        ++failed;
        continue;
      }
      Kinematics::FkResult fk;
      const KinStatus sf = k.fk_solve(ik.q, nullptr, &fk);
      if (!sf.ok() || fk.iterations > k.options().max_iterations || !fk.X.allFinite()) ++failed;
      // the same machine both ways: FK of the IK commands is the pose asked for
      if (sf.ok() && (fk.X.head<5>() - pose).cwiseAbs().maxCoeff() > 1e-8) ++failed;
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(failed, 0);
}

TEST(Runtime, NonFiniteInputIsInvalidInputAndWritesNothing) {
  const Machine& s = machine();
  const Kinematics k(s.m, s.e);
  const Vec5 home = s.m.home();
  IkSolution good;
  ASSERT_TRUE(ik_solve(k.geometry(), home, StructuralModel::Paper, &good).ok());
  CompensationOptions po;
  po.method = CompensationMethod::Paper;
  const Compensator comps[2] = {Compensator(s.m, s.e, StructuralModel::Paper),
                                Compensator(s.m, s.e, StructuralModel::Paper, po)};
  const int invalid = static_cast<int>(KinCode::InvalidInput);
  for (double bad : {kNan, kInfinity, -kInfinity}) {
    for (int pos = 0; pos < 5; ++pos) {
      int rc[2];
      double q[2][5], gam[2];
      KinCode ik_paper, ik_joint, fk_q, fk_start;
      IkSolution ik;
      ik.gamma = 0.5;
      Kinematics::FkResult fk;
      fk.iterations = -1;
      long long allocations = 0;
      {
        CountAllocations count;
        for (int c = 0; c < 2; ++c) {
          double t[5] = {0, 550, 580, 0, 0};
          t[pos] = bad;
          for (int j = 0; j < 5; ++j) q[c][j] = j + 1;
          gam[c] = 7;
          rc[c] = comps[c].compensate(t, q[c], &gam[c]);
        }
        Vec5 pose = home;
        pose[pos] = bad;
        ik_paper = ik_solve(k.geometry(), pose, StructuralModel::Paper, &ik).code;
        ik_joint = ik_solve(k.geometry(), pose, StructuralModel::JointAxes, &ik).code;
        Vec5 qb = good.q;
        qb[pos] = bad;
        fk_q = k.fk_solve(qb, nullptr, &fk).code;
        Vec6 start = k.start_pose();
        start[pos] = bad;
        fk_start = k.fk_solve(good.q, &start, &fk).code;
        allocations = count.count();
      }
      EXPECT_EQ(allocations, 0);
      for (int c = 0; c < 2; ++c) {
        EXPECT_EQ(rc[c], invalid) << "method " << c << ", coordinate " << pos;
        EXPECT_TRUE(all_finite(q[c], 5));
        EXPECT_EQ(q[c][0], 1);
        EXPECT_EQ(gam[c], 7);
      }
      EXPECT_EQ(ik_paper, KinCode::InvalidInput);
      EXPECT_EQ(ik_joint, KinCode::InvalidInput);
      EXPECT_EQ(ik.gamma, 0.5);
      EXPECT_TRUE(ik.q.allFinite());
      EXPECT_EQ(fk_q, KinCode::InvalidInput);
      EXPECT_EQ(fk_start, KinCode::InvalidInput);
      EXPECT_EQ(fk.iterations, -1);
      EXPECT_TRUE(fk.X.allFinite());
    }
  }
}

TEST(Runtime, CompensateWithASecondStageAllocatesNothing) {
  const Machine& s = machine();
  Calibration cal;
  cal.errors = s.e;
  for (int i = 0; i < 5; ++i) {
    cal.second_stage.tables[i].position_mm = {0, 200, 400, 600};
    cal.second_stage.tables[i].error_mm = {0.01, -0.02, 0.03, 0.0};
    cal.second_stage.tables[i].backlash_mm = 0.05;
  }
  ResidualField& f = cal.second_stage.field;
  f.degree = 2;
  f.exponents = monomials(2);
  f.center << 0, 550, 500, 0, 0;
  f.scale << 100, 100, 80, 0.1, 0.1;
  f.coefficients = Eigen::MatrixXd::Constant(21, 5, 1e-3);
  const Compensator comp(s.m, cal);
  const Compensator geo(s.m, s.e, StructuralModel::Paper);
  long long allocations = 0;
  int ok = 0, differ = 0;
  {
    CountAllocations count;
    for (Eigen::Index i = 0; i < s.targets.rows(); ++i) {
      double t[5], q[5], q0[5], g = 0;
      for (int k = 0; k < 5; ++k) t[k] = s.targets(i, k);
      if (comp.compensate(t, q, &g) == 0) ++ok;
      if (geo.compensate(t, q0, &g) == 0 && std::abs(q[0] - q0[0]) > 1e-6) ++differ;
      CompensationDetail d;
      const int dir[5] = {1, -1, 1, -1, 1};
      (void)comp.solve(Eigen::Map<const Vec5>(t), &d, dir);
    }
    allocations = count.count();
  }
  EXPECT_EQ(allocations, 0);
  EXPECT_EQ(ok, s.targets.rows());
  EXPECT_EQ(differ, s.targets.rows());
}

TEST(Runtime, DescribedFkAndIkAllocateNothing) {
  // The generic kinematics of every shipped description, after set-up (docs/mechanisms.md).
  for (const char* name : {"reference", "hexapod", "ur5", "5bar_linkage"}) {
    const DescribedModel m = load_described(name);
    DescribedData data = m.make_data();
    Eigen::VectorXd q = m.home(), a = m.actuators(m.home()), x(m.num_commanded());
    m.placements(q, data);
    const Vec6 pose = m.tool_pose(data);
    for (int i = 0; i < m.num_commanded(); ++i) x[i] = pose[m.description().commanded[i]] + (i < 3 ? 1.0 : 0.01);
    a[0] += 1.0;
    long long n = 0;
    bool ok_fk = false, ok_ik = false;
    {
      CountAllocations c;
      ok_fk = m.fk(a, q, data).converged;
      q = m.home();
      ok_ik = m.ik(x, q, data).converged;
      n = c.count();
    }
    EXPECT_TRUE(ok_fk && ok_ik) << name;
#ifdef PDCAL_TEST_WRAP_MALLOC
    EXPECT_EQ(n, 0) << name;
#else
    (void)n;
#endif
  }
}

TEST(Runtime, DescribedCompensatorPerMoveAllocatesNothing) {
  // DescribedCompensator::solve and forward (pdcal/described_compensation.hpp) on a machine with
  // errors, after set-up: a short path seeded with the previous solution, a failing call (not
  // finite), and a jump that the seed cannot reach and home can.
  for (const char* name : {"hexapod", "ur5"}) {
    const DescribedModel m = load_described(name);
    Eigen::VectorXd e = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(described_errors(m.description()).size()));
    for (Eigen::Index i = 0; i < e.size(); ++i) e[i] = 0.05 * std::sin(1.7 * static_cast<double>(i));
    DescribedCompensator c(m, e);
    std::vector<double> x(c.home_commanded().data(), c.home_commanded().data() + c.num_commanded());
    std::vector<double> a(c.num_actuators()), back(c.num_commanded());
    const double nan = std::numeric_limits<double>::quiet_NaN();
    int ok = 0, failed = 0;
    long long n = 0;
    {
      CountAllocations count;
      for (int step = 0; step < 20; ++step) {
        x[0] += 0.5;
        x[1] -= 0.3;
        ok += c.solve(x.data(), a.data()).ok() && c.forward(a.data(), back.data()).ok();
      }
      const double bad = x[0];
      x[0] = nan;
      failed += !c.solve(x.data(), a.data()).ok();
      x[0] = bad;
      n = count.count();
    }
    EXPECT_EQ(ok, 20) << name;
    EXPECT_EQ(failed, 1) << name;
    EXPECT_NEAR(back[0], x[0], 1e-8) << name;
#ifdef PDCAL_TEST_WRAP_MALLOC
    EXPECT_EQ(n, 0) << name;
#else
    (void)n;
#endif
  }
}
