#pragma once
// The fused records from raw samples (issue 10): a peak-up group (its grid of flange orientations
// and echo amplitudes) becomes one PeakupRecord, an edge-scan group (its flange positions along the
// scan and amplitudes) one EdgeRecord. Raw samples are what tfcald stores and `tfcal solve`
// replays (docs/record-format.md, kinds peakup and edge); these functions are the one derivation
// both use, so both compute the same records from the same doubles.
#include <Eigen/Core>
#include <cstddef>
#include <expected>
#include <span>
#include <system_error>

#include "tfcal/core/edge.hpp"
#include "tfcal/core/peakup.hpp"
#include "tfcal/core/pose.hpp"

namespace tfcal::core {

/// The fit of one peak-up group. `group` is the CSV group number (set by to_fused_problem;
/// fit_peakup_group leaves it 0).
struct PeakupGroupFit {
  long long group = 0;
  PeakupRecord record;
  PeakFit fit;
  std::size_t samples = 0;
};

/// The samples of one peak-up: measured flange poses and amplitudes. (u, v) of each sample = the
/// base-frame rotation vector of R_k R_refᵀ on tilt axes b1, b2 = tangent_basis(n) (the two
/// columns ⟂ the plane normal; the component about n, a spin, is not used); R_ref = the
/// orientation of the sample with the largest amplitude (the first of equals). Returns the fitted
/// record (fit_peak, then make_peakup_record about R_ref; its translation is R_ref's sample's).
/// When fewer than fit_peak's minimum lie above options.floor_fraction, the fit is redone with the
/// floor at kPeakupFallbackFloor (a coarse search grid). Errors: bad_argument (sizes differ, zero
/// normal), too_few_points, non_finite_input,
/// degenerate_geometry (fit_peak's: the grid does not bracket a peak).
/// The floor fit_peakup_group falls back to when too few samples lie above options.floor_fraction.
inline constexpr double kPeakupFallbackFloor = 0.03;

std::expected<PeakupGroupFit, std::error_code> fit_peakup_group(
    std::span<const Transform> base_T_flange, std::span<const double> amplitude,
    const Eigen::Vector3d& plane_normal, const PeakFitOptions& options = {});

/// The fit of one edge-scan group. `edge` = the board edge index given; `record.edge` is that
/// index too from fit_edge_group (to_fused_problem replaces it by the compacted line index).
struct EdgeGroupFit {
  long long group = 0;
  std::size_t edge = 0;
  EdgeRecord record;
  EdgeFit fit;
  std::size_t samples = 0;
};

/// The samples of one edge scan: s_k = (P_k − P̄)·d, d = principal direction of the measured flange
/// positions P_k (sign: towards the last sample), crossing pose = the first sample's orientation at
/// P̄ + s0·d (make_edge_record from that orientation at P̄ along d). Errors: bad_argument (sizes
/// differ), too_few_points (< 6), non_finite_input, degenerate_geometry (all positions equal, or
/// fit_edge's: no step in the data).
std::expected<EdgeGroupFit, std::error_code> fit_edge_group(
    std::span<const Transform> base_T_flange, std::span<const double> amplitude, std::size_t edge,
    const EdgeFitOptions& options = {});

}  // namespace tfcal::core
