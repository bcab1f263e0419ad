// The planning searches' innermost product: one candidate's block J_c (6 x k) times a small
// matrix R (k x w, w <= 48), the same R for all 304,920 candidates of a pass. A general GEMM
// repacks each chunk of blocks for so few columns; this kernel reads each block once and keeps
// the 6 x w result in vector registers.
#pragma once
#include <Eigen/Core>
#if defined(__AVX__)
#include <immintrin.h>
#endif
#include <cmath>
#include <limits>
#include <vector>

namespace pdcal::detail {

// Four doubles as one vector (GCC/clang vector extension: AVX registers where built for them,
// pairs of SSE2 registers otherwise), loaded and stored unaligned.
typedef double V4 __attribute__((vector_size(32), aligned(8)));

// The widest R of block_times (in vectors of 4 columns).
constexpr int kMaxBlockVectors = 12;

// R (k x w) row by row, each row padded with zeros to 4 * ceil(w / 4) values: the layout of
// block_times.
inline std::vector<double> padded_rows(const Eigen::MatrixXd& R) {
  const Eigen::Index w = R.cols(), wp = (w + 3) / 4 * 4;
  std::vector<double> out(static_cast<std::size_t>(R.rows() * wp), 0.0);
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>, 0, Eigen::OuterStride<>>(
      out.data(), R.rows(), w, Eigen::OuterStride<>(wp)) = R;
  return out;
}

// X (6 rows of 4 NV, row-major) = J (6 rows of k values at `stride`) * Rm (padded_rows of R).
// RG rows at a time: RG x NV independent accumulations (one alone waits on the latency of each
// multiply-add), all in registers, and one load of each row of R for all of them.
template <int NV>
void block_times(const double* J, Eigen::Index stride, int k, const double* Rm, double* X) {
  constexpr int RG = NV <= 3 ? 3 : (NV <= 6 ? 2 : 1);
  for (int i0 = 0; i0 < 6; i0 += RG) {
    V4 acc[RG][NV];
    for (int ii = 0; ii < RG; ++ii)
      for (int v = 0; v < NV; ++v) acc[ii][v] = V4{0.0, 0.0, 0.0, 0.0};
    for (int j = 0; j < k; ++j) {
      const V4* rj = reinterpret_cast<const V4*>(Rm + 4 * NV * j);
      for (int ii = 0; ii < RG; ++ii) {
        const double a = J[(i0 + ii) * stride + j];
        const V4 av = {a, a, a, a};
        for (int v = 0; v < NV; ++v) acc[ii][v] += av * rj[v];
      }
    }
    for (int ii = 0; ii < RG; ++ii)
      for (int v = 0; v < NV; ++v) *reinterpret_cast<V4*>(X + 4 * NV * (i0 + ii) + 4 * v) = acc[ii][v];
  }
}

using BlockTimes = void (*)(const double*, Eigen::Index, int, const double*, double*);

// block_times for NV = 1 .. kMaxBlockVectors vectors (nullptr beyond).
inline BlockTimes block_times_for(int nv) {
  static constexpr BlockTimes kTable[kMaxBlockVectors] = {
      block_times<1>, block_times<2>, block_times<3>, block_times<4>,  block_times<5>,  block_times<6>,
      block_times<7>, block_times<8>, block_times<9>, block_times<10>, block_times<11>, block_times<12>};
  return nv >= 1 && nv <= kMaxBlockVectors ? kTable[nv - 1] : nullptr;
}

// G = I + X X^T (6 x 6, column-major, both triangles) of X: 6 rows of 4 nv values (nv >= 1) (block_times'
// output; the padding columns are zero).
inline void identity_plus_gram(const double* X, int nv, double* g) {
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j <= i; ++j) {
      const V4* a = reinterpret_cast<const V4*>(X + 4 * nv * i);
      const V4* b = reinterpret_cast<const V4*>(X + 4 * nv * j);
      V4 s = a[0] * b[0];
      for (int v = 1; v < nv; ++v) s += a[v] * b[v];
      g[6 * j + i] = g[6 * i + j] = (s[0] + s[1]) + (s[2] + s[3]) + (i == j ? 1.0 : 0.0);
    }
}

