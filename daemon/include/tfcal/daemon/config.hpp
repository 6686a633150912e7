#pragma once
// tfcald's configuration: one TOML file (config/tfcald.toml, config/tfcald-sim.toml), decoded once
// into these typed structs and validated at load (docs/daemon-config.md documents every key).
// Components receive these structs, never string maps. Units: mm, degrees, µs, mm/µs, seconds
// (as std::chrono where they cross an interface).
#include <Eigen/Core>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "tfcal/core/calibration.hpp"
#include "tfcal/core/plane.hpp"
#include "tfcal/proto/pulser_table.hpp"

namespace tfcal::daemon {

struct RobotSection {
  std::string host = "127.0.0.1";
  int port = 5020;
  int unit_id = 1;
  std::chrono::milliseconds response_timeout{250};
  std::chrono::milliseconds watchdog{500};
  std::chrono::milliseconds move_timeout{60000};  ///< one move, including settling
  double speed_percent = 20.0;                    ///< joint speed for movej (0.1 .. 100)
  double tvel_mm_per_s = 100.0;                   ///< Cartesian speed limit (1 .. 5000)
  std::chrono::milliseconds settle{200};          ///< wait after a move before firing
  /// Link drops mid-run: reconnect with back-off, give up (run failed) after this long.
  std::chrono::milliseconds reconnect_give_up{30000};
};

struct PulserSection {
  std::filesystem::path config_file;  ///< pulser config (serial table or manual), relative to the
                                      ///< daemon config's folder
  std::string device_override;     ///< serial device (e.g. the simulator's pty link); "" = file's
  proto::PulserSettings settings;  ///< applied and read back during prepare
};

struct DigitizerSection {
  std::string host = "127.0.0.1";
  int port = 5025;
  int channel = 1;
  std::size_t points = 16384;
  int averages = 16;
  bool word_format = true;
  std::chrono::milliseconds io_timeout{2000};
};

struct TofSection {
  std::string method = "model_fit";     ///< core::signal::parse_tof_method names
  std::optional<double> gate_start_us;  ///< both or neither: search window
  std::optional<double> gate_end_us;
  double detection_margin_db = 15.0;
  int no_echo_retries = 2;  ///< re-acquisitions before a point is skipped
};

/// The reflector: a plane given directly, or fitted (TLS) to contact points from a CSV.
struct PlaneSection {
  std::optional<core::Plane> plane;               ///< n·x + d = 0 in the base frame
  std::filesystem::path contact_points_csv;       ///< x_mm,y_mm,z_mm; used when plane is absent
  Eigen::Vector3d board_centre_mm{800, 0, -600};  ///< board outline, for planning
  Eigen::Vector3d board_x_axis{1, 0, 0};
  double board_width_mm = 300, board_height_mm = 200;
};

struct ProbeSection {
  double frequency_mhz = 25.0;
  double element_diameter_mm = 6.35;
  std::optional<double> focal_length_mm = 133.0;  ///< absent: flat probe
  double tilt_acceptance_deg = 1.0;               ///< largest beam tilt the plan uses
  double water_path_min_mm = 40.0, water_path_max_mm = 100.0;
};

struct WaterSection {
  std::optional<double> temperature_c;          ///< → Marczak sound speed
  std::optional<double> sound_speed_mm_per_us;  ///< or given directly (exactly one of the two)
  double tof_offset_us = 0.0;                   ///< t0 subtracted from every TOF
};

/// The calibration routine: "fused" (TOF on the plane + amplitude peak-ups + board-edge crossings,
/// one joint estimator; docs/fused-acquisition.md) or "tof" (the seed paper's TOF-only routine).
struct AcquisitionSection {
  std::string routine = "fused";
  int points = 100;  ///< TOF points of the "tof" routine (the "fused" one uses fused.tof_points)
  std::uint64_t seed = 1;
  double edge_margin_mm = 20.0;  ///< incidence points this far inside the board outline
  double approach_mm = 50.0;     ///< approach/retract height above the first/last point
};

/// The fused routine's stages (docs/fused-acquisition.md). Peak-up and edge samples are single
/// acquisitions (no no-echo retries: an edge scan's off-board samples have no echo by design).
struct FusedSection {
  int tof_points = 15;  ///< TOF-on-plane records (the axial TCP, the first tool)
  int peakups = 2;      ///< peak-up sites, spins k·360/peakups about the beam
  std::optional<double> peakup_water_path_mm;  ///< default: the focal length (flat: range mid)
  int peakup_search_grid = 5;  ///< the first site's search pass: grid × grid tilts …
  double peakup_search_half_range_deg = 1.0;  ///< … over ±this
  int peakup_grid = 4;                        ///< every site's fine pass
  double peakup_half_range_deg = 0.6;
  int peakup_max_passes = 3;  ///< per site (a pass whose peak is off-centre is redone)
  /// A pass is accepted when its fitted peak lies within this fraction of its half range of the
  /// pass centre; else another pass is centred on it (docs/fused-acquisition.md).
  double peakup_accept_fraction = 0.7;
  std::vector<double> edge_water_paths_mm;  ///< default: focus and focus − 10 mm
  std::vector<double> edge_spins_deg{0, 180};
  double edge_scan_half_length_mm = 2.0;
  int edge_scan_points = 7;
  double edge_spread_mm = 40.0;            ///< crossings of one edge spread over ±this along it
  double robot_position_sigma_mm = 0.011;  ///< the noise model of the joint estimator
  double robot_orientation_sigma_urad = 25.0;
  double tof_sigma_us = 0.0003;
};

struct VerifySection {
  int points = 20;
  std::optional<double> water_path_mm;  ///< default: the focal length (flat probe: the range mid)
};

struct StoreSection {
  std::filesystem::path database = "tfcal.db";  ///< relative to the config's folder
};

struct ServerSection {
  std::string address = "127.0.0.1";
  int port = 5030;
  std::string auth_token;  ///< "" = control verbs from loopback only
  std::size_t max_line_bytes = 4096;
  int max_clients = 64;
  std::chrono::milliseconds idle_timeout{300000};
};

struct LogSection {
  std::string level = "info";  ///< trace, debug, info, warn, error
};

struct DaemonConfig {
  std::string cell_name = "cell-1";  ///< part of every run id; unique per plant
  RobotSection robot;
  PulserSection pulser;
  DigitizerSection digitizer;
  TofSection tof;
  PlaneSection plane;
  ProbeSection probe;
  WaterSection water;
  core::ToolFrame nominal_tool{{0, 0, 180}, {0, 0, 1}};
  AcquisitionSection acquisition;
  FusedSection fused;
  VerifySection verify;
  StoreSection store;
  ServerSection server;
  LogSection log;
  std::filesystem::path source;  ///< the file it was loaded from
};

/// Thrown by load_config / parse_config: what() is "FILE: key: what is wrong".
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Decodes and validates TOML text (`source` names it in errors; relative paths resolve against
/// its folder). Throws ConfigError.
DaemonConfig parse_config(std::string_view toml_text, const std::filesystem::path& source);
DaemonConfig load_config(const std::filesystem::path& path);

}  // namespace tfcal::daemon
