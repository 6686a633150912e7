// Fused-routine planning (core/fused_plan.hpp). Every property is checked from the planned poses
// alone — forward kinematics of the planned joints, plain ray–plane intersections and hand
// computations — not with the planner's own helpers (aim_flange, peakup_grid_pose).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <string>

#include "tfcal/core/calibration.hpp"
#include "tfcal/core/errors.hpp"
#include "tfcal/core/fused_plan.hpp"
#include "tfcal/core/kinematics.hpp"

namespace tfcal::core {
namespace {

Board paper_board() {
  return Board{Plane{{0, 0, 1}, 600.0}, {800, 0, -600}, {1, 0, 0}, 300, 200};
}
ToolFrame nominal() {
  return ToolFrame{{0, 0, 180}, {0, 0, 1}};
}
// A tool estimate that differs from the nominal (lateral, axial, 0.4° of axis).
ToolFrame estimate() {
  ToolFrame t;
  t.tcp_mm = {0.9, -0.6, 181.2};
  t.axis = Eigen::Vector3d(std::sin(0.4 * kDegToRad), 0, std::cos(0.4 * kDegToRad));
  return t;
}

void expect_vec(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol) {
  EXPECT_NEAR((a - b).norm(), 0.0, tol) << "got " << a.transpose() << " want " << b.transpose();
}

// The tool's beam from a flange pose: origin and direction in the base frame.
struct Ray {
  Eigen::Vector3d origin, dir;
};
Ray ray(const Transform& base_T_flange, const ToolFrame& t) {
  return {base_T_flange * t.tcp_mm, (base_T_flange.linear() * t.axis).normalized()};
}
// Where a ray meets the plane z = −600 (n = +z), and at which distance.
Eigen::Vector3d hit_z600(const Ray& r, double* distance = nullptr) {
  const double t = (-600.0 - r.origin.z()) / r.dir.z();
  if (distance) *distance = t;
  return r.origin + t * r.dir;
}

TEST(FusedPlan, BoardEdgesMatchAHandComputation) {
  // Board: centre (800, 0, −590) projected onto z = −600, x_axis (1, 0, 0): u = x, v = z × x = y.
  Board b = paper_board();
  b.centre_mm = {800, 0, -590};
  const auto e = board_edges(b);
  expect_vec(e[0].point_mm, {950, 0, -600}, 1e-12);
  expect_vec(e[0].direction, {0, 1, 0}, 1e-12);
  expect_vec(e[0].outward, {1, 0, 0}, 1e-12);
  EXPECT_DOUBLE_EQ(e[0].length_mm, 200);
  expect_vec(e[1].point_mm, {650, 0, -600}, 1e-12);
  expect_vec(e[1].outward, {-1, 0, 0}, 1e-12);
  expect_vec(e[2].point_mm, {800, 100, -600}, 1e-12);
  expect_vec(e[2].direction, {1, 0, 0}, 1e-12);
  expect_vec(e[2].outward, {0, 1, 0}, 1e-12);
  EXPECT_DOUBLE_EQ(e[2].length_mm, 300);
  expect_vec(e[3].point_mm, {800, -100, -600}, 1e-12);
  expect_vec(e[3].outward, {0, -1, 0}, 1e-12);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(e[k].index, k);

  // Board turned: x_axis along base y (with a component along n that must be projected out), the
  // normal given unnormalised: u = y, v = z × y = −x.
  Board r = paper_board();
  r.plane = Plane{{0, 0, 2}, 1200.0};
  r.x_axis = {0, 1, 0.3};
  const auto f = board_edges(r);
  expect_vec(f[0].point_mm, {800, 150, -600}, 1e-12);
  expect_vec(f[0].direction, {-1, 0, 0}, 1e-12);
  expect_vec(f[0].outward, {0, 1, 0}, 1e-12);
  expect_vec(f[2].point_mm, {700, 0, -600}, 1e-12);
  expect_vec(f[2].outward, {-1, 0, 0}, 1e-12);
  expect_vec(f[3].point_mm, {900, 0, -600}, 1e-12);
}

TEST(FusedPlan, PeakupSitesAreInsideTheMarginAtTheirSpinsAndReachable) {
  const RobotModel m = tx90xl_nominal();
  PeakupPlanOptions o;
  o.peakups = 4;
  auto sites = plan_peakup_sites(paper_board(), nominal(), m, o);
  ASSERT_TRUE(sites) << sites.error().message();
  ASSERT_EQ(sites->size(), 4u);
  for (const auto& s : *sites) {
    EXPECT_NEAR(s.spin_deg, 90.0 * s.index, 1e-12);
    EXPECT_LE(std::abs(s.incidence_mm.x() - 800), 150 - 40 + 1e-9);
    EXPECT_LE(std::abs(s.incidence_mm.y()), 100 - 40 + 1e-9);
    EXPECT_NEAR(s.incidence_mm.z(), -600, 1e-9);
    // The nominal beam at the site's joints: along −z through the site, 133 mm before it.
    double dist = 0;
    const Ray r = ray(forward_kinematics(m, s.q_rad), nominal());
    expect_vec(hit_z600(r, &dist), s.incidence_mm, 1e-6);
    EXPECT_NEAR(dist, 133.0, 1e-6);
    expect_vec(r.dir, {0, 0, -1}, 1e-9);
  }
}

TEST(FusedPlan, PeakupGridKeepsTheToolTcpFixedAndTiltsAboutThePlaneAxes) {
  const RobotModel m = tx90xl_nominal();
  PeakupPlanOptions o;
  auto sites = plan_peakup_sites(paper_board(), nominal(), m, o);
  ASSERT_TRUE(sites);
  const ToolFrame tool = estimate();
  const Eigen::Vector2d c(0.2 * kDegToRad, -0.1 * kDegToRad);
  auto pass = plan_peakup_pass(paper_board(), (*sites)[1], tool, nominal(), c, 0.6, 5, m, o);
  ASSERT_TRUE(pass) << pass.error().message();
  ASSERT_EQ(pass->poses.size(), 25u);
  EXPECT_TRUE(pass->dropped_rad.empty());
  // Reference: the estimated tool's beam along −z through the site at 133 mm.
  double dist = 0;
  const Ray r0 = ray(pass->reference, tool);
  expect_vec(r0.dir, {0, 0, -1}, 1e-12);
  expect_vec(hit_z600(r0, &dist), (*sites)[1].incidence_mm, 1e-9);
  EXPECT_NEAR(dist, 133.0, 1e-9);
  const Eigen::Vector3d tcp0 = pass->reference * tool.tcp_mm;
  const Eigen::AngleAxisd ac(pass->centre.linear() * pass->reference.linear().transpose());
  EXPECT_NEAR((ac.angle() * ac.axis() - pass->tilt_axes_base * c).norm(), 0.0, 1e-12);
  expect_vec(pass->centre * tool.tcp_mm, tcp0, 1e-9);
  const double h = 0.6 * kDegToRad, step = 2 * h / 4;
  for (std::size_t k = 0; k < pass->poses.size(); ++k) {
    // Forward kinematics of the planned joints: the tool's TCP has not moved.
    const Transform fk = forward_kinematics(m, pass->poses[k].q_rad);
    expect_vec(fk * tool.tcp_mm, tcp0, 1e-5);
    // The turn from the grid's centre is Exp(u b1 + v b2) with (u, v) the grid offset, about
    // axes in the plane's tangent directions (x, y for n = z); the centre is Exp(c) from the
    // reference.
    const Eigen::AngleAxisd aa(fk.linear() * pass->centre.linear().transpose());
    const Eigen::Vector3d w = aa.angle() * aa.axis();
    EXPECT_NEAR(std::abs(w.z()), 0.0, 1e-8);
    EXPECT_NEAR((pass->tilt_axes_base.transpose() * w - pass->grid_rad[k]).norm(), 0.0, 1e-8);
    EXPECT_LE(pass->grid_rad[k].cwiseAbs().maxCoeff(), h + 1e-12);
    // Serpentine: consecutive samples one grid step apart in exactly one coordinate.
    if (k > 0) {
      const Eigen::Vector2d d = (pass->grid_rad[k] - pass->grid_rad[k - 1]).cwiseAbs();
      EXPECT_NEAR(d.maxCoeff(), step, 1e-12);
      EXPECT_NEAR(d.minCoeff(), 0.0, 1e-12);
    }
    EXPECT_EQ(pass->poses[k].index, static_cast<int>(k));
  }
  // The grid covers the whole square: corners and the centre are there.
  int corners = 0;
  for (const auto& g : pass->grid_rad)
    corners += std::abs(std::abs(g(0)) - h) < 1e-12 && std::abs(std::abs(g(1)) - h) < 1e-12;
  EXPECT_EQ(corners, 4);
}

TEST(FusedPlan, EdgeScansCrossThePredictedEdgeAtZeroAndRunOutward) {
  const RobotModel m = tx90xl_nominal();
  const ToolFrame tool = estimate();
  EdgeScanOptions o;
  o.points = 11;
  o.half_length_mm = 2.5;
  o.spins_deg = {0, 90, 180, 270};
  auto plan = plan_edge_scan_set(paper_board(), tool, nominal(), m, o);
  ASSERT_TRUE(plan) << plan.error().message();
  EXPECT_EQ(plan->planned_per_edge, 8);
  ASSERT_EQ(plan->scans.size(), 16u);
  EXPECT_TRUE(plan->edges[0] == 0 || plan->edges[0] == 1);
  EXPECT_TRUE(plan->edges[1] == 2 || plan->edges[1] == 3);
  // Hand-known edge lines of the paper board: x = 950 / 650, y = 100 / −100.
  const auto coordinate = [](std::size_t edge, const Eigen::Vector3d& x) {
    switch (edge) {
      case 0:
        return x.x() - 950;
      case 1:
        return 650 - x.x();
      case 2:
        return x.y() - 100;
      default:
        return -100 - x.y();
    }
  };
  int per_edge[4] = {0, 0, 0, 0};
  for (const auto& s : plan->scans) {
    ++per_edge[s.edge];
    EXPECT_TRUE(s.edge == plan->edges[0] || s.edge == plan->edges[1]);
    ASSERT_EQ(s.poses.size(), 11u);
    for (std::size_t k = 0; k < s.poses.size(); ++k) {
      const Transform fk = forward_kinematics(m, s.poses[k].q_rad);
      double dist = 0;
      const Ray r = ray(fk, tool);
      const Eigen::Vector3d x = hit_z600(r, &dist);
      expect_vec(r.dir, {0, 0, -1}, 1e-8);
      EXPECT_NEAR(dist, s.water_path_mm, 1e-5);
      // Signed distance past the edge (outward positive) = the scan position: 0 at s = 0.
      EXPECT_NEAR(coordinate(s.edge, x), s.positions_mm[k], 1e-5);
      if (k > 0) {
        EXPECT_GT(s.positions_mm[k], s.positions_mm[k - 1]);
      }
    }
    EXPECT_NEAR(s.positions_mm.front(), -2.5, 1e-12);
    EXPECT_NEAR(s.positions_mm.back(), 2.5, 1e-12);
    EXPECT_NEAR(s.positions_mm[5], 0.0, 1e-12);
    EXPECT_LE(std::abs(s.along_edge_mm), 40.0 + 1e-12);
  }
  EXPECT_EQ(per_edge[plan->edges[0]], 8);
  EXPECT_EQ(per_edge[plan->edges[1]], 8);
  // Each spin's crossings sit symmetrically about the edge's midpoint.
  for (std::size_t e : plan->edges)
    for (double spin : o.spins_deg) {
      double sum = 0;
      for (const auto& s : plan->scans)
        if (s.edge == e && s.spin_deg == spin) sum += s.along_edge_mm;
      EXPECT_NEAR(sum, 0.0, 1e-9) << "edge " << e << " spin " << spin;
    }
  // The order is the nearest-neighbour/2-opt one: indices 0.. in sequence.
  for (std::size_t i = 0; i < plan->scans.size(); ++i)
    EXPECT_EQ(plan->scans[i].index, static_cast<int>(i));
}

TEST(FusedPlan, ReachFailuresAreReported) {
  const RobotModel m = tx90xl_nominal();
  // A board 3 m away: nothing reachable.
  Board far = paper_board();
  far.centre_mm = {3000, 0, -600};
  auto sites = plan_peakup_sites(far, nominal(), m, PeakupPlanOptions{});
  ASSERT_FALSE(sites);
  EXPECT_EQ(sites.error(), errc::degenerate_geometry);
  auto scans = plan_edge_scan_set(far, nominal(), nominal(), m, EdgeScanOptions{});
  ASSERT_FALSE(scans);
  EXPECT_EQ(scans.error(), errc::degenerate_geometry);

  // A peak-up whose J5 may not decrease by more than ~0.5°: the grid points that need it are
  // dropped and listed; with J5 pinned both ways fewer than 9 remain.
  PeakupPlanOptions o;
  o.peakups = 1;
  auto s1 = plan_peakup_sites(paper_board(), nominal(), m, o);
  ASSERT_TRUE(s1);
  const PeakupSite& site = s1->front();
  const double q5 = site.q_rad[4], margin = o.joint_margin_deg * kDegToRad;
  RobotModel one_sided = m;
  one_sided.limits[4] = {q5 - margin - 0.5 * kDegToRad, q5 + margin + 60 * kDegToRad};
  auto pass =
      plan_peakup_pass(paper_board(), site, nominal(), nominal(), {0, 0}, 3.0, 5, one_sided, o);
  ASSERT_TRUE(pass) << pass.error().message();
  EXPECT_FALSE(pass->dropped_rad.empty());
  EXPECT_EQ(pass->poses.size() + pass->dropped_rad.size(), 25u);
  for (const auto& p : pass->poses) EXPECT_GE(p.q_rad[4], one_sided.limits[4].min_rad + margin);
  RobotModel pinned = m;
  pinned.limits[4] = {q5 - margin - 0.3 * kDegToRad, q5 + margin + 0.3 * kDegToRad};
  auto none =
      plan_peakup_pass(paper_board(), site, nominal(), nominal(), {0, 0}, 3.0, 5, pinned, o);
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error(), errc::too_few_points);

