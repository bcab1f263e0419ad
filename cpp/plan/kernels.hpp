// The planning searches' innermost product: one candidate's block J_c (6 x k) times a small
// matrix R (k x w, w <= 48), the same R for all 304,920 candidates of a pass. A general GEMM
// repacks each chunk of blocks for so few columns; this kernel reads each block once and keeps
// the 6 x w result in vector registers.
#pragma once
#include <Eigen/Core>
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

}  // namespace pdcal::detail
