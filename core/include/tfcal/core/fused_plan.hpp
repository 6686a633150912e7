#pragma once
// Planning of the fused calibration routine (issue 10): peak-up grids and edge scans on the
// reflector board, and a run-time model for a real arm (pure, seeded; no I/O, clocks or logging).
//
// Peak-up (peakup.hpp): at a site on the board the beam of the current tool estimate is put along
// −n at the focus water path and a spin about the beam, then the flange is turned about that
// tool's TCP over a grid of tilts (u, v) about b1, b2 = tangent_basis(n); the amplitude peaks where
// the beam is normal to the board. Edge scan (edge.hpp): the beam along −n is translated across a
// straight edge of the board, from on the board to off it; the half-amplitude crossing locates the
// beam axis on the edge line. Every pose is reach-checked with check_pose (planning.hpp).
//
// Run time (MotionTimeModel): per movej, the slowest joint of a trapezoidal velocity profile
// (speed = max speed × speed fraction, acceleration = the assumed maximum, not scaled by the
// speed fraction: the VAL3 application sets only mdesc.vel, leaving mdesc.accel/decel at their
// default 100 %), plus fixed costs per move: settle (tfcald's robot.settle_ms), the acquisition
// (averages at the pulser's PRF plus the SCPI exchange) and the Modbus command handshake.
// The TX90XL's joint accelerations are NOT published in our references: the default assumes
// each joint reaches its full (100 %) speed in 0.25 s (4 × its max speed) — an assumption,
// unverified, and the SAME assumption as the simulated cell's arm (sim::ArmConfig,
// config/simcell.toml `[robot] max_joint_accel_deg_s2`, docs/simcell.md); see
// docs/fused-acquisition.md.
#include <array>
#include <cstddef>
#include <cstdint>
#include <expected>
#include <string>
#include <system_error>
#include <vector>

#include "tfcal/core/calibration.hpp"
#include "tfcal/core/kinematics.hpp"
#include "tfcal/core/planning.hpp"
#include "tfcal/core/pose.hpp"

