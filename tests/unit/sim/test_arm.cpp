// The simulated arm as a controller plans it (in-process, no sockets): a well-conditioned start
// above the board, joint limits, nearest-solution movej, movel refused across singularities and
// joint limits, move durations within every joint's speed and the Cartesian limit, encoder noise.
// Expected values come from the data-sheet numbers in the config, from a finite-difference
// Jacobian built here, and from brute-force sampling of the motion — never from the planner.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "tfcal/sim/controller.hpp"
#include "tfcal/sim/world_config.hpp"

namespace tfcal::sim {
namespace {

constexpr double d2r = core::kDegToRad;

// σ_min of the flange Jacobian by finite differences (translation [mm]/650, rotation [rad]) and the
// eigenvalues of JᵀJ: a second derivation of core::min_singular_value.
double fd_min_singular_value(const core::RobotModel& m, const core::Joints& q) {
  Eigen::Matrix<double, 6, 6> j;
  const core::Transform t0 = core::forward_kinematics(m, q);
  for (int i = 0; i < 6; ++i) {
    core::Joints qp = q, qm = q;
    qp[static_cast<std::size_t>(i)] += 1e-6;
    qm[static_cast<std::size_t>(i)] -= 1e-6;
    const core::Transform tp = core::forward_kinematics(m, qp),
                          tm = core::forward_kinematics(m, qm);
    j.block<3, 1>(0, i) = (tp.translation() - tm.translation()) / 2e-6 / 650.0;
    const Eigen::AngleAxisd aa(tp.linear() * tm.linear().transpose());
    j.block<3, 1>(3, i) = aa.axis() * aa.angle() / 2e-6;
  }
  (void)t0;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> es(j.transpose() * j);
  return std::sqrt(std::max(0.0, es.eigenvalues()(0)));
}

double max_abs_diff_deg(const core::Joints& a, const core::Joints& b) {
  double m = 0;
  for (std::size_t i = 0; i < 6; ++i) m = std::max(m, std::abs(a[i] - b[i]) / d2r);
  return m;
}

ArmConfig quiet_arm() {
  ArmConfig a;
  a.encoder_noise_deg = 0;
  a.repeatability_mm = 0;
  a.repeatability_rad = 0;
  return a;
}

// Moves to completion, sampling the joints every dt.
std::vector<core::Joints> run(SimArm& arm, double dt) {
  std::vector<core::Joints> q{arm.joints()};
  for (int i = 0; i < 10000000 && !arm.advance(dt); ++i) q.push_back(arm.joints());
  q.push_back(arm.joints());
  return q;
}

TEST(Arm, StartPoseIsWellConditionedAboveTheBoard) {
  const ArmConfig a;
  const core::RobotModel& m = a.nominal;
  // The old start (0, 0, 90, 0, 45, 0) folds the forearm onto the upper arm: singular.
  const core::Joints old_home{0, 0, 90 * d2r, 0, 45 * d2r, 0};
  EXPECT_LT(fd_min_singular_value(m, old_home), 1e-3);
  EXPECT_LT(core::min_singular_value(m, old_home), 1e-3);
  // The new start: σ_min 0.29 (random joint values inside the ranges: median 0.11, max ≈ 0.6).
  const double s = fd_min_singular_value(m, a.home_rad);
  EXPECT_GT(s, 0.25);
  EXPECT_NEAR(core::min_singular_value(m, a.home_rad), s, 1e-4);
  // For scale (docs/simcell.md quotes this line): σ_min over uniform random joints in the ranges.
  std::mt19937_64 rng(1);
  std::vector<double> random;
  for (int k = 0; k < 4000; ++k) {
    core::Joints q{};
    for (std::size_t i = 0; i < 6; ++i)
      q[i] = std::uniform_real_distribution<double>(m.limits[i].min_rad, m.limits[i].max_rad)(rng);
    random.push_back(core::min_singular_value(m, q));
  }
  std::sort(random.begin(), random.end());
  std::printf("sigma_min(650 mm): home %.3f, old home %.1e, random joints median %.3f, max %.3f\n",
              s, core::min_singular_value(m, old_home), random[random.size() / 2], random.back());
  EXPECT_GT(s, 2 * random[random.size() / 2]);
  // The flange faces down and the default tool's TCP is over the default board (centre
  // (800, 0, −600), 300 × 200 mm), 100–200 mm above it.
  const WorldConfig w;
  const core::Transform f = core::forward_kinematics(m, a.home_rad);
  EXPECT_GT(f.linear().col(2).dot(-Eigen::Vector3d::UnitZ()), 0.999);
  const Eigen::Vector3d tcp = f * w.true_tool.tcp_mm;
  EXPECT_LT(std::abs(tcp.x() - 800), 150);
  EXPECT_LT(std::abs(tcp.y()), 100);
  EXPECT_GT(tcp.z() + 600, 100);
  EXPECT_LT(tcp.z() + 600, 200);
}

TEST(Arm, SmallMovejChangesTheJointsByASmallAmount) {
  for (const core::Joints& start :
       {ArmConfig{}.home_rad, core::Joints{0.3, 40 * d2r, 30 * d2r, 0.2, 60 * d2r, -0.4}}) {
    ArmConfig a = quiet_arm();
    a.home_rad = start;
    SimArm arm(a);
    core::Transform target = core::forward_kinematics(a.nominal, start);
    target.translation() += Eigen::Vector3d(3, 0, 0);  // 3 mm
    ASSERT_TRUE(arm.plan_joint(target, 0.5));
    run(arm, 0.01);
    // 3 mm at ≥ 300 mm from any joint axis is well under 1°; the old planner swung J2 by 75°.
    EXPECT_LT(max_abs_diff_deg(arm.joints(), start), 1.0);
    EXPECT_TRUE(core::forward_kinematics(a.nominal, arm.joints()).isApprox(target, 1e-6));
  }
}

TEST(Arm, MovejTakesTheNearestEquivalentInsideTheRanges) {
  ArmConfig a = quiet_arm();
  a.home_rad[5] = 260 * d2r;  // J6 near its +270° limit
  SimArm arm(a);
  core::Joints q = a.home_rad;
  q[5] = 265 * d2r;
  ASSERT_TRUE(arm.plan_joint(core::forward_kinematics(a.nominal, q), 0.5));
  run(arm, 0.01);
  EXPECT_NEAR(arm.joints()[5] / d2r, 265, 1e-3);  // not −95°
  // Beyond +270°: the same flange pose is J6 = −80° (345° away), or the wrist flip (J4 + 180°,
  // J5 mirrored, J6 + 180° = 100°), nearer in joint space. Either is inside the ranges; the
  // planner must take one no farther than the plain −80° equivalent.
  const core::Joints from = arm.joints();
  q[5] = 280 * d2r;
  const core::Transform target = core::forward_kinematics(a.nominal, q);
  ASSERT_TRUE(arm.plan_joint(target, 0.5));
  run(arm, 0.01);
  core::Joints plain = q;
  plain[5] = -80 * d2r;
  const auto dist = [&](const core::Joints& x) {
    double s = 0;
    for (std::size_t i = 0; i < 6; ++i) s += (x[i] - from[i]) * (x[i] - from[i]);
    return std::sqrt(s);
  };
  EXPECT_TRUE(core::within_limits(a.nominal, arm.joints()));
  EXPECT_TRUE(core::forward_kinematics(a.nominal, arm.joints()).isApprox(target, 1e-6));
  EXPECT_LE(dist(arm.joints()), dist(plain) + 1e-9);
  EXPECT_LT(arm.joints()[5], 270 * d2r);
}

TEST(Arm, MovejRefusesATargetOutsideTheJointRanges) {
  ArmConfig a = quiet_arm();
  a.nominal.limits[0] = {-30 * d2r, 30 * d2r};  // J1 restricted to ±30°
  SimArm arm(a);
  core::Joints q = a.home_rad;
  q[0] = 60 * d2r;  // the arm swung 60° to the side: only J1 ≈ 60° or the back-flip reach it
  const auto r = arm.plan_joint(core::forward_kinematics(a.nominal, q), 0.5);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), PlanError::unreachable);
  q[0] = 25 * d2r;
  EXPECT_TRUE(arm.plan_joint(core::forward_kinematics(a.nominal, q), 0.5));
}

