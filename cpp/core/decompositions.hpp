// Eigen's dense decompositions of Eigen::MatrixXd, compiled once (core/decompositions.cpp) instead
// of in every source that uses them: each is several seconds of compile time a source (JacobiSVD
// about 8 s, SelfAdjointEigenSolver 7 s, ColPivHouseholderQR 4 s, GCC -O3), and the engine used
// each in up to ten sources (docs/benchmarks.md, "Build and test times"). Include this header
// instead of <Eigen/SVD>, <Eigen/Eigenvalues> or <Eigen/QR> wherever one of these is used.
//
// The code is the same: an implicit instantiation in each source was a weak copy of which the
// linker kept one; now there is one, compiled with the engine's options (its SIMD level among
// them, which every object of a link shares: CMakeLists.txt).
//
// Declared here for MatrixXd input only: a solver constructed from an expression (0.5 * (S + S^T))
// instantiates its compute() for that expression again; pass a MatrixXd.
#pragma once
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>

#define PDCAL_EIGEN_DECOMPOSITIONS(EXTERN)                                                                    \
  EXTERN template class Eigen::JacobiSVD<Eigen::MatrixXd>;                                                    \
  EXTERN template class Eigen::ColPivHouseholderQR<Eigen::MatrixXd>;                                          \
  EXTERN template Eigen::ColPivHouseholderQR<Eigen::MatrixXd>&                                                \
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd>::compute(const Eigen::EigenBase<Eigen::MatrixXd>&);             \
  EXTERN template void Eigen::ColPivHouseholderQR<Eigen::MatrixXd>::_solve_impl(const Eigen::VectorXd&,        \
                                                                                Eigen::VectorXd&) const;       \
  EXTERN template class Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>;                                       \
  EXTERN template Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>&                                             \
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>::compute(const Eigen::EigenBase<Eigen::MatrixXd>&, int);     \
  EXTERN template class Eigen::LLT<Eigen::MatrixXd>;                                                          \
  EXTERN template Eigen::LLT<Eigen::MatrixXd>& Eigen::LLT<Eigen::MatrixXd>::compute(                          \
      const Eigen::EigenBase<Eigen::MatrixXd>&);

PDCAL_EIGEN_DECOMPOSITIONS(extern)
