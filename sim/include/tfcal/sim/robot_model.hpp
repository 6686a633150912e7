#pragma once
// The simulated arm: the controller computes joints with its *nominal* D–H model, the arm moves
// with its *true* (perturbed) D–H model, and the controller reports FK_nominal(encoder joints). So
// the reported flange pose carries the arm's absolute-accuracy error, as an uncalibrated real arm
// does, plus encoder noise on the reported joints and ISO 9283 repeatability noise on the pose
// actually reached. Deterministic for a given seed.
//
// Motion as a controller plans it: movej interpolates in joint space to the inverse-kinematics
// solution nearest the current joints; movel follows the straight Cartesian line (position linear,
// orientation by slerp) and is refused when that line crosses a joint limit or a singularity.
// Every move follows a trapezoidal velocity profile along its path (constant acceleration, cruise,
// constant deceleration), so that every joint stays within its maximum speed at the commanded speed
// fraction and its maximum acceleration (an assumption, unverified; not scaled by the speed
// fraction) and, for movel, the flange within the Cartesian speed limit (docs/simcell.md).
#include <array>
#include <cstdint>
#include <expected>
#include <random>
#include <vector>

#include "tfcal/core/kinematics.hpp"

namespace tfcal::sim {

struct ArmConfig {
  core::RobotModel nominal = core::tx90xl_nominal();
  double dh_length_sigma_mm = 0.1;   ///< systematic error of each d and a (1σ)
  double dh_angle_sigma_deg = 0.01;  ///< systematic error of each θ offset and α (1σ)
  double repeatability_mm = 0.011;   ///< per axis, 1σ (ISO 9283 RP ±0.04 mm ≈ 3.6σ)
  double repeatability_rad = 25e-6;  ///< per axis, 1σ
  /// Per joint at 100 % speed [°/s]: TX90XL values of the ROS-Industrial description (quoting
  /// Stäubli's instruction manual), unverified against Stäubli's data sheet.
  std::array<double, 6> max_joint_speed_deg_s{190, 160, 230, 400, 345, 600};
  /// Per joint [°/s²], the same at every speed fraction. An ASSUMPTION (no Stäubli figure found):
  /// 4 × the joint's maximum speed, i.e. 0.25 s from rest to full speed. Makes small moves cost
  /// ≈ 2·√(Δq/a) instead of nothing. The same assumption as core::MotionTimeModel's (the run-time
  /// estimate of docs/fused-acquisition.md), so that model and this arm time a move alike.
  std::array<double, 6> max_joint_accel_deg_s2{760, 640, 920, 1600, 1380, 2400};
  double encoder_noise_deg = 1e-4;  ///< σ of each reported joint, drawn at every status update
  double time_scale = 1.0;          ///< simulated motion time × this (tests use ≪ 1)
  double settle_s = 0.05;           ///< settling after the motion, before "done"
  /// Start joints: flange facing down 146 mm (TCP of the default tool) above the default board.
  core::Joints home_rad{0, 50 * core::kDegToRad, 15 * core::kDegToRad, 0, 65 * core::kDegToRad, 0};
  std::uint64_t seed = 1;
};

/// Why a move is refused (all are reported as `unreachable` on the register map).
enum class PlanError {
  unreachable,       ///< no IK solution inside the joint ranges
  path_joint_limit,  ///< movel: the straight line leaves the joint ranges
  path_singularity,  ///< movel: the straight line passes (near) a singularity
  bad_speed,         ///< speed fraction or Cartesian speed not positive
};
const char* to_string(PlanError e);

/// movel path checks (nominal model, straight line sampled at a fine step).
struct PathCheck {
  double step_mm = 1.0;              ///< position step along the line
  double step_deg = 0.5;             ///< orientation step along the line
  double min_singular_value = 0.02;  ///< core::min_singular_value (650 mm) below this: refused
  double max_joint_step_deg = 2.0;   ///< a larger joint change between steps: IK discontinuity
};

/// D–H perturbed by Gaussian errors (lengths and angles), drawn from `rng`.
core::RobotModel perturbed_model(const core::RobotModel& nominal, double length_sigma_mm,
                                 double angle_sigma_deg, std::mt19937_64& rng);

/// Not thread-safe; the controller owns it behind its lock.
class SimArm {
 public:
  explicit SimArm(const ArmConfig& config);

  /// movej: joint-space move to the IK solution nearest the current joints. Returns the motion
  /// duration including settling, in (scaled) seconds.
  std::expected<double, PlanError> plan_joint(const core::Transform& base_T_flange_target,
                                              double speed_fraction);
  /// movel: straight-line Cartesian move; `tvel_mm_per_s` limits the flange's linear speed.
  std::expected<double, PlanError> plan_linear(const core::Transform& base_T_flange_target,
                                               double speed_fraction, double tvel_mm_per_s);
  /// Advances the motion by dt seconds (scaled time); returns true when it has arrived.
  bool advance(double dt_s);
  void stop();  ///< halts where it is
  bool moving() const { return moving_; }

  /// The joints the arm is at (the servo's commanded joints; no noise).
  const core::Joints& joints() const { return q_; }
  /// Draws fresh encoder noise: the joints the controller reads until the next call.
  void sample_encoders();
  /// What the controller reports: the encoder joints (joints() + noise of the last sample).
  const core::Joints& reported_joints() const { return q_encoder_; }
  /// FK of the encoder joints with the nominal model.
  core::Transform reported_flange() const;
  /// Where the flange really is: true model + the repeatability draw of the last settle.
  core::Transform true_flange() const;
  const core::RobotModel& true_model() const { return true_model_; }
  const ArmConfig& config() const { return config_; }
  PathCheck& path_check() { return path_check_; }

 private:
  /// Trapezoidal profile of the path parameter s ∈ [0, 1] in unscaled seconds.
  struct Profile {
    double rate = 0;    ///< cruise ds/dt [1/s]
    double accel = 0;   ///< d²s/dt² during the ramps [1/s²]
    double ramp_s = 0;  ///< duration of each ramp
    double total_s = 0;
    double s_at(double t) const;
  };
  static Profile make_profile(double max_rate, double max_accel);
  void start_motion(const Profile& profile);

  ArmConfig config_;
  PathCheck path_check_;
  core::RobotModel true_model_;
  std::mt19937_64 rng_, encoder_rng_;
  core::Joints q_, q_encoder_;
  std::vector<core::Joints> path_;  ///< joint waypoints at equal steps of the path parameter
  Profile profile_;
  double t_ = 0, motion_s_ = 0, settle_s_ = 0;
  bool moving_ = false;
  core::Transform settle_noise_ = core::Transform::Identity();
};

}  // namespace tfcal::sim
