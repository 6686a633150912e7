#pragma once
// The one world of the simulated cell: the arm and its controller, the hidden true tool, the
// reflector board in the water, the speed of sound, and the echoes the transducer would receive
// from wherever the arm really is. Usable in-process by tests; tfcal-simcell serves it on the
// wires.
#include <cstdint>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "tfcal/core/calibration.hpp"
#include "tfcal/core/plane.hpp"
#include "tfcal/sim/acoustics.hpp"
#include "tfcal/sim/controller.hpp"
#include "tfcal/sim/echo.hpp"
#include "tfcal/sim/modbus_server.hpp"
#include "tfcal/sim/transducer_field.hpp"

namespace tfcal::sim {

/// The reflector: a plane in the base frame and the rectangular board lying in it.
struct ReflectorModel {
  core::Plane plane{{0, 0, 1}, 600.0};            ///< n·x + d = 0, normal towards the transducer
  Eigen::Vector3d board_centre_mm{800, 0, -600};  ///< projected onto the plane
  Eigen::Vector3d board_x_axis{1, 0, 0};          ///< projected into the plane
  double board_width_mm = 300;                    ///< along board_x_axis
  double board_height_mm = 200;
};

struct EchoModelConfig {
  /// Echo of a plane wave returned whole (no diffraction loss), 0 dB gain, no water loss: the
  /// reflector echo is this × the field model's factors (TransducerField).
  double amplitude_v = 0.5;
  /// The face–plane multiple relative to the main echo's reflection, on top of its own
  /// diffraction (as a mirror at twice the path and twice the tilt) and the water loss over it.
  double second_bounce_ratio = 0.3;
  double electronic_delay_us =
      0.0;                         ///< trigger-to-emission delay: the t0 the calibration must know
  double detection_floor_v = 0.0;  ///< echoes below this are not rendered (0: all)
  /// Shot-to-shot fluctuation of the reflector echoes' amplitude (pulser output, coupling,
  /// turbulence): relative σ of one multiplicative Gaussian factor drawn per acquisition (i.e. per
  /// record, after the digitizer's averaging) from the world's seeded RNG and applied to the main
  /// echo and its second bounce alike. 0: off.
  double amplitude_jitter = 0.01;
};

struct DigitizerFaults {
  std::set<int> drop_echo_at;      ///< 1-based acquisition numbers with no reflector echo
  std::set<int> spurious_echo_at;  ///< … with an extra echo at 60 % of the delay
  /// The spurious echo's amplitude relative to the reflector echo at normal incidence at the
  /// same path (a bubble or particle in the beam: −20 dB by default).
  double spurious_echo_ratio = 0.1;
  bool stall = false;  ///< the SCPI peer stops answering
};

struct PulserFaultSwitches {
  bool garble = false;  ///< garbled serial replies
  bool drop = false;    ///< no serial replies
  bool error = false;   ///< error replies
};

struct WorldConfig {
  std::uint64_t seed = 1;
  core::ToolFrame true_tool{{0.8, -1.3, 182.4}, Eigen::Vector3d(0.006, -0.009, 1.0).normalized()};
  ReflectorModel reflector;
  double water_temperature_c = 20.0;
  TransducerModel transducer;
  EchoModelConfig echo;
  DigitizerModel digitizer;
  double digitizer_full_scale_v = 2.0;  ///< ADC range ±V: larger echoes clip
  ArmConfig arm;
  ControllerConfig controller;
  ModbusServerConfig modbus;
  DigitizerFaults digitizer_faults;
  PulserFaultSwitches pulser_faults;
  int scpi_port = 0;         ///< 0: ephemeral
  std::string pulser_table;  ///< path of the pulser command table (TOML)
  std::string pulser_link;   ///< optional symlink to the pty
  double initial_gain_db = 20.0;
};

/// What the beam does at the arm's true pose.
struct BeamGeometry {
  bool hits_plane = false;
  double water_path_mm = 0;  ///< TCP to the plane along the beam (ray model)
  double tilt_deg = 0;       ///< beam vs −normal
  Eigen::Vector3d incidence_point_mm{0, 0, 0};
  /// The board's edges: the product of the field model's edge factors of the four edges (≈ 1
  /// well inside the board, 0 off it; may exceed 1 slightly near an edge, as a real edge echo).
  double board_coverage = 0;
};

/// Where the flange is for a joint vector: the arm's TRUE D–H (where it really is, without the
/// repeatability draw) and what the controller REPORTS for it (the nominal D–H). For studies that
/// score a tool estimate on held-out poses against the hidden truth.
struct FlangeTruth {
  core::Transform true_base_T_flange = core::Transform::Identity();
  core::Transform reported_base_T_flange = core::Transform::Identity();
};

class World {
 public:
  explicit World(const WorldConfig& config);

  ControllerSim& controller() { return controller_; }
  const ControllerSim& controller() const { return controller_; }
  const WorldConfig& config() const { return config_; }
  double sound_speed_mm_per_us() const { return sound_speed_; }
  /// The probe's field model (built at construction, shared between worlds with the same probe).
  const TransducerField& field() const { return *field_; }
  /// The hidden truth, for tests and the truth file.
  core::Transform true_flange_T_tool() const;
  /// The hidden truth for joints q (radians): FK with the true and with the nominal D–H.
  FlangeTruth flange_for_joints(const core::Joints& q_rad) const;
  /// The arm's true D–H table (nominal + the seed's errors).
  const core::RobotModel& true_arm_model() const { return true_model_; }

  BeamGeometry beam_geometry() const;
  /// The echoes of one acquisition at the current true pose, for a receiver gain (dB).
  /// Counts acquisitions (for the fault schedule). Thread-safe.
  std::vector<Echo> acquire_echoes(double gain_db);
  int acquisitions() const;

 private:
  WorldConfig config_;
  ControllerSim controller_;
  double sound_speed_ = 0;
  std::shared_ptr<const TransducerField> field_;
  core::RobotModel true_model_;
  mutable std::mutex mutex_;
  std::mt19937_64 rng_;  ///< amplitude jitter (guarded by mutex_)
  int acquisitions_ = 0;
};

}  // namespace tfcal::sim
