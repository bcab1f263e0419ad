// Kinematics of a described mechanism (pdcal/description.hpp): the joint tree cut by its
// closures. FK (actuators -> all joints and the tool pose) by Newton on the closures; IK
// (commanded coordinates -> all joints, so the actuators) by Newton on the closures and the
// commanded coordinates. The steps are least-norm least-squares steps by an eigen-decomposition
// of J J^T with its rank revealed, so redundant closures (a planar loop closed by a 6d pair) and
// redundant arms need no special case. Analytic (geometric) Jacobians. The solvers allocate
// nothing after set-up: every work array is in DescribedData (Pinocchio's Model/Data habit).
// Engine units: mm and rad; a pose is x y z (mm) and alpha beta gamma (rad), R = Rx Ry Rz.
#pragma once
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>

#include "pdcal/description.hpp"

namespace pdcal {

// The solver's square systems are at most kDescribedMaxRows (closure equations plus commanded
// coordinates): fixed-capacity matrices keep the eigen-decomposition's work arrays off the heap.
constexpr int kDescribedMaxRows = 64;
// Rotation rows (closures' and commanded angles') weigh as lever arms of this length (mm per rad).
constexpr double kDescribedRotScale = 100.0;
using DescribedSquare = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kDescribedMaxRows, kDescribedMaxRows>;
using DescribedColumn = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kDescribedMaxRows, 1>;

struct DescribedData {
  std::vector<Eigen::Isometry3d> oMl;  // link placements
  Eigen::Matrix3Xd axis, point;        // per velocity index: world axis and a point on it
  Eigen::MatrixXd J;                   // closures then commanded coordinates, x nv
  Eigen::VectorXd r, dq, q_try;
  Eigen::MatrixXd Jsub;                // the active columns
  DescribedSquare A;                   // Jsub Jsub^T
  DescribedColumn y, z;
  Eigen::SelfAdjointEigenSolver<DescribedSquare> eig;
  Eigen::LDLT<DescribedSquare> ldlt;   // FK's fast path: the passive columns have full rank
  Eigen::PartialPivLU<DescribedSquare> lu;  // ... and as many as the closure equations (a hexapod)
};

struct DescribedSolve {
  bool converged = false;
  int iterations = 0;
  double residual = 0;  // max |closure or coordinate residual| (mm, or rad times 100 mm)
};

class DescribedModel {
 public:
  // Checks that the loops close from the home configuration and the mobility; Error otherwise.
  explicit DescribedModel(Description description);

  const Description& description() const { return d_; }
  int nv() const { return d_.nv; }
  int num_actuators() const { return static_cast<int>(d_.actuated.size()); }
  int num_commanded() const { return static_cast<int>(d_.commanded.size()); }
  int num_closure_equations() const { return m_; }
  // The home configuration, assembled (all velocity indices).
  const Eigen::VectorXd& home() const { return home_; }
  DescribedData make_data() const;

  // Placements and joint axes at q.
  void placements(const Eigen::VectorXd& q, DescribedData& data) const;
  // The tool pose x y z alpha beta gamma of the last placements().
  Vec6 tool_pose(const DescribedData& data) const;
  // The actuator values (mm, rad) contained in q.
  Eigen::VectorXd actuators(const Eigen::VectorXd& q) const;

  // FK: q holds the seed on entry and the solution on return, its actuated entries set to `actuators`.
  DescribedSolve fk(const Eigen::VectorXd& actuators, Eigen::VectorXd& q, DescribedData& data) const;
  // IK: the commanded coordinates (in the order of description().commanded) -> q, seeded.
  DescribedSolve ik(const Eigen::VectorXd& commanded, Eigen::VectorXd& q, DescribedData& data) const;
  // Closure residuals at the last placements() (m-vector: position mm, rotation rad x 100 mm).
  void closure_residual(const DescribedData& data, Eigen::Ref<Eigen::VectorXd> r) const;
  // The closures' geometric Jacobian at the last placements() (m x nv, rotation rows times
  // kDescribedRotScale): both frames' points taken at their own origins (they coincide on a solution).
  void closure_jacobian(const DescribedData& data, Eigen::Ref<Eigen::MatrixXd> J) const;
  // Adds sign times the Jacobian of the world point p, fixed to `link`, in the joint velocities to
  // J3 (3 x nv), and of the link's angular velocity to W3 (3 x nv; 0 rows: not wanted).
  void point_jacobian(const DescribedData& data, int link, const Vec3& p, Eigen::Ref<Eigen::MatrixXd> J3,
                      Eigen::Ref<Eigen::MatrixXd> W3, double sign) const;
  // The velocity indices of the passive (not actuated) joints, ascending.
  const std::vector<int>& passive_dofs() const { return passive_; }
  // The condition number of IK's system at a solution q: the Jacobian of the closures and the
  // commanded coordinates (rotation rows weighed as 100 mm lever arms) in all joint velocities,
  // its largest over its nv-th singular value; infinite at a singularity (the rank below nv).
  double ik_condition(const Eigen::VectorXd& q, DescribedData& data) const;

