// The tracker's noise estimated from the campaign (internal to cpp/calib; variance.cpp): the
// radial and transverse variance components of the bundle's points from their residuals and
// redundancy numbers (Helmert / Förstner), iterated with the bundle, the repeatability of the
// repeats and the global test on the a posteriori variance factor (docs/measurements.md).
#pragma once
#include <vector>

#include "calib/bundle.hpp"

namespace pdcal {
namespace detail {

// One observed point of the bundle at a solution: its distance from the tracker (mm), its
// squared residual along the line of sight and across it (mm^2), and their redundancy numbers
// (radial in [0, 1], transverse in [0, 2]: the two transverse directions together).
struct PointPart {
  double d = 0, yr = 0, yt = 0, rr = 0, rt = 0;
};
// The parts of every observed point of `in` at `out`, the hat matrix from the whitened point
// Jacobians of the free errors and the tracker pose (with the prior's rows, if any).
std::vector<PointPart> point_parts(const BundleInput& in, const BundleOutput& out);

// One Helmert step: the radial and transverse components of `current` re-estimated from the
// parts. Each component is one scale of its current shape (a + b d), or, when the distances
// span a factor 1.5 and the component's redundancy is at least 100, its constant and per-metre
// parts apart (weighted least squares of the squared residuals). The datasheet is a prior of
// kPriorDof degrees of freedom on the scale. *per_metre says whether a and b were fitted apart.
constexpr double kPriorDof = 10;
TrackerNoise helmert_step(const std::vector<PointPart>& parts, const TrackerNoise& current,
                          const TrackerNoise& datasheet, bool* per_metre);

// The noise model as radial/transverse parts (an isotropic model: both equal to it).
TrackerNoise as_anisotropic(const TrackerNoise& n);

// The chi-square quantile (Wilson-Hilferty; relative error below 1e-3 for dof >= 10).
double chi2_quantile(double p, double dof);

// The points of a solution beyond `thr` sigmas against the model `scale` (the robust one):
// one flag per observed point (in the order of point_parts) and their count.
struct GrossPoints {
  std::vector<bool> is_gross;
  int count = 0;
};
GrossPoints gross_points(const BundleInput& in, const BundleOutput& out, const TrackerNoise& scale, double thr);

// The model `n` with each component rescaled by the median of its points' normalised squared
// residuals (a scale that gross outliers do not move; the datasheet's shape kept).
TrackerNoise robust_rescaled(const std::vector<PointPart>& parts, const TrackerNoise& n);

// The bundle with the noise estimated (IdentifyOptions::estimate_noise) or fixed, with outlier
// rejection when the options ask: solved, the components re-estimated, solved again from the
// restored points until they change by less than 0.5 %; fills *est (also for a fixed model: the
// global test and the repeatability). in->options.noise is left at the model used.
// The estimate is robust: each Helmert step leaves out the points beyond the outlier threshold
// against the components' median scale (robust_rescaled), whether or not they are rejected.
// With rejection off (--keep-outliers) the estimate and its global test are still those of the
// solves that reject (the outliers would swallow them); a last solve at the estimated model then
// takes every point, and *kept_gross counts the points it took back.
BundleOutput run_bundle_estimating(BundleInput* in, std::vector<OutlierPoint>* outliers, NoiseEstimate* est,
                                   int* kept_gross = nullptr);

}  // namespace detail
}  // namespace pdcal