// The 6 x 6 symmetric matrices of kLanes candidates side by side: their lower triangles packed
// row by row (entry (i, j), i >= j, at tri(i, j)), each entry one V4 of the kLanes candidates'
// values (the lanes layout of GainState's G_c and Q_c).
constexpr int kLanes = 4;
constexpr int kTri = 21;
constexpr int tri(int i, int j) { return i * (i + 1) / 2 + j; }
// Q(a, b) of a packed symmetric matrix, either order.
constexpr int tri_any(int a, int b) { return a >= b ? tri(a, b) : tri(b, a); }

// x = sqrt(x) lane by lane (in place: a V4 passed by value changes the ABI without AVX).
inline void sqrt4(V4& x) {
#if defined(__AVX__)
  x = reinterpret_cast<V4>(__builtin_ia32_sqrtpd256(reinterpret_cast<__v4df>(x)));
#else
  for (int l = 0; l < 4; ++l) x[l] = std::sqrt(x[l]);
#endif
}

// The gains of kLanes candidates at once, every operation on all lanes (one vector): the
// Cholesky factor G = L L^T, log det G = 2 log prod L_jj, and trace(G^-1 Q) = trace(Y Q Y^T) with
// Y = L^-1. The square roots and divisions of independent candidates overlap instead of forming
// one chain of latencies per candidate. G, Q: kTri vectors each (Q null: the log det only); NaN
// where G is not positive definite.
inline void gains_lanes(const V4* G, const V4* Q, double (&ld)[kLanes], double (&ig)[kLanes]) {
  const V4 one = {1.0, 1.0, 1.0, 1.0}, zero = {0.0, 0.0, 0.0, 0.0};
  V4 L[kTri], inv[6];
  bool ok[kLanes] = {true, true, true, true};
  for (int j = 0; j < 6; ++j) {
    V4 d = G[tri(j, j)];
    for (int k = 0; k < j; ++k) d -= L[tri(j, k)] * L[tri(j, k)];
    for (int l = 0; l < kLanes; ++l) ok[l] = ok[l] && d[l] > 0.0;
    d = d > zero ? d : one;
    sqrt4(d);
    L[tri(j, j)] = d;
    inv[j] = one / L[tri(j, j)];
    for (int i = j + 1; i < 6; ++i) {
      V4 x = G[tri(i, j)];
      for (int k = 0; k < j; ++k) x -= L[tri(i, k)] * L[tri(j, k)];
      L[tri(i, j)] = x * inv[j];
    }
  }
  V4 prod = L[tri(0, 0)];
  for (int j = 1; j < 6; ++j) prod *= L[tri(j, j)];
  for (int l = 0; l < kLanes; ++l) ld[l] = ok[l] ? 2.0 * std::log(prod[l]) : std::numeric_limits<double>::quiet_NaN();
  if (!Q) return;
  V4 Y[kTri];  // Y = L^-1, lower triangular
  for (int i = 0; i < 6; ++i) {
    Y[tri(i, i)] = inv[i];
    for (int j = 0; j < i; ++j) {
      V4 x = zero;
      for (int k = j; k < i; ++k) x -= L[tri(i, k)] * Y[tri(k, j)];
      Y[tri(i, j)] = x * inv[i];
    }
  }
  V4 t = zero;
  for (int i = 0; i < 6; ++i)
    for (int b = 0; b <= i; ++b) {
      V4 yq = zero;
      for (int a = 0; a <= i; ++a) yq += Y[tri(i, a)] * Q[tri_any(a, b)];
      t += yq * Y[tri(i, b)];
    }
  for (int l = 0; l < kLanes; ++l) ig[l] = ok[l] ? t[l] : std::numeric_limits<double>::quiet_NaN();
}

// The same from kLanes column-major 6 x 6 matrices (both triangles held; the lower read):
// g[l] candidate l's G, q[l] its Q (or all null: the log det only).
inline void gains_lanes(const double* const (&g)[kLanes], const double* const (&q)[kLanes], double (&ld)[kLanes],
                        double (&ig)[kLanes]) {
  V4 G[kTri], Q[kTri];
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j <= i; ++j) {
      G[tri(i, j)] = V4{g[0][6 * j + i], g[1][6 * j + i], g[2][6 * j + i], g[3][6 * j + i]};
      if (q[0]) Q[tri(i, j)] = V4{q[0][6 * j + i], q[1][6 * j + i], q[2][6 * j + i], q[3][6 * j + i]};
    }
  gains_lanes(G, q[0] ? Q : nullptr, ld, ig);
}

}  // namespace pdcal::detail
