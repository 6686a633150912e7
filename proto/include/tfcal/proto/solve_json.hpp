#pragma once
// The result of one tool-frame solve as plain data, and its JSON form: the one definition of the
// `tfcal solve --json` object (README, docs/method.md), shared by the CLI and the daemon.
// Units in the names: mm, deg, mm/µs, µs; vectors in the flange frame unless named otherwise.
#include <array>
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "tfcal/proto/pose.hpp"
#include "tfcal/proto/problem.hpp"

namespace tfcal::proto {

/// One SLSQP run of the cross-check, compared with the exact solution.
struct SlsqpRunSummary {
  bool ran = false;
  std::string start;  ///< "nominal" or "exact"
  bool converged = false;
  int nlopt_code = 0;
  int evaluations = 0;
  double cost_mm2 = 0;
  std::array<double, 3> tcp_mm{};
  std::array<double, 3> axis{};
  double tcp_difference_mm = 0;
  double axis_difference_deg = 0;
  bool agrees = false;
};

struct SolveSummary {
  std::array<double, 3> tcp_mm{};
  std::array<double, 3> axis{};
  std::array<double, 3> tcp_sigma_mm{};
  double axis_sigma_deg = 0;  ///< √(σ₁² + σ₂²), RMS total tilt error
  std::array<double, 2> axis_sigma_principal_deg{};  ///< per principal direction, smallest first
  std::array<std::array<double, 3>, 2> axis_principal_directions{};  ///< unit, ⟂ axis
  double linearisation_ratio = 0;
  bool linearisation_trusted = true;
  double rms_residual_mm = 0;
  double max_abs_residual_mm = 0;
  double residual_sigma_mm = 0;
  std::size_t points_used = 0;
  std::size_t rejected = 0;
  bool converged = false;
  StaubliPose tool;  ///< flange_T_tool as the controller takes it (the one pose type)
  std::array<std::array<double, 4>, 4> flange_T_tool{};  ///< rows
  double sound_speed_mm_per_us = 0;
  double tof_offset_us = 0;
  bool tof_offset_given = false;  ///< false: t0 = 0 was assumed and any real t0 is in the TCP's z
  double initial_cost_mm2 = 0;
  double final_cost_mm2 = 0;
  double reduced_hessian_min_eig = 0;
  bool reduced_hessian_positive = false;
  double condition_number = 0;
  double exact_lagrange_multiplier = 0;
  bool exact_hard_case = false;
  int exact_secular_iterations = 0;
  bool slsqp_ran = false;
  SlsqpRunSummary slsqp;          ///< the run the check rests on (restart if any, else nominal)
  SlsqpRunSummary slsqp_nominal;  ///< from the nominal tool
  SlsqpRunSummary slsqp_restart;  ///< from the exact solution; ran = false when not needed
  double tilt_rms_deg = 0;
  double tilt_max_deg = 0;
  double distance_min_mm = 0;
  double distance_max_mm = 0;
  double distance_std_mm = 0;
};

/// The `tfcal solve --json` object (keys in README and docs/method.md).
nlohmann::json to_json(const SolveSummary& s);

/// One fitted peak-up group of the fused solve.
struct PeakupFitSummary {
  long long group = 0;
  std::size_t samples = 0;
  double peak_amplitude = 0;
  double sigma_deg = 0;  ///< √trace of the peak's 2×2 covariance: its total 1σ tilt
  double log_residual_sigma = 0;
};

/// One fitted edge crossing (scan group) of the fused solve.
struct EdgeFitSummary {
  long long group = 0;
  std::size_t edge = 0;  ///< board edge index (the CSV `edge`)
  std::size_t samples = 0;
  double width_mm = 0;
  double crossing_sigma_mm = 0;
};

/// One edge line of the board (a nuisance parameter of the fused solve).
struct EdgeLineSummary {
  std::size_t edge = 0;  ///< board edge index
  std::size_t crossings = 0;
  double sigma_rotation_deg = 0;
  double sigma_offset_mm = 0;
};

/// The fused tool-frame solve (issue 10) as plain data: made by core::summarize_fused.
struct FusedSummary {
  StaubliPose tool;  ///< flange_T_tool as the controller takes it
  std::array<double, 3> tcp_mm{};
  std::array<double, 3> axis{};
  std::array<std::array<double, 4>, 4> flange_T_tool{};  ///< rows
  std::array<double, 3> tcp_sigma_mm{};
  double tcp_axial_sigma_mm = 0;
  std::array<double, 2> tcp_lateral_sigma_mm{};  ///< principal, largest first
  std::array<std::array<double, 3>, 2> tcp_lateral_directions{};
  double axis_sigma_deg = 0;                         ///< total, √(σ₁² + σ₂²)
  std::array<double, 2> axis_sigma_principal_deg{};  ///< smallest first (as the TOF JSON)
  std::array<std::array<double, 3>, 2> axis_principal_directions{};
  std::size_t tof_records = 0, peakup_records = 0, edge_records = 0;  ///< in the solve
  std::size_t peakup_samples = 0, edge_samples = 0;  ///< raw samples of the fitted groups
  std::vector<EdgeLineSummary> edges;
  double chi2 = 0, dof = 0, covariance_scale = 1;
  double rms_tof_mm = 0, rms_peakup_deg = 0, rms_edge_mm = 0;
  double condition_number = 0;
  int iterations = 0;
  bool converged = false;
  std::string start;
  std::vector<PeakupFitSummary> peakup_fits;
  std::vector<EdgeFitSummary> edge_fits;
  std::vector<std::string> rejected;
  double robot_position_sigma_mm = 0, robot_orientation_sigma_urad = 0, tof_sigma_us = 0;
  double sound_speed_mm_per_us = 0, tof_offset_us = 0;
  /// The TOF-only baseline's σ split along / across its axis (core::tool_sigma of its covariance),
  /// written into "baseline_tof_only" by combined_result_json; baseline_split = false: none.
  bool baseline_split = false;
  double baseline_tcp_axial_sigma_mm = 0;
  std::array<double, 2> baseline_tcp_lateral_sigma_mm{};
};

/// The fused estimator's object: the tool keys at the top ("tool", "tcp_mm", "axis",
/// "flange_T_tool", "spin", the σ keys), "fused": {records, samples, edges, chi2, …, rejected,
/// noise}, "sound_speed_mm_per_us", "tof_offset_us" (docs/method.md).
nlohmann::json to_json(const FusedSummary& s);

/// The result object of `tfcal solve --json`, tfcald's RESULT and `tfcal result` when a solve has
/// a fused side (docs/method.md), with "estimator" naming the one whose tool is at the top:
///  * Estimator::fused: to_json(*fused) + "estimator": "fused" + "baseline_tof_only": today's TOF
///    JSON (to_json(*baseline)) with "tcp_axial_sigma_mm" and "tcp_lateral_sigma_mm" added when
///    fused->baseline_split; null when `baseline` is null (then "baseline_error" says why, if
///    given).
///  * Estimator::tof_only: to_json(*baseline) + "estimator": "tof_only" + (when `fused` is given)
///    "fused": the fused object flattened (its tool and σ keys next to its details).
/// The chosen side must be given (fused for fused, baseline for tof_only); if it is null the object
/// has "estimator" and "error" only.
nlohmann::json combined_result_json(Estimator estimator, const FusedSummary* fused,
                                    const SolveSummary* baseline,
                                    std::string_view baseline_error = {});

}  // namespace tfcal::proto
