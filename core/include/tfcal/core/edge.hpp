#pragma once
// Edge crossing: where the beam axis meets a straight edge of the reflector board.
//
// The flange is translated along a scan direction (base frame, in the board plane) so that the
// beam footprint crosses the edge; the echo amplitude falls from the on-board level to the
// off-board level. A generic sigmoid — an erf step with its centre, width and both levels
// estimated, never the probe's own footprint — locates the half-amplitude crossing s0 along the
// scan. For a footprint symmetric about the beam axis, the half-amplitude point is where the axis
// itself crosses the edge, whatever the footprint's shape.
//
// The observation (fused.hpp): at the crossing pose the beam axis line meets the board plane on
// the edge line.
#include <Eigen/Core>
#include <cstddef>
#include <expected>
#include <span>
#include <system_error>

#include "tfcal/core/pose.hpp"

namespace tfcal::core {

/// One amplitude at scan position s [mm] (the flange's displacement along the scan direction).
struct EdgeSample {
  double position_mm = 0;
  double amplitude = 0;
};

struct EdgeFitOptions {
  /// Amplitude noise model for the weights: σ_k = relative·|A_k| + floor·|high − low|. Only the
  /// relative weights matter: the covariance is scaled by the residual variance.
  double relative_noise = 0.01;
  double floor_noise = 0.005;
  int max_iterations = 100;
};

/// A(s) = low + (high − low)·Φ((s − s0)/w), Φ the standard normal CDF; w < 0 for a falling step.
struct EdgeFit {
  double crossing_mm = 0;        ///< s0, the half-amplitude crossing
  double crossing_sigma_mm = 0;  ///< its 1σ (residual-scaled)
  double width_mm = 0;           ///< |w|; the 10–90 % rise is 2.563·|w|
  bool falling = false;          ///< the amplitude falls as s grows
  double low = 0, high = 0;
  double chi2_per_dof = 0;  ///< weighted residual variance (≈ 1 if the noise model is right)
  std::size_t points_used = 0;
  int iterations = 0;
  bool converged = false;
};

/// Below this width / the mean sample spacing a fitted step is not resolved by the samples.
inline constexpr double kEdgeMinWidthOverSpacing = 0.3;
/// Below this |high − low| / max(|high|, |low|) there is no step (an edge echo falls to the noise).
inline constexpr double kEdgeMinContrast = 0.2;

/// Weighted Levenberg–Marquardt fit of the erf step. Errors: too_few_points (< 6 samples),
/// non_finite_input, degenerate_geometry (no step in the data: the levels do not differ or differ
/// by less than kEdgeMinContrast, the crossing falls outside the scanned range or has fewer than
/// two samples on either side, the fitted width is below kEdgeMinWidthOverSpacing × the sample
/// spacing, or its σ is zero, non-finite or above half the scan).
std::expected<EdgeFit, std::error_code> fit_edge(std::span<const EdgeSample> samples,
                                                 const EdgeFitOptions& options = {});

/// An edge observation: the flange pose at the crossing, the scan direction (base frame, unit),
/// the crossing's 1σ along the scan [mm], and which edge of the board (index into the solver's
/// edge lines; edges are nuisance parameters).
struct EdgeRecord {
  Transform base_T_flange = Transform::Identity();
  Eigen::Vector3d scan_direction{1, 0, 0};
  double crossing_sigma_mm = 0;
  std::size_t edge = 0;
};

/// The flange pose at scan position s: base_T_flange0 translated by s·direction.
Transform edge_scan_pose(const Transform& base_T_flange0, const Eigen::Vector3d& direction,
                         double s_mm);

/// The record of a fitted crossing of the scan that started from base_T_flange0 (s = 0).
EdgeRecord make_edge_record(const Transform& base_T_flange0, const Eigen::Vector3d& direction,
                            const EdgeFit& fit, std::size_t edge);

}  // namespace tfcal::core