TEST(Arm, MovelAcrossTheWristSingularityIsRefused) {
  // Flange facing down at z = −357.6 mm: the forearm is vertical (wrist singularity) where
  // (x_w − 50)² + (z_w + 650)² = 650² with the wrist centre 100 mm above the flange, z_w = −257.6,
  // i.e. x ≈ 568 mm (elbow above the wrist). A straight line from x = 750 to x = 400 crosses it.
  const auto flange_down = [](double x) {
    core::Transform t = core::Transform::Identity();
    t.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();
    t.translation() = Eigen::Vector3d(x, 0, -357.6);
    return t;
  };
  ArmConfig a = quiet_arm();
  SimArm arm(a);
  ASSERT_TRUE(arm.plan_joint(flange_down(750), 1.0));
  run(arm, 0.01);
  const core::Joints before = arm.joints();
  const auto r = arm.plan_linear(flange_down(400), 0.5, 250);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error(), PlanError::path_singularity);
  EXPECT_FALSE(arm.moving());
  EXPECT_EQ(arm.joints(), before);
  // The same line stopped short of the singularity is accepted, as is a movej to x = 400
  // (joint interpolation does not follow the line).
  EXPECT_TRUE(arm.plan_linear(flange_down(650), 0.5, 250));
  run(arm, 0.01);
  EXPECT_TRUE(arm.plan_joint(flange_down(400), 0.5));
}

