#pragma once
// The calibration-problem file (proto/problem.hpp) as the solver's problem. The daemon solves
// through this same conversion, so `tfcal solve --problem` replays a run to the same digits.
#include <cstddef>
#include <expected>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include "tfcal/core/calibration.hpp"
#include "tfcal/core/fused.hpp"
#include "tfcal/core/fused_records.hpp"
#include "tfcal/proto/problem.hpp"
#include "tfcal/proto/solve_json.hpp"

namespace tfcal::core {

/// The TOF-only problem: the file's `tof` records (peakup and edge samples are left out), the plane
/// as given.
CalibrationProblem to_calibration_problem(const proto::ProblemFile& file);

/// The fused problem of a file and what was derived on the way.
struct FusedConversion {
  FusedProblem problem;                 ///< tof + peakups + edges (edge indices compacted 0..K−1)
  std::vector<PeakupGroupFit> peakups;  ///< one per fitted peak-up group, by group number
  std::vector<EdgeGroupFit> edges;      ///< one per fitted crossing, by group number;
                                        ///< record.edge = compacted line, edge = board edge
  std::vector<std::size_t> edge_ids;    ///< board edge index of each compacted edge line
  std::vector<std::string> rejected;    ///< "peakup group 3: <why>" for groups not used
};

/// True when any record is of kind peakup or edge.
bool has_fused_records(const proto::ProblemFile& file);

/// The file as the fused estimator's problem: `tof` records as TofRecord (as
/// to_calibration_problem), each peak-up group fitted (fit_peakup_group with the plane's normal),
/// each edge group fitted (fit_edge_group), the plane, sound speed, TOF offset and nominal tool as
/// given, the noise model from the file's keys (core::FusedNoiseModel's defaults where absent). A
/// group whose fit fails, an edge group whose samples name different board edges, and the crossings
/// of a board edge with fewer than 2 fitted crossings (an edge line needs 2) go to `rejected` with
/// the reason, not an error. Board edge indices are compacted in increasing order (edge_ids). The
/// plane offset d is held fixed (FusedProblem::estimate_plane_offset = false), as the TOF solve
/// holds it. Errors: bad_argument (a zero plane normal while there are peakup or edge records).
std::expected<FusedConversion, std::error_code> to_fused_problem(const proto::ProblemFile& file);

/// The fused solve as the plain data of the result JSON (proto::to_json(FusedSummary),
/// proto::combined_result_json). `baseline`: the TOF-only solve of the same file, whose σ are then
/// split along / across its axis the same way (FusedSummary::baseline_*); null: none.
proto::FusedSummary summarize_fused(const FusedConversion& conversion, const FusedResult& result,
                                    const CalibrationResult* baseline = nullptr);

/// The estimator a file asks for: its `estimator` key, else fused when it has peakup/edge records,
/// else TOF-only.
proto::Estimator file_estimator(const proto::ProblemFile& file);

/// Both solves of one file, as `tfcal solve` and tfcald do them.
struct FileSolution {
  proto::Estimator estimator = proto::Estimator::tof_only;  ///< whose tool is the result
  CalibrationProblem tof_problem;  ///< to_calibration_problem(file): the baseline's problem
  std::expected<CalibrationResult, std::error_code> baseline;  ///< TOF-only on the tof records
  bool fused_attempted = false;  ///< estimator fused, or the file has peakup/edge records
  std::expected<FusedConversion, std::error_code> conversion;  ///< when fused_attempted
  std::expected<FusedResult, std::error_code> fused;           ///< when the conversion succeeded
};

/// Solves the file: the TOF-only baseline always (solve_calibration of to_calibration_problem with
/// `tof_options`), the fused solve (to_fused_problem, solve_fused with `fused_options`) when the
/// estimator is fused or the file has peakup/edge records. `estimator` overrides the file's.
/// Failures are kept in the expected members, never thrown.
FileSolution solve_problem_file(const proto::ProblemFile& file,
                                std::optional<proto::Estimator> estimator = std::nullopt,
                                const SolveOptions& tof_options = {},
                                const FusedOptions& fused_options = {});

/// "TOF-only baseline: too few points (3 tof records, at least 6 needed)" and the like; "" when it
/// solved.
std::string baseline_error_text(const FileSolution& solution);
/// Why the fused side has no result ("" when it solved or was not attempted).
std::string fused_error_text(const FileSolution& solution);

/// The result object (proto::combined_result_json) of a solution: estimator fused → the fused
/// object with "baseline_tof_only"; tof_only → the TOF JSON + "estimator" (+ "fused" when it was
/// solved). `tof_offset_given` as for summarize. An object with "error" when the chosen side
/// failed.
nlohmann::json result_json(const FileSolution& solution, bool tof_offset_given);

}  // namespace tfcal::core