  // Edge scans with J1 capped at +3.7°: the crossings of edge 2 (y = +100 mm, J1 ≈ 3.2–3.9° on
  // the paper board) that need more are dropped and named, edge 3 is chosen instead, and the
  // counts add up.
  RobotModel j1 = m;
  j1.limits[0].max_rad = 3.7 * kDegToRad + margin;
  EdgeScanOptions wide;  // the layout the J1 values above were read from
  wide.spins_deg = {0, 90, 180, 270};
  wide.points = 21;
  wide.half_length_mm = 2.5;
  auto capped = plan_edge_scan_set(paper_board(), nominal(), nominal(), j1, wide);
  ASSERT_TRUE(capped) << capped.error().message();
  EXPECT_FALSE(capped->dropped.empty());
  EXPECT_EQ(capped->edges[1], 3u);
  EXPECT_LT(capped->reachable[2], capped->planned_per_edge);
  EXPECT_GT(capped->reachable[2], 0);
  int dropped[4] = {0, 0, 0, 0};
  for (const std::string& d : capped->dropped) {
    ASSERT_EQ(d.rfind("edge ", 0), 0u) << d;
    ++dropped[d[5] - '0'];
    EXPECT_NE(d.find("unreachable"), std::string::npos) << d;
  }
  for (std::size_t e = 0; e < 4; ++e)
    EXPECT_EQ(capped->reachable[e] + dropped[e], capped->planned_per_edge) << "edge " << e;
  for (const auto& s : capped->scans)
    for (const auto& p : s.poses) EXPECT_LE(p.q_rad[0], j1.limits[0].max_rad - margin + 1e-12);
}

TEST(FusedPlan, MoveTimeIsTheSlowestJointsTrapezoid) {
  MotionTimeModel m;  // 20 % of (190, 160, 230, 400, 345, 600) °/s; accel (760, …, 2400) °/s²
  // The default accelerations are the documented assumption, 4 × max speed (0.25 s to full
  // speed), the same figures as the simulated cell's (docs/simcell.md).
  const std::array<double, 6> assumed_accel{760, 640, 920, 1600, 1380, 2400};
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(m.max_joint_accel_deg_s2[i], assumed_accel[i]) << "J" << i + 1;
    EXPECT_EQ(m.max_joint_accel_deg_s2[i], 4 * m.max_joint_speed_deg_s[i]) << "J" << i + 1;
  }
  const Joints zero{0, 0, 0, 0, 0, 0};
  // J1 30°: v = 38 °/s, a = 760 °/s²: ramps of 0.05 s covering 0.95° each, cruise 28.1° / 38.
  Joints a = zero;
  a[0] = 30 * kDegToRad;
  const double trapezoid = 0.05 + 28.1 / 38.0 + 0.05;
  EXPECT_NEAR(move_time_s(m, zero, a), trapezoid, 1e-12);
  // J6 0.1°: v = 120 °/s never reached (a ramp to it covers 3°): triangle 2·√(0.1/2400).
  Joints b = zero;
  b[5] = 0.1 * kDegToRad;
  EXPECT_NEAR(move_time_s(m, zero, b), 2 * std::sqrt(0.1 / 2400.0), 1e-12);
  // Both at once: the slower joint governs; direction does not matter.
  Joints c = a;
  c[5] = -0.1 * kDegToRad;
  EXPECT_NEAR(move_time_s(m, c, zero), trapezoid, 1e-12);
  EXPECT_EQ(move_time_s(m, a, a), 0.0);
  // Accelerations scaled with the speed too: a = 152 °/s², ramps 0.25 s covering 4.75° each.
  MotionTimeModel s = m;
  s.acceleration_scales_with_speed = true;
  EXPECT_NEAR(move_time_s(s, zero, a), 0.25 + (30 - 9.5) / 38.0 + 0.25, 1e-12);

