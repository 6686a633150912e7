#pragma once
// The calibration-problem file (proto/problem.hpp) as the solver's problem. The daemon solves
// through this same conversion, so `tfcal solve --problem` replays a run to the same digits.
#include <cstddef>
#include <expected>
#include <string>
#include <system_error>
#include <vector>

#include "tfcal/core/calibration.hpp"
#include "tfcal/core/fused.hpp"
#include "tfcal/core/fused_records.hpp"
#include "tfcal/proto/problem.hpp"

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

}  // namespace tfcal::core