TEST(Arm, MovelAcrossAJointLimitIsRefused) {
  ArmConfig a = quiet_arm();
  a.home_rad[5] = 260 * d2r;
  core::Joints q = a.home_rad;
  q[5] = 280 * d2r;  // a 20° turn about the flange axis: the line needs J6 past +270°
  const core::Transform target = core::forward_kinematics(a.nominal, q);
  {
    SimArm arm(a);
    const auto r = arm.plan_linear(target, 0.5, 250);
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error(), PlanError::path_joint_limit);
  }
  q[5] = 268 * d2r;  // stays inside
  SimArm arm(a);
  EXPECT_TRUE(arm.plan_linear(core::forward_kinematics(a.nominal, q), 0.5, 250));
}

// Largest |q̇_i| / v_i·speed and |q̈_i| / a_i over a sampled motion (finite differences; the
// accelerations over `lag` samples, which for lag > 1 averages over the kinks of a piecewise-linear
// joint path).
struct Peaks {
  double speed = 0, accel = 0;
};
Peaks joint_peaks(const std::vector<core::Joints>& path, const ArmConfig& a, double speed,
                  double dt, std::size_t lag = 1) {
  Peaks p;
  const double h = dt * static_cast<double>(lag);
  for (std::size_t k = 1; k < path.size(); ++k)
    for (std::size_t i = 0; i < 6; ++i) {
      p.speed = std::max(p.speed, std::abs(path[k][i] - path[k - 1][i]) / dt /
                                      (a.max_joint_speed_deg_s[i] * d2r * speed));
      if (k >= lag && k + lag < path.size())
        p.accel = std::max(p.accel, std::abs(path[k + lag][i] - 2 * path[k][i] + path[k - lag][i]) /
                                        (h * h) / (a.max_joint_accel_deg_s2[i] * d2r));
    }
  return p;
}

TEST(Arm, MovejRespectsEveryJointsMaximumSpeedAndAcceleration) {
  ArmConfig a = quiet_arm();
  a.settle_s = 0;
  const double dt = 1e-4;
  const core::Joints q{40 * d2r, 30 * d2r, 40 * d2r, 80 * d2r, 30 * d2r, -120 * d2r};
  // Full speed: the joints never reach their speed limit on this move (triangular profile, the
  // acceleration binds); 20 % speed: they cruise at it. Slow acceleration: it binds again.
  for (const auto& [speed, accel_scale] :
       std::vector<std::pair<double, double>>{{1.0, 1.0}, {0.2, 1.0}, {0.2, 0.05}}) {
    ArmConfig c = a;
    for (auto& x : c.max_joint_accel_deg_s2) x *= accel_scale;
    SimArm arm(c);
    const auto planned = arm.plan_joint(core::forward_kinematics(c.nominal, q), speed);
    ASSERT_TRUE(planned);
    const auto path = run(arm, dt);
    const Peaks p = joint_peaks(path, c, speed, dt);
    EXPECT_LE(p.speed, 1.001) << "speed " << speed;
    EXPECT_LE(p.accel, 1.01) << "speed " << speed;
    EXPECT_GE(std::max(p.speed, p.accel), 0.98)
        << "speed " << speed << ": slower than the limiting joint allows";
    EXPECT_LT(max_abs_diff_deg(arm.joints(), q), 1e-6);
    // No joint can make its move faster than its own fastest trapezoid: the synchronised move
    // lasts at least the longest of the six single-joint minimum times.
    double t_min = 0;
    for (std::size_t i = 0; i < 6; ++i) {
      const double dq = std::abs(q[i] - c.home_rad[i]),
                   v = c.max_joint_speed_deg_s[i] * d2r * speed,
                   acc = c.max_joint_accel_deg_s2[i] * d2r;
      t_min = std::max(t_min, dq * acc >= v * v ? dq / v + v / acc : 2 * std::sqrt(dq / acc));
    }
    EXPECT_GE(*planned, t_min - 1e-9) << "speed " << speed;
  }
}

TEST(Arm, SmallMovesAreNotFree) {
  // A 0.1° move of J1 at 20 % speed: the speed limit alone would allow 2.6 ms; the acceleration
  // limit makes it 2·√(Δq/a) (triangular profile), × time_scale.
  ArmConfig a = quiet_arm();
  a.settle_s = 0;
  a.time_scale = 0.5;
  SimArm arm(a);
  core::Joints q = a.home_rad;
  q[0] += 0.1 * d2r;
  const auto t = arm.plan_joint(core::forward_kinematics(a.nominal, q), 0.2);
  ASSERT_TRUE(t);
  EXPECT_NEAR(*t, 0.5 * 2 * std::sqrt(0.1 / a.max_joint_accel_deg_s2[0]), 1e-6);
}