  // A run: start, two acquiring moves, one retract without acquisition.
  const std::vector<Joints> seq{zero, a, c, zero};
  const RunTimeEstimate r = estimate_run_time(m, seq, {false, true, true, false});
  EXPECT_EQ(r.moves, 3);
  EXPECT_EQ(r.acquisitions, 2);
  EXPECT_NEAR(r.motion_s, trapezoid + 2 * std::sqrt(0.1 / 2400.0) + trapezoid, 1e-12);
  EXPECT_NEAR(r.fixed_s, 3 * 0.035 + 2 * (0.05 + 0.07), 1e-12);
  EXPECT_NEAR(r.total_s, r.motion_s + r.fixed_s, 1e-12);
  EXPECT_EQ(estimate_run_time(m, seq).acquisitions, 3);
  // 16 averages at 1 kHz + 4 × 5 ms + 32768 B at 1 MB/s.
  EXPECT_NEAR(acquisition_time_s(16, 1000, 4, 0.005, 32768, 1e6), 0.016 + 0.020 + 0.032768, 1e-15);
}

TEST(FusedPlan, DeterministicForASeed) {
  const RobotModel m = tx90xl_nominal();
  PeakupPlanOptions o;
  o.seed = 17;
  o.peakups = 3;
  auto a = plan_peakup_sites(paper_board(), nominal(), m, o);
  auto b = plan_peakup_sites(paper_board(), nominal(), m, o);
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->size(), b->size());
  for (std::size_t i = 0; i < a->size(); ++i) {
    EXPECT_EQ((*a)[i].incidence_mm, (*b)[i].incidence_mm);
    EXPECT_EQ((*a)[i].q_rad, (*b)[i].q_rad);
  }
  o.seed = 18;
  auto c = plan_peakup_sites(paper_board(), nominal(), m, o);
  ASSERT_TRUE(c);
  EXPECT_NE((*a)[0].incidence_mm, (*c)[0].incidence_mm);
  auto p1 = plan_peakup_pass(paper_board(), (*a)[2], estimate(), nominal(), {0, 0}, 1.5, 7, m, o);
  auto p2 = plan_peakup_pass(paper_board(), (*a)[2], estimate(), nominal(), {0, 0}, 1.5, 7, m, o);
  ASSERT_TRUE(p1 && p2);
  ASSERT_EQ(p1->poses.size(), p2->poses.size());
  for (std::size_t i = 0; i < p1->poses.size(); ++i)
    EXPECT_EQ(p1->poses[i].q_rad, p2->poses[i].q_rad);
  auto e1 = plan_edge_scans(paper_board(), estimate(), nominal(), m, EdgeScanOptions{});
  auto e2 = plan_edge_scans(paper_board(), estimate(), nominal(), m, EdgeScanOptions{});
  ASSERT_TRUE(e1 && e2);
  ASSERT_EQ(e1->size(), e2->size());
  for (std::size_t i = 0; i < e1->size(); ++i) {
    EXPECT_EQ((*e1)[i].edge, (*e2)[i].edge);
    EXPECT_EQ((*e1)[i].poses.back().q_rad, (*e2)[i].poses.back().q_rad);
  }
}