namespace tfcal::core {

/// The board's four edges in the plane: 0: u = +W/2, 1: u = −W/2, 2: v = +H/2, 3: v = −H/2 (u
/// along Board::x_axis projected into the plane, v along n × x_axis). point = the edge's midpoint;
/// direction = unit along the edge (+v for edges 0, 1; +u for edges 2, 3); outward = unit in the
/// plane, ⟂ the edge, pointing off the board. The edge line is outward·X − outward·point = 0.
struct BoardEdge {
  std::size_t index = 0;
  Eigen::Vector3d point_mm{0, 0, 0}, direction{0, 1, 0}, outward{1, 0, 0};
  double length_mm = 0;
};
std::array<BoardEdge, 4> board_edges(const Board& board);

/// The fused routine's TOF stage: how many TOF points (plan_acquisition) it takes by default
/// (docs/fused-acquisition.md: the planning study that chose every default below).
inline constexpr int kFusedTofPoints = 15;

struct PeakupPlanOptions {
  int peakups = 2;               ///< sites over the board, spins k·360/peakups about the beam
  double water_path_mm = 133.0;  ///< the focus
  double edge_margin_mm = 40.0;  ///< sites this far inside the outline
  std::uint64_t seed = 3;
  double min_singular_value = 0.05, joint_margin_deg = 5.0;
  double reach_tilt_deg = 2.0;  ///< a site's centre pose must also reach ±this about b1 and b2
  int max_draws_per_site = 50;  ///< redraws of a site's position before the plan fails
  double site_radius_fraction =
      0.6;  ///< first draw: sites on this fraction of the inner half-sizes
  /// The passes the routine runs (plan_peakup_pass arguments; chosen by the planning study): the
  /// first peak-up is one search pass about the prior axis (the nominal, or the TOF estimate),
  /// fitted with PeakFitOptions::floor_fraction = search_floor_fraction; its fit is that
  /// peak-up's record (it finds a peak ≤ 1° off its centre, 0.003° RMS per axis). Every later
  /// peak-up is one fine pass centred on the current estimate.
  int search_grid = 5;
  double search_half_range_deg = 1.0;
  double search_floor_fraction = 0.03;
  int fine_grid = 4;
  double fine_half_range_deg = 0.6;
  /// IK seed of the first pose; plan_peakup_pass seeds from the site's joints when it has them.
  Joints seed_rad{0, 0, 1.5707963267948966, 0, 0.7853981633974483, 0};
};

/// One peak-up: where, and at which spin and water path. centre_nominal/q_rad: the nominal tool's
/// beam along −n through the site (the pose that was reach-checked).
struct PeakupSite {
  int index = 0;
  Eigen::Vector3d incidence_mm{0, 0, 0};
  double spin_deg = 0;
  double water_path_mm = 0;
  Transform centre_nominal = Transform::Identity();
  Joints q_rad{};
};

/// The grid of one peak-up pass. `reference` = the pose that puts `tool`'s beam along −n through
/// the site at its water path and spin; `centre` = reference turned by centre_uv_rad about the
/// tool's TCP (peakup_grid_pose); grid_rad = the kept grid offsets (u, v) ∈ [−h, h]² relative to
/// `centre`, in serpentine order, and poses[k].base_T_flange ==
/// peakup_grid_pose(centre, tool.tcp_mm, tilt_axes_base, grid_rad[k]) (TCP fixed in the base).
/// Unreachable grid points are in dropped_rad (not in grid_rad / poses).
struct PeakupPass {
  int site = 0;
  Eigen::Vector2d centre_uv_rad{0, 0};
  Transform reference = Transform::Identity();
  Transform centre = Transform::Identity();
  Eigen::Matrix<double, 3, 2> tilt_axes_base = Eigen::Matrix<double, 3, 2>::Zero();
  double half_range_deg = 0;
  int grid = 0;
  std::vector<Eigen::Vector2d> grid_rad;
  std::vector<PlannedPose> poses;
  std::vector<Eigen::Vector2d> dropped_rad;
};

/// Sites spread over the board inside the margin: the first draw puts site k at angle
/// 2π(k + φ)/K on an ellipse of site_radius_fraction × the inner half-sizes (φ seeded; one site:
/// the centre), redraws are uniform inside the margin. A site is kept when the nominal tool's
/// centre pose and its ±reach_tilt_deg tilts about b1 and b2 pass check_pose. Errors:
/// bad_argument (options), degenerate_geometry (a site without a reachable draw).
std::expected<std::vector<PeakupSite>, std::error_code> plan_peakup_sites(
    const Board& board, const ToolFrame& nominal, const RobotModel& model,
    const PeakupPlanOptions& options);

/// One grid×grid pass of half range h = half_range_deg about centre_uv_rad (see PeakupPass),
/// reach-checked pose by pose (IK seeded from the previous kept pose). Errors: bad_argument
/// (grid < 3, h ∉ (0, 10°]), too_few_points (fewer than 9 grid points reachable).
std::expected<PeakupPass, std::error_code> plan_peakup_pass(
    const Board& board, const PeakupSite& site, const ToolFrame& tool, const ToolFrame& nominal,
    Eigen::Vector2d centre_uv_rad, double half_range_deg, int grid, const RobotModel& model,
    const PeakupPlanOptions& options);

struct EdgeScanOptions {
  std::vector<double> water_paths_mm{133.0, 123.0};
  std::vector<double> spins_deg{0, 180};
  double half_length_mm = 2.0;  ///< scan positions s ∈ [−L, L] about the predicted crossing
  int points = 7;
  double along_edge_spread_mm = 40.0;  ///< crossings of one edge spread over ±this along it
  double min_singular_value = 0.05, joint_margin_deg = 5.0;
  /// IK seed, and where the scan order starts (the nearest scan first): pass the arm's current
  /// joints.
  Joints seed_rad{0, 0, 1.5707963267948966, 0, 0.7853981633974483, 0};
};

/// One crossing: `start` = the pose that puts `tool`'s beam along −n at the water path and spin
/// through the point of the edge line (the predicted crossing, s = 0); poses[k].base_T_flange ==
/// edge_scan_pose(start, direction, positions_mm[k]), s ascending (on the board → off it);
/// direction = the edge's outward. poses[k].index = k (within the scan).
struct EdgeScan {
  int index = 0;
  std::size_t edge = 0;
  double spin_deg = 0, water_path_mm = 0;
  double along_edge_mm = 0;  ///< where along the edge (from its midpoint, along its direction)
  Eigen::Vector3d direction{1, 0, 0};
  Transform start = Transform::Identity();
  std::vector<double> positions_mm;
  std::vector<PlannedPose> poses;
};

/// plan_edge_scans with its bookkeeping: the scans in acquisition order, which two edges were
/// chosen, how many of each edge's crossings were reachable, and why scans were dropped.
struct EdgeScanPlan {
  std::vector<EdgeScan> scans;
  std::array<std::size_t, 2> edges{0, 2};  ///< the chosen ±u and ±v edge
  std::array<int, 4> reachable{0, 0, 0, 0};
  int planned_per_edge = 0;
  std::vector<std::string>
      dropped;            ///< "edge 0 crossing 3 (133 mm, spin 90°): pose 17 unreachable"
  double travel_rad = 0;  ///< Σ Chebyshev joint distance between the scans' middle poses
};

/// Each edge gets |water paths| × |spins| crossings spread evenly over ±along_edge_spread_mm (each
/// spin's crossings placed symmetrically about the edge's midpoint, so the spin is not correlated
/// with the position along the edge); a scan is kept only when all its poses pass check_pose.
/// Of edges 0/1 and of 2/3 the one with more reachable scans is chosen (ties: the lower index).
/// The kept scans are ordered by order_nearest_neighbour_2opt on their middle poses' joints, from
/// the one nearest seed_rad. Errors: bad_argument (options), degenerate_geometry (fewer than 2
/// reachable crossings on an ±u or ±v edge: fewer than 2 usable edges).
std::expected<EdgeScanPlan, std::error_code> plan_edge_scan_set(const Board& board,
                                                                const ToolFrame& tool,
                                                                const ToolFrame& nominal,
                                                                const RobotModel& model,
                                                                const EdgeScanOptions& options);
/// The scans of plan_edge_scan_set.
std::expected<std::vector<EdgeScan>, std::error_code> plan_edge_scans(
    const Board& board, const ToolFrame& tool, const ToolFrame& nominal, const RobotModel& model,
    const EdgeScanOptions& options);

/// Run time on a real arm (see the header comment and docs/fused-acquisition.md).
struct MotionTimeModel {
  /// ROS-Industrial TX90XL description ("from Staubli instruction manual"), unverified; the
  /// simulated cell's ArmConfig uses the same.
  std::array<double, 6> max_joint_speed_deg_s{190, 160, 230, 400, 345, 600};
  /// ASSUMPTION, UNVERIFIED (not published in our references): full speed in 0.25 s at 100 %,
  /// i.e. 4 × max speed. The same assumption as the simulated cell's arm (sim::ArmConfig
  /// max_joint_accel_deg_s2, config/simcell.toml `[robot] max_joint_accel_deg_s2`): change both.
  std::array<double, 6> max_joint_accel_deg_s2{760, 640, 920, 1600, 1380, 2400};
  double speed_fraction = 0.2;  ///< tfcald robot.speed_percent / 100
  /// false: VAL3 mdesc.accel/decel stay at 100 % whatever mdesc.vel (the VAL3 application sets
  /// only vel); true: accelerations scale with the speed fraction too (more conservative).
  bool acceleration_scales_with_speed = false;
  double settle_s = 0.05;  ///< tfcald robot.settle_ms (tfcald-sim.toml: 50 ms)
  /// 16 averages at a 1 kHz PRF (16 ms) + 4 SCPI round trips (*OPC?, :WAV:PRE?, :WAV:DATA?,
  /// SYST:ERR?) at ~5 ms + 16384 WORD points (32 KiB) at ~1 MB/s effective (~33 ms); estimate.
  double acquisition_s = 0.07;
  /// Modbus: status read + command write (2 round trips), the done state seen on the 20 ms status
  /// poll (mean 10 ms late, + a 4 ms VAL3 cycle), keep-alive writes; estimate.
  double command_overhead_s = 0.035;
};

/// The time of one movej from `from` to `to` [s]: per joint the trapezoidal (or, when the move is
/// too short to reach the speed, triangular) profile, the slowest joint governing; 0 for no motion.
double move_time_s(const MotionTimeModel& model, const Joints& from, const Joints& to);

/// The acquisition time of `averages` shots at `prf_hz` plus `round_trips` × `round_trip_s` and
/// `bytes` at `bytes_per_s` (how MotionTimeModel::acquisition_s is estimated).
double acquisition_time_s(int averages, double prf_hz, int round_trips, double round_trip_s,
                          double bytes, double bytes_per_s);

struct RunTimeEstimate {
  int moves = 0;
  int acquisitions = 0;
  double motion_s = 0, fixed_s = 0, total_s = 0;
};

/// sequence[0] is where the arm starts; every later entry is one move, followed by settle +
/// acquisition; every move pays command_overhead_s.
RunTimeEstimate estimate_run_time(const MotionTimeModel& model,
                                  const std::vector<Joints>& sequence);
/// As above; acquires[i] says whether the move into sequence[i] is followed by an acquisition
/// (approach/retract moves are not). acquires.size() must equal sequence.size() (entry 0 unused).
RunTimeEstimate estimate_run_time(const MotionTimeModel& model, const std::vector<Joints>& sequence,
                                  const std::vector<bool>& acquires);

}  // namespace tfcal::core
