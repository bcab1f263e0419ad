// The mechanism: nominal geometry, the 44 geometric errors, the actual geometry they give,
// mechanism and errors files. Engine units: mm and radians. File units: mm and degrees.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "pdcal/common.hpp"
#include "pdcal/rotation.hpp"

namespace pdcal {

constexpr int kNumErrors = 44;
using ErrorVector = Eigen::Matrix<double, kNumErrors, 1>;

// Indices (0-based) of the 44 errors in the paper's order (docs/reference-mechanism.md).
namespace err {
enum : int {
  g1 = 0, c1x, c1y, c1z, b1x, b1y, b1z, l1, phi1,
  g2 = 9, c2x, c2y, c2z, b2x, b2y, b2z, phi2, l2, l3, l4, l5, g4,
  g3 = 22, c3x, c3y, c3z, b3x, b3y, b3z, phi3, l6, l7, l8, l9, g5,
  tx = 35, ty, tz, x0, y0, z0, a0, b0, c0
};
}  // namespace err

struct ErrorInfo {
  const char* name;  // e.g. "c1x"
  bool angle;        // true: radians in the engine, degrees in files
};
// The 44 errors in order.
const std::array<ErrorInfo, kNumErrors>& error_table();
// Index of an error by its bare name ("c1x"); throws Error on an unknown name.
int error_index(const std::string& name);
// "c1x_mm", "phi1_deg": the key of an error in files.
std::string error_key(int index);

// Which structural constraint fixes the parasitic rotation gamma (docs/reference-mechanism.md).
enum class StructuralModel { Paper, JointAxes };
std::string to_string(StructuralModel m);
StructuralModel structural_model_from_string(const std::string& s);

// One axis of the workspace grid: count values evenly from lo to hi, ends included.
struct GridAxis {
  double lo = 0, hi = 0;
  int count = 1;
  double value(int i) const { return count == 1 ? lo : lo + (hi - lo) * i / (count - 1); }
};

// Nominal geometry (engine units).
struct Nominal {
  std::string name = "reference";
  double d = 150, h = 100;
  std::array<double, 3> phi{90 * kDeg, 45 * kDeg, 135 * kDeg};
  // l[1..9]; l[0] unused so that l[i] is the paper's l_i.
  std::array<double, 10> l{0, 600, 242, 245, 100, 200, 242, 245, 100, 200};
  Vec3 t{0, 0, 80};
  Mat3 reflectors;  // columns M1 M2 M3 in {O3}
  std::array<double, 5> q_lo{0, 280, 280, 140, 140}, q_hi{460, 640, 640, 300, 300};
  std::array<GridAxis, 5> grid{GridAxis{-100, 100, 15}, GridAxis{450, 650, 14}, GridAxis{420, 580, 12},
                               GridAxis{-5 * kDeg, 5 * kDeg, 11}, GridAxis{-5 * kDeg, 5 * kDeg, 11}};
  Nominal();
  Vec3 c(int i) const;  // platform joint i (0..2) in {O2}
  Vec3 b() const { return Vec3(0, 0, h); }
};

// The actual machine: nominal plus errors, all derived quantities precomputed.
// Templated on the scalar so that Ceres Jets give exact derivatives with respect to errors.
template <class T>
struct GeometryT {
  using V3 = Eigen::Matrix<T, 3, 1>;
  using M3 = Eigen::Matrix<T, 3, 3>;
  std::array<V3, 3> w, dw;  // rail directions and d w / d phi
  std::array<V3, 3> b, c;   // slider-to-joint offsets b_i (base), platform joints c_i ({O2})
  std::array<T, 10> l;      // l[1..9]
  std::array<T, 5> dq;      // actuator offsets: actual = commanded + dq
  V3 t;                     // tool origin in {O2}
  V3 p0;                    // base errors: x_model = R0 x_base + p0
  M3 R0;
  double h_nominal;         // the paper's structural model uses the nominal h
};
using Geometry = GeometryT<double>;

template <class T>
GeometryT<T> make_geometry_t(const Nominal& n, const T* e) {
  using std::cos;
  using std::sin;
  GeometryT<T> g;
  const int g_idx[3] = {err::g1, err::g2, err::g3};
  const int phi_idx[3] = {err::phi1, err::phi2, err::phi3};
  const int c_idx[3] = {err::c1x, err::c2x, err::c3x};
  const int b_idx[3] = {err::b1x, err::b2x, err::b3x};
  for (int i = 0; i < 3; ++i) {
    T phi = T(n.phi[i]) + e[phi_idx[i]];
    g.w[i] << cos(phi), sin(phi), T(0);
    g.dw[i] << -sin(phi), cos(phi), T(0);
    Vec3 c = n.c(i), b = n.b();
    for (int k = 0; k < 3; ++k) {
      g.c[i][k] = T(c[k]) + e[c_idx[i] + k];
      g.b[i][k] = T(b[k]) + e[b_idx[i] + k];
    }
    g.dq[i] = e[g_idx[i]];
  }
  g.dq[3] = e[err::g4];
  g.dq[4] = e[err::g5];
  g.l[0] = T(0);
  g.l[1] = T(n.l[1]) + e[err::l1];
  for (int i = 2; i <= 5; ++i) g.l[i] = T(n.l[i]) + e[err::l2 + (i - 2)];
  for (int i = 6; i <= 9; ++i) g.l[i] = T(n.l[i]) + e[err::l6 + (i - 6)];
  for (int k = 0; k < 3; ++k) {
    g.t[k] = T(n.t[k]) + e[err::tx + k];
    g.p0[k] = e[err::x0 + k];
  }
  g.R0 = rot_xyz(e[err::a0], e[err::b0], e[err::c0]);
  g.h_nominal = n.h;
  return g;
}
Geometry make_geometry(const Nominal& n, const ErrorVector& e);

// The mechanism a user works with: nominal geometry, its limits and workspace.
class Mechanism {
 public:
  Mechanism();  // the embedded reference mechanism
  static Mechanism reference() { return Mechanism(); }
  // Parses a mechanism JSON file (mm, degrees). `source` names the file in errors.
  static Mechanism from_json(const std::string& text, const std::string& source);
  static Mechanism from_file(const std::string& path);
  std::string to_json() const;
  const Nominal& nominal() const { return nom_; }
  // Throws Error naming the key when the geometry is not physical.
  void validate(const std::string& source) const;
  // The workspace's centre: the home pose [x y z alpha beta].
  Vec5 home() const;

 private:
  Nominal nom_;
};

// The direction an actuator approaches command q from after standing at `last`: +1 from
// below, -1 from above; `previous` (its last direction) when it does not move.
int approach_direction(double q, double last, int previous) noexcept;

// Errors file: {"errors": {"g1_mm": 0.1, "phi1_deg": 0.01, ...}}; names not given are zero.
ErrorVector errors_from_json(const std::string& text, const std::string& source);
ErrorVector read_errors(const std::string& path);
std::string errors_to_json(const ErrorVector& e);
// The paper's simulation ranges: uniform in [-0.2, 0.2] mm and [-0.02, 0.02] degrees.
ErrorVector random_errors(unsigned seed, double length_mm = 0.2, double angle_deg = 0.02);

}  // namespace pdcal
