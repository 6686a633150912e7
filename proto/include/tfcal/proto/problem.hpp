#pragma once
// The calibration-problem file (docs/problem-format.md): everything a run solved — records,
// reflector plane, sound speed, TOF offset, nominal tool — in one text document that
// `tfcal solve --problem FILE` replays to the same digits. Pure text encode/decode: no files.
//
// Layout: "key = value" header lines, then a line "[records]" followed by the records CSV of
// docs/record-format.md. Numbers are written in the shortest form that round-trips
// (std::to_chars) and read back exactly (std::from_chars), so a replay sees the same doubles.
#include <array>
#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tfcal/proto/record.hpp"

namespace tfcal::proto {

/// Written: 2 (peak-up and edge records, the noise model, the estimator). Read: 1 and 2.
inline constexpr int kProblemFormatVersion = 2;
inline constexpr int kProblemFormatOldestVersion = 1;

/// Which estimator a solve of the file reports as its result.
enum class Estimator { fused, tof_only };
std::string_view to_string(Estimator e);  ///< "fused", "tof_only"
std::optional<Estimator> parse_estimator(std::string_view s);

struct ProblemFile {
  std::string run_id;                       ///< optional ("" = none)
  std::array<double, 4> plane{0, 0, 1, 0};  ///< nx, ny, nz, d: n·x + d = 0, base frame, mm
  double sound_speed_mm_per_us = 0;
  double tof_offset_us = 0;
  std::array<double, 3> nominal_tcp_mm{0, 0, 0};
  std::array<double, 3> nominal_axis{0, 0, 1};
  std::vector<Record> records;  ///< the records the solver used, in order
  // Version 2, all optional (absent: core::FusedNoiseModel's defaults; the fused estimator when
  // any record is peakup/edge, else TOF-only).
  std::optional<double> robot_position_sigma_mm;       ///< 1σ per axis [mm]
  std::optional<double> robot_orientation_sigma_urad;  ///< 1σ per axis [µrad]
  std::optional<double> tof_sigma_us;                  ///< 1σ of a round-trip TOF [µs]
  std::optional<Estimator> estimator;
};

std::string format_problem(const ProblemFile& problem);

/// Errors name the line and the key or column. Unknown keys and missing required keys
/// (format, plane, sound_speed_mm_per_us, nominal_tcp_mm, nominal_axis, [records]) are errors.
std::expected<ProblemFile, ParseError> parse_problem(std::string_view text);

}  // namespace tfcal::proto
