#include "tfcal/sim/robot_model.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace tfcal::sim {

const char* to_string(PlanError e) {
  switch (e) {
    case PlanError::unreachable:
      return "unreachable";
    case PlanError::path_joint_limit:
      return "the straight line crosses a joint limit";
    case PlanError::path_singularity:
      return "the straight line crosses a singularity";
    case PlanError::bad_speed:
      return "bad speed";
  }
  return "?";
}

core::RobotModel perturbed_model(const core::RobotModel& nominal, double length_sigma_mm,
                                 double angle_sigma_deg, std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  core::RobotModel m = nominal;
  const double a = angle_sigma_deg * core::kDegToRad;
  for (auto& l : m.links) {
    l.theta_offset_rad += a * g(rng);
    l.d_mm += length_sigma_mm * g(rng);
    l.a_mm += length_sigma_mm * g(rng);
    l.alpha_rad += a * g(rng);
  }
  return m;
}

SimArm::SimArm(const ArmConfig& config)
    : config_(config),
      rng_(config.seed),
      encoder_rng_(config.seed ^ 0x9E3779B97F4A7C15ULL),
      q_(config.home_rad),
      q_encoder_(q_),
      path_{q_} {
  true_model_ = perturbed_model(config_.nominal, config_.dh_length_sigma_mm,
                                config_.dh_angle_sigma_deg, rng_);
  sample_encoders();
}

SimArm::Profile SimArm::make_profile(double max_rate, double max_accel) {
  Profile p;
  if (!(max_rate > 0) || !(max_accel > 0) || !std::isfinite(max_rate) || !std::isfinite(max_accel))
    return p;  // nothing moves (or no finite limit): arrives at once
  p.accel = max_accel;
  if (max_rate * max_rate / max_accel >= 1.0) {  // triangular: never reaches the cruise rate
    p.ramp_s = std::sqrt(1.0 / max_accel);
    p.rate = max_accel * p.ramp_s;
    p.total_s = 2 * p.ramp_s;
  } else {
    p.rate = max_rate;
    p.ramp_s = max_rate / max_accel;
    p.total_s = 1.0 / max_rate + p.ramp_s;
  }
  return p;
}

double SimArm::Profile::s_at(double t) const {
  if (t >= total_s || total_s <= 0) return 1.0;
  if (t <= 0) return 0.0;
  if (t < ramp_s) return 0.5 * accel * t * t;
  if (t <= total_s - ramp_s) return 0.5 * accel * ramp_s * ramp_s + rate * (t - ramp_s);
  const double r = total_s - t;
  return 1.0 - 0.5 * accel * r * r;
}

void SimArm::start_motion(const Profile& profile) {
  profile_ = profile;
  motion_s_ = profile.total_s * config_.time_scale;
  settle_s_ = config_.settle_s * config_.time_scale;
  t_ = 0;
  moving_ = true;
}

std::expected<double, PlanError> SimArm::plan_joint(const core::Transform& target,
                                                    double speed_fraction) {
  if (!(speed_fraction > 0)) return std::unexpected(PlanError::bad_speed);
  const double speed = std::min(speed_fraction, 1.0);
  const core::IkResult ik = core::solve_nearest(config_.nominal, target, q_);
  if (!ik.reachable()) return std::unexpected(PlanError::unreachable);
  // Joint-space interpolation: every intermediate joint vector lies between two vectors inside
  // the (box-shaped) ranges, so the whole path is inside them.
  path_ = {q_, ik.q_rad};
  // Every joint moves by its Δq_i times the path rate: the rate is limited by the slowest joint,
  // the acceleration likewise (synchronised joints, one trapezoid).
  double rate = std::numeric_limits<double>::infinity(), accel = rate;
  for (std::size_t i = 0; i < 6; ++i) {
    const double dq = std::abs(ik.q_rad[i] - q_[i]);
    if (dq <= 0) continue;
    rate = std::min(rate, config_.max_joint_speed_deg_s[i] * core::kDegToRad * speed / dq);
    accel = std::min(accel, config_.max_joint_accel_deg_s2[i] * core::kDegToRad / dq);
  }
  start_motion(make_profile(rate, accel));
  return motion_s_ + settle_s_;
}