TEST(FusedPlan, BadArgumentsAreRefused) {
  const RobotModel m = tx90xl_nominal();
  PeakupPlanOptions o;
  o.peakups = 0;
  EXPECT_EQ(plan_peakup_sites(paper_board(), nominal(), m, o).error(), errc::bad_argument);
  o = {};
  o.edge_margin_mm = 150;
  EXPECT_EQ(plan_peakup_sites(paper_board(), nominal(), m, o).error(), errc::bad_argument);
  PeakupSite s;
  s.water_path_mm = 133;
  s.incidence_mm = {800, 0, -600};
  EXPECT_EQ(plan_peakup_pass(paper_board(), s, nominal(), nominal(), {0, 0}, 0.6, 2, m, {}).error(),
            errc::bad_argument);
  EXPECT_EQ(plan_peakup_pass(paper_board(), s, nominal(), nominal(), {0, 0}, 0, 5, m, {}).error(),
            errc::bad_argument);
  EdgeScanOptions e;
  e.spins_deg.clear();
  EXPECT_EQ(plan_edge_scans(paper_board(), nominal(), nominal(), m, e).error(), errc::bad_argument);
  e = {};
  e.points = 1;
  EXPECT_EQ(plan_edge_scans(paper_board(), nominal(), nominal(), m, e).error(), errc::bad_argument);
}

}  // namespace
}  // namespace tfcal::core