TEST(Arm, MovelFollowsTheLineWithinTheCartesianAndJointSpeeds) {
  ArmConfig a = quiet_arm();
  a.settle_s = 0;
  const double dt = 1e-4;
  for (const double tvel : {100.0, 2000.0}) {  // Cartesian-limited, then joint-limited
    SimArm arm(a);
    const core::Transform start = core::forward_kinematics(a.nominal, arm.joints());
    core::Transform target = start;
    target.translation() += Eigen::Vector3d(-120, 80, 40);
    target.linear() = Eigen::AngleAxisd(8 * d2r, Eigen::Vector3d::UnitX()) * start.linear();
    ASSERT_TRUE(arm.plan_linear(target, 0.3, tvel));
    const auto path = run(arm, dt);
    double v_max = 0, off_line = 0;
    const Eigen::Vector3d p0 = start.translation(), u = (target.translation() - p0).normalized();
    for (std::size_t k = 1; k < path.size(); ++k) {
      const Eigen::Vector3d p = core::forward_kinematics(a.nominal, path[k]).translation();
      const Eigen::Vector3d pp = core::forward_kinematics(a.nominal, path[k - 1]).translation();
      v_max = std::max(v_max, (p - pp).norm() / dt);
      off_line = std::max(off_line, ((p - p0) - (p - p0).dot(u) * u).norm());
    }
    const Peaks j = joint_peaks(path, a, 0.3, dt, 100);  // accelerations over 10 ms
    EXPECT_LE(v_max, tvel * 1.002) << tvel;
    EXPECT_LE(j.speed, 1.002) << tvel;
    // The joint path is piecewise linear between the 1 mm IK steps: accelerations are taken over
    // 10 ms, which smooths the kinks (the path-curvature term the ramps neglect is small).
    EXPECT_LE(j.accel, 1.05) << tvel;
    EXPECT_GE(std::max({v_max / tvel, j.speed, j.accel}), 0.97) << tvel << ": slower than needed";
    EXPECT_LT(off_line, 0.01) << tvel;  // on the straight line (1 mm IK steps)
    EXPECT_TRUE(core::forward_kinematics(a.nominal, arm.joints()).isApprox(target, 1e-6));
  }
}

TEST(Arm, ReportedJointsCarryEncoderNoiseAndThePoseIsTheirNominalFk) {
  ArmConfig a;
  a.encoder_noise_deg = 2e-4;
  SimArm arm(a);
  double sum = 0, sum2 = 0;
  const int n = 4000;
  for (int k = 0; k < n; ++k) {
    arm.sample_encoders();
    for (std::size_t i = 0; i < 6; ++i) {
      const double e = (arm.reported_joints()[i] - arm.joints()[i]) / d2r;
      sum += e;
      sum2 += e * e;
    }
  }
  const double mean = sum / (6 * n), sigma = std::sqrt(sum2 / (6 * n) - mean * mean);
  EXPECT_NEAR(sigma, 2e-4, 0.05 * 2e-4);
  EXPECT_LT(std::abs(mean), 1e-5);
  EXPECT_TRUE(arm.reported_flange().isApprox(
      core::forward_kinematics(a.nominal, arm.reported_joints()), 1e-12));
  EXPECT_FALSE(
      arm.reported_flange().isApprox(core::forward_kinematics(a.nominal, arm.joints()), 1e-12));
}

TEST(Arm, WorldFileRobotSection) {
  const WorldConfig w = parse_world_config(
      "[robot]\nhome_deg = [10, 45, 20, 0, 65, 5]\nencoder_noise_deg = 0.0005\n"
      "max_joint_speed_deg_s = [100, 90, 80, 70, 60, 50]\n"
      "max_joint_accel_deg_s2 = [500, 400, 300, 200, 100, 50]\n",
      "w.toml");
  EXPECT_NEAR(w.arm.home_rad[0], 10 * d2r, 1e-15);
  EXPECT_NEAR(w.arm.home_rad[5], 5 * d2r, 1e-15);
  EXPECT_DOUBLE_EQ(w.arm.encoder_noise_deg, 0.0005);
  EXPECT_DOUBLE_EQ(w.arm.max_joint_speed_deg_s[5], 50);
  EXPECT_DOUBLE_EQ(w.arm.max_joint_accel_deg_s2[1], 400);
  const auto err = [](const std::string& text) {
    try {
      parse_world_config(text, "w.toml");
    } catch (const WorldConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(err("[robot]\nhome_deg = [0, 160, 0, 0, 0, 0]\n").find("key 'robot.home_deg': J2"),
            std::string::npos);
  EXPECT_NE(err("[robot]\nmax_joint_speed_deg_s = 180\n").find("expected an array of 6"),
            std::string::npos);
}

}  // namespace
}  // namespace tfcal::sim