 private:
  void commanded_rows(const DescribedData& data, const Eigen::VectorXd& target, Eigen::Ref<Eigen::VectorXd> r,
                      Eigen::Ref<Eigen::MatrixXd> J) const;
  void step(Eigen::VectorXd& q, const Eigen::VectorXd& dq) const;
  // Least-norm least-squares solve of J(:, cols) d = -r into data.dq (zero elsewhere).
  void least_norm_step(DescribedData& data, int rows, const std::vector<int>& cols) const;
  DescribedSolve newton(Eigen::VectorXd& q, DescribedData& data, const Eigen::VectorXd* target,
                        const std::vector<int>& cols) const;
  void check_mobility(DescribedData& data) const;

  Description d_;
  int m_ = 0;                               // closure equations
  std::vector<std::vector<int>> chain_;     // per link: the velocity indices moving it
  std::vector<int> dof_joint_;              // per velocity index: its joint
  std::vector<int> passive_, all_;          // velocity indices
  // per joint: k where its axis is the unit vector e_k of its frame (revolute: a rotation of two
  // columns), -1 otherwise (Eigen's angle-axis rotation)
  std::vector<int> unit_axis_;
  Eigen::VectorXd home_;
};

// FK or IK of N rows, each seeded at home: engine units (mm, rad), the poses in the commanded
// coordinates only. A row whose solve fails has converged 0 and its values as Newton left them.
struct DescribedBatch {
  Eigen::MatrixXd poses;      // N x commanded
  Eigen::MatrixXd actuators;  // N x actuators
  Eigen::MatrixXd q;          // N x nv
  std::vector<int> converged;
};
DescribedBatch described_fk(const DescribedModel& model, const Eigen::Ref<const MatrixXdR>& actuators);
DescribedBatch described_ik(const DescribedModel& model, const Eigen::Ref<const MatrixXdR>& poses);
// A description read and checked, by short name or path (Error as read_description).
DescribedModel load_described(const std::string& name_or_path, const std::string& closures_path = "");

// The description's workspace grid (pdcal.workspace): N x commanded, engine units (mm, rad), the
// commanded coordinates in description().commanded's order, the first varying slowest; a commanded
// coordinate without a workspace axis keeps its value at home.
Eigen::MatrixXd described_workspace_grid(const DescribedModel& model);

// Every grid configuration checked: IK from home, the actuator limits, the conditioning.
struct DescribedWorkspaceCheck {
  long long n = 0, reachable = 0, within_limits = 0, failed = 0;
  long long singular = 0;                      // reachable, but IK's system rank-deficient there
  Eigen::VectorXd actuator_min, actuator_max;  // over the reachable configurations (mm, rad)
  double cond_min = 0, cond_median = 0, cond_max = 0;  // ik_condition over the reachable, regular ones
  std::string first_failure;                   // the first unreachable configuration, if any
  // N x (commanded + actuators + 2): the pose, the actuators, the condition number and a status
  // (0 reachable within the limits, 1 reachable outside them, 2 unreachable, 3 singular); engine
  // units; the actuators 0 where unreachable, the condition number 0 where unreachable or singular.
  Eigen::MatrixXd table;
};
DescribedWorkspaceCheck check_described_workspace(const DescribedModel& model);

// The configurations of an analysis (identifiability, validation): every row of `poses` (N x
// commanded, engine units; Error naming a row IK cannot reach), or, when `poses` is empty, up to n
// reachable configurations of the workspace grid in a random order of `seed` (all of them when the
// grid has fewer). IK from home; the solutions q, the poses used in *poses_used.
std::vector<Eigen::VectorXd> described_configurations(const DescribedModel& model, const Eigen::MatrixXd& poses, int n,
                                                     unsigned seed, Eigen::MatrixXd* poses_used);

}  // namespace pdcal