std::expected<double, PlanError> SimArm::plan_linear(const core::Transform& target,
                                                     double speed_fraction, double tvel_mm_per_s) {
  if (!(speed_fraction > 0) || !(tvel_mm_per_s > 0)) return std::unexpected(PlanError::bad_speed);
  const double speed = std::min(speed_fraction, 1.0);
  const core::RobotModel& m = config_.nominal;
  if (!core::solve_reachable(m, target, q_).reachable())
    return std::unexpected(PlanError::unreachable);
  const core::Transform start = core::forward_kinematics(m, q_);
  const Eigen::Vector3d p0 = start.translation(), p1 = target.translation();
  const Eigen::Quaterniond r0(start.linear()), r1(target.linear());
  const double length_mm = (p1 - p0).norm();
  const double angle_deg = r0.angularDistance(r1) * core::kRadToDeg;
  const auto& pc = path_check_;
  const int n = std::max({1, static_cast<int>(std::ceil(length_mm / pc.step_mm)),
                          static_cast<int>(std::ceil(angle_deg / pc.step_deg))});
  std::vector<core::Joints> path{q_};
  path.reserve(static_cast<std::size_t>(n) + 1);
  core::Joints q = q_;
  // Joint i moves at |Δq_i|·n·ds/dt within step k: the cruise rate keeps that under its limit on
  // every step, and the ramps' acceleration |Δq_i|·n·d²s/dt² under the joint's acceleration limit
  // (the path-curvature term q''(s)·(ds/dt)² is neglected: small on these short lines).
  double rate = tvel_mm_per_s / std::max(length_mm, 1e-12);
  double accel = std::numeric_limits<double>::infinity();
  const double max_step = pc.max_joint_step_deg * core::kDegToRad;
  for (int k = 1; k <= n; ++k) {
    const double s = static_cast<double>(k) / n;
    core::Transform t = core::Transform::Identity();
    t.translation() = p0 + s * (p1 - p0);
    t.linear() = r0.slerp(s, r1).toRotationMatrix();
    // Seeded from the previous step: the controller follows one continuous IK branch.
    const core::IkResult ik = core::inverse_kinematics(m, t, q);
    if (!ik.converged) return std::unexpected(PlanError::path_singularity);
    const core::Joints qk = core::unwrap_near(ik.q_rad, q);
    double step = 0;
    for (std::size_t i = 0; i < 6; ++i) step = std::max(step, std::abs(qk[i] - q[i]));
    if (step > max_step) return std::unexpected(PlanError::path_singularity);  // branch jump
    if (!core::within_limits(m, qk)) return std::unexpected(PlanError::path_joint_limit);
    if (core::min_singular_value(m, qk) < pc.min_singular_value)
      return std::unexpected(PlanError::path_singularity);
    for (std::size_t i = 0; i < 6; ++i) {
      const double dq_ds = std::abs(qk[i] - q[i]) * n;
      if (dq_ds <= 0) continue;
      rate = std::min(rate, config_.max_joint_speed_deg_s[i] * core::kDegToRad * speed / dq_ds);
      accel = std::min(accel, config_.max_joint_accel_deg_s2[i] * core::kDegToRad / dq_ds);
    }
    path.push_back(qk);
    q = qk;
  }
  path_ = std::move(path);
  start_motion(make_profile(rate, accel));
  return motion_s_ + settle_s_;
}

bool SimArm::advance(double dt_s) {
  if (!moving_) return true;
  t_ += dt_s;
  const double s = motion_s_ <= 0 ? 1.0 : profile_.s_at(t_ / config_.time_scale);
  const double u = s * static_cast<double>(path_.size() - 1);
  const std::size_t k = std::min(static_cast<std::size_t>(u), path_.size() - 1);
  if (k + 1 >= path_.size()) {
    q_ = path_.back();
  } else {
    const double f = u - static_cast<double>(k);
    for (std::size_t i = 0; i < 6; ++i) q_[i] = path_[k][i] + f * (path_[k + 1][i] - path_[k][i]);
  }
  if (t_ < motion_s_ + settle_s_) return false;
  moving_ = false;
  q_ = path_.back();
  path_ = {q_};
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Vector3d dp(g(rng_), g(rng_), g(rng_));
  const Eigen::Vector3d dr(g(rng_), g(rng_), g(rng_));
  settle_noise_ = core::Transform::Identity();
  settle_noise_.translation() = config_.repeatability_mm * dp;
  const Eigen::Vector3d w = config_.repeatability_rad * dr;
  if (w.norm() > 0)
    settle_noise_.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
  return true;
}

void SimArm::stop() {
  moving_ = false;
  path_ = {q_};
}

void SimArm::sample_encoders() {
  q_encoder_ = q_;
  if (!(config_.encoder_noise_deg > 0)) return;
  std::normal_distribution<double> g(0.0, config_.encoder_noise_deg * core::kDegToRad);
  for (auto& q : q_encoder_) q += g(encoder_rng_);
}

core::Transform SimArm::reported_flange() const {
  return core::forward_kinematics(config_.nominal, q_encoder_);
}

core::Transform SimArm::true_flange() const {
  const core::Transform t = core::forward_kinematics(true_model_, q_);
  core::Transform out = t;
  out.translation() += settle_noise_.translation();
  out.linear() = settle_noise_.linear() * t.linear();
  return out;
}

}  // namespace tfcal::sim
