#include "tfcal/sim/world.hpp"

#include <algorithm>
#include <cmath>

#include "tfcal/core/sound_speed.hpp"

namespace tfcal::sim {

World::World(const WorldConfig& config)
    : config_(config),
      controller_(config.arm, config.controller),
      rng_(config.seed ^ 0xA5A5F00DC0FFEEULL) {
  // The arm is deterministic for its config: a second SimArm has the controller's true model.
  true_model_ = SimArm(config_.arm).true_model();
  sound_speed_ = core::water_sound_speed_marczak(config_.water_temperature_c);
  field_ = TransducerField::shared(config_.transducer, sound_speed_);
  auto& r = config_.reflector;
  const double nn = r.plane.normal.norm();
  r.plane.normal /= nn;
  r.plane.d /= nn;
  const Eigen::Vector3d n = r.plane.normal;
  r.board_centre_mm -= r.plane.signed_distance(r.board_centre_mm) * n;
  r.board_x_axis = (r.board_x_axis - r.board_x_axis.dot(n) * n).normalized();
  config_.true_tool.axis.normalize();
}

core::Transform World::true_flange_T_tool() const {
  return core::tool_transform(config_.true_tool, Eigen::Vector3d::UnitZ());
}

FlangeTruth World::flange_for_joints(const core::Joints& q_rad) const {
  return {.true_base_T_flange = core::forward_kinematics(true_model_, q_rad),
          .reported_base_T_flange = core::forward_kinematics(config_.arm.nominal, q_rad)};
}

BeamGeometry World::beam_geometry() const {
  const core::Transform base_T_flange = controller_.true_flange();
  const Eigen::Vector3d o = base_T_flange * config_.true_tool.tcp_mm;
  const Eigen::Vector3d dir = base_T_flange.linear() * config_.true_tool.axis;
  const auto& r = config_.reflector;
  BeamGeometry g;
  const double denom = r.plane.normal.dot(dir);
  const double height = r.plane.signed_distance(o);  // > 0 on the transducer's side
  if (denom >= -1e-9 || height <= 0) return g;       // beam parallel, pointing away, or TCP behind
  g.hits_plane = true;
  g.water_path_mm = -height / denom;
  g.tilt_deg = std::acos(std::clamp(-denom, -1.0, 1.0)) * core::kRadToDeg;
  g.incidence_point_mm = o + g.water_path_mm * dir;
  const Eigen::Vector3d rel = g.incidence_point_mm - r.board_centre_mm;
  const Eigen::Vector3d y_axis = r.plane.normal.cross(r.board_x_axis);
  const double u = rel.dot(r.board_x_axis), v = rel.dot(y_axis);
  // Each edge cuts the mirror as a half-plane at its distance from the beam axis (the board is
  // much larger than the footprint, so the four edges act independently).
  const double z = g.water_path_mm;
  const TransducerField& f = *field_;
  g.board_coverage =
      f.edge_factor(z, r.board_width_mm / 2 - u) * f.edge_factor(z, r.board_width_mm / 2 + u) *
      f.edge_factor(z, r.board_height_mm / 2 - v) * f.edge_factor(z, r.board_height_mm / 2 + v);
  return g;
}

std::vector<Echo> World::acquire_echoes(double gain_db) {
  int n = 0;
  double jitter = 1.0;
  {
    std::lock_guard lock(mutex_);
    n = ++acquisitions_;
    if (config_.echo.amplitude_jitter > 0) {
      std::normal_distribution<double> g(0.0, config_.echo.amplitude_jitter);
      jitter = std::max(0.0, 1.0 + g(rng_));
    }
  }
  std::vector<Echo> echoes;
  const BeamGeometry g = beam_geometry();
  if (!g.hits_plane) return echoes;
  const TransducerField& f = *field_;
  const auto& e = config_.echo;
  const double gain = std::pow(10.0, gain_db / 20.0);
  const double z = g.water_path_mm;
  // The field model's factors; the water's attenuation is left to the renderer (water_path_mm).
  const double normal = e.amplitude_v * gain * f.normal_amplitude(z);
  const double amp = jitter * normal * f.tilt_factor(z, g.tilt_deg) * g.board_coverage;
  const double delay = 2 * z / sound_speed_ + f.tof_shift_us(z) + e.electronic_delay_us;
  const bool drop = config_.digitizer_faults.drop_echo_at.contains(n);
  if (!drop && amp >= e.detection_floor_v) {
    echoes.push_back({.delay_us = delay,
                      .amplitude_v = amp,
                      .phase_rad = f.carrier_phase_rad(z),
                      .water_path_mm = z});
    // The face–plane multiple: plane → face → plane acts as a mirror at twice the path and twice
    // the tilt; the footprint on the board is taken as the first bounce's.
    const double z2 = 2 * z;
    const double amp2 = jitter * e.second_bounce_ratio * e.amplitude_v * gain *
                        f.normal_amplitude(z2) * f.tilt_factor(z2, 2 * g.tilt_deg) *
                        g.board_coverage;
    if (amp2 >= e.detection_floor_v)
      echoes.push_back(
          {.delay_us = 2 * z2 / sound_speed_ + f.tof_shift_us(z2) + e.electronic_delay_us,
           .amplitude_v = amp2,
           .phase_rad = f.carrier_phase_rad(z2),
           .water_path_mm = z2});
  }
  if (config_.digitizer_faults.spurious_echo_at.contains(n))
    echoes.push_back({.delay_us = 0.6 * delay,
                      .amplitude_v = config_.digitizer_faults.spurious_echo_ratio * normal,
                      .phase_rad = 0.0,
                      .water_path_mm = 0.6 * z});
  return echoes;
}

int World::acquisitions() const {
  std::lock_guard lock(mutex_);
  return acquisitions_;
}

}  // namespace tfcal::sim
