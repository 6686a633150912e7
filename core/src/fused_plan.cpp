#include "tfcal/core/fused_plan.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "tfcal/core/edge.hpp"
#include "tfcal/core/errors.hpp"
#include "tfcal/core/peakup.hpp"

namespace tfcal::core {
namespace {

struct Frame {
  Eigen::Vector3d n, ex, ey, centre;
  Plane plane;  // unit normal
};

Frame frame_of(const Board& b) {
  Frame f;
  const double nn = b.plane.normal.norm();
  f.n = b.plane.normal / nn;
  f.plane = Plane{f.n, b.plane.d / nn};
  f.centre = b.centre_mm - (f.n.dot(b.centre_mm) + f.plane.d) * f.n;
  f.ex = (b.x_axis - b.x_axis.dot(f.n) * f.n).normalized();
  f.ey = f.n.cross(f.ex);
  return f;
}

bool board_ok(const Board& b) {
  if (!(b.plane.normal.norm() > 1e-12) || !(b.width_mm > 0) || !(b.height_mm > 0)) return false;
  const Eigen::Vector3d n = b.plane.normal.normalized();
  return (b.x_axis - b.x_axis.dot(n) * n).norm() > 1e-9;
}

double chebyshev(const Joints& a, const Joints& b) {
  double m = 0;
  for (std::size_t i = 0; i < 6; ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

PlannedPose planned(const Transform& t, const ReachCheck& rc, const ToolFrame& tool, const Frame& f,
                    const Eigen::Vector3d& incidence, double water_path_mm, double spin_deg,
                    int index) {
  PlannedPose p;
  p.index = index;
  p.incidence_mm = incidence;
  p.water_path_mm = water_path_mm;
  const Eigen::Vector3d beam = (t.linear() * tool.axis).normalized();
  p.tilt_deg = std::atan2(beam.cross(-f.n).norm(), -beam.dot(f.n)) * kRadToDeg;
  p.azimuth_deg = std::atan2(beam.dot(f.ey), beam.dot(f.ex)) * kRadToDeg;
  p.spin_deg = spin_deg;
  p.base_T_flange = t;
  p.flange = to_staubli(t);
  p.q_rad = rc.q_rad;
  p.singular_value_min = rc.singular_value_min;
  return p;
}

}  // namespace

std::array<BoardEdge, 4> board_edges(const Board& board) {
  const Frame f = frame_of(board);
  const double hw = board.width_mm / 2, hh = board.height_mm / 2;
  std::array<BoardEdge, 4> e;
  e[0] = {0, f.centre + hw * f.ex, f.ey, f.ex, board.height_mm};
  e[1] = {1, f.centre - hw * f.ex, f.ey, -f.ex, board.height_mm};
  e[2] = {2, f.centre + hh * f.ey, f.ex, f.ey, board.width_mm};
  e[3] = {3, f.centre - hh * f.ey, f.ex, -f.ey, board.width_mm};
  return e;
}

std::expected<std::vector<PeakupSite>, std::error_code> plan_peakup_sites(
    const Board& board, const ToolFrame& nominal, const RobotModel& model,
    const PeakupPlanOptions& o) {
  if (!board_ok(board) || o.peakups < 1 || !(o.water_path_mm > 0) || !(o.edge_margin_mm >= 0) ||
      2 * o.edge_margin_mm >= board.width_mm || 2 * o.edge_margin_mm >= board.height_mm ||
      !(o.reach_tilt_deg >= 0) || o.max_draws_per_site < 1 || !(o.site_radius_fraction >= 0) ||
      o.site_radius_fraction > 1)
    return std::unexpected(make_error_code(errc::bad_argument));
  const Frame f = frame_of(board);
  const Eigen::Matrix<double, 3, 2> axes = tangent_basis(f.n);
  const double half_u = board.width_mm / 2 - o.edge_margin_mm;
  const double half_v = board.height_mm / 2 - o.edge_margin_mm;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const double phase = u01(rng);
  const double tilt = o.reach_tilt_deg * kDegToRad;
  std::vector<PeakupSite> sites;
  for (int k = 0; k < o.peakups; ++k) {
    PeakupSite s;
    s.index = k;
    s.spin_deg = 360.0 * k / o.peakups;
    s.water_path_mm = o.water_path_mm;
    bool found = false;
    for (int draw = 0; draw < o.max_draws_per_site && !found; ++draw) {
      double pu = 0, pv = 0;
      if (draw == 0) {
        const double r = o.peakups == 1 ? 0.0 : o.site_radius_fraction;
        const double ang = 2 * std::numbers::pi * (k + phase) / o.peakups;
        pu = r * half_u * std::cos(ang);
        pv = r * half_v * std::sin(ang);
      } else {
        pu = (2 * u01(rng) - 1) * half_u;
        pv = (2 * u01(rng) - 1) * half_v;
      }
      const Eigen::Vector3d p = f.centre + pu * f.ex + pv * f.ey;
      const Transform t = aim_flange(nominal, nominal.axis, p, -f.n, o.water_path_mm,
                                     s.spin_deg * kDegToRad, f.plane);
      const ReachCheck rc =
          check_pose(model, t, o.seed_rad, o.min_singular_value, o.joint_margin_deg);
      if (!rc.ok) continue;
      bool spare = true;
      for (const auto& [du, dv] : {std::pair{1.0, 0.0}, {-1.0, 0.0}, {0.0, 1.0}, {0.0, -1.0}}) {
        const Transform g = peakup_grid_pose(t, nominal.tcp_mm, axes, du * tilt, dv * tilt);
        if (!check_pose(model, g, rc.q_rad, o.min_singular_value, o.joint_margin_deg).ok) {
          spare = false;
          break;
        }
      }
      if (!spare) continue;
      s.incidence_mm = p;
      s.centre_nominal = t;
      s.q_rad = rc.q_rad;
      found = true;
    }
    if (!found) return std::unexpected(make_error_code(errc::degenerate_geometry));
    sites.push_back(s);
  }
  return sites;
}

std::expected<PeakupPass, std::error_code> plan_peakup_pass(
    const Board& board, const PeakupSite& site, const ToolFrame& tool, const ToolFrame& nominal,
    Eigen::Vector2d centre_uv_rad, double half_range_deg, int grid, const RobotModel& model,
    const PeakupPlanOptions& o) {
  if (!board_ok(board) || grid < 3 || grid > 101 || !(half_range_deg > 0) || half_range_deg > 10 ||
      !(site.water_path_mm > 0) || !centre_uv_rad.allFinite() || !(tool.axis.norm() > 1e-12) ||
      !(nominal.axis.norm() > 1e-12))
    return std::unexpected(make_error_code(errc::bad_argument));
  const Frame f = frame_of(board);
  PeakupPass pass;
  pass.site = site.index;
  pass.centre_uv_rad = centre_uv_rad;
  pass.half_range_deg = half_range_deg;
  pass.grid = grid;
  pass.tilt_axes_base = tangent_basis(f.n);
  pass.reference = aim_flange(tool, nominal.axis, site.incidence_mm, -f.n, site.water_path_mm,
                              site.spin_deg * kDegToRad, f.plane);
  pass.centre = peakup_grid_pose(pass.reference, tool.tcp_mm, pass.tilt_axes_base, centre_uv_rad(0),
                                 centre_uv_rad(1));
  // The beam of `tool` is along tool.axis in the flange frame (tool_transform keeps it so).
  ToolFrame beam_tool = tool;
  beam_tool.axis = tool.axis.normalized();
  const double h = half_range_deg * kDegToRad;
  Joints seed = site.q_rad;
  bool have_seed = false;
  for (std::size_t i = 0; i < 6 && !have_seed; ++i) have_seed = site.q_rad[i] != 0;
  if (!have_seed) seed = o.seed_rad;
  for (int j = 0; j < grid; ++j) {
    const double dv = h * (-1.0 + 2.0 * j / (grid - 1));
    for (int i0 = 0; i0 < grid; ++i0) {
      const int i = (j % 2 == 0) ? i0 : grid - 1 - i0;  // serpentine
      const double du = h * (-1.0 + 2.0 * i / (grid - 1));
      const Transform t = peakup_grid_pose(pass.centre, tool.tcp_mm, pass.tilt_axes_base, du, dv);
      const ReachCheck rc = check_pose(model, t, seed, o.min_singular_value, o.joint_margin_deg);
      if (!rc.ok) {
        pass.dropped_rad.emplace_back(du, dv);
        continue;
      }
      seed = rc.q_rad;
      pass.grid_rad.emplace_back(du, dv);
      pass.poses.push_back(planned(t, rc, beam_tool, f, site.incidence_mm, site.water_path_mm,
                                   site.spin_deg, static_cast<int>(pass.poses.size())));
    }
  }
  if (pass.poses.size() < 9) return std::unexpected(make_error_code(errc::too_few_points));
  return pass;
}

std::expected<EdgeScanPlan, std::error_code> plan_edge_scan_set(const Board& board,
                                                                const ToolFrame& tool,
                                                                const ToolFrame& nominal,
                                                                const RobotModel& model,
                                                                const EdgeScanOptions& o) {
  if (!board_ok(board) || o.water_paths_mm.empty() || o.spins_deg.empty() || o.points < 2 ||
      !(o.half_length_mm > 0) || !(o.along_edge_spread_mm >= 0) ||
      2 * o.along_edge_spread_mm > std::min(board.width_mm, board.height_mm) ||
      !(tool.axis.norm() > 1e-12) || !(nominal.axis.norm() > 1e-12))
    return std::unexpected(make_error_code(errc::bad_argument));
  for (double w : o.water_paths_mm)
    if (!(w > 0)) return std::unexpected(make_error_code(errc::bad_argument));
  const Frame f = frame_of(board);
  const std::array<BoardEdge, 4> edges = board_edges(board);
  ToolFrame beam_tool = tool;
  beam_tool.axis = tool.axis.normalized();
  const int nw = static_cast<int>(o.water_paths_mm.size());
  const int ns = static_cast<int>(o.spins_deg.size());
  const int nc = nw * ns;
  EdgeScanPlan plan;
  plan.planned_per_edge = nc;
  std::vector<double> positions(static_cast<std::size_t>(o.points));
  for (int k = 0; k < o.points; ++k)
    positions[static_cast<std::size_t>(k)] = o.half_length_mm * (-1.0 + 2.0 * k / (o.points - 1));
  std::array<std::vector<EdgeScan>, 4> kept;
  for (const BoardEdge& e : edges) {
    for (int c = 0; c < nc; ++c) {
      // Combination c: spin-major, water-path-minor; position slot alternating from both ends so
      // that each spin's crossings (one per water path) sit symmetrically about the midpoint.
      const int slot = (c % 2 == 0) ? c / 2 : nc - 1 - (c - 1) / 2;
      const double along = nc == 1 ? 0.0 : o.along_edge_spread_mm * (-1.0 + 2.0 * slot / (nc - 1));
      EdgeScan scan;
      scan.edge = e.index;
      scan.water_path_mm = o.water_paths_mm[static_cast<std::size_t>(c % nw)];
      scan.spin_deg = o.spins_deg[static_cast<std::size_t>(c / nw)];
      scan.along_edge_mm = along;
      scan.direction = e.outward;
      scan.positions_mm = positions;
      const Eigen::Vector3d x0 = e.point_mm + along * e.direction;
      scan.start = aim_flange(tool, nominal.axis, x0, -f.n, scan.water_path_mm,
                              scan.spin_deg * kDegToRad, f.plane);
      // Reach-check from the middle outwards, each pose seeded from its neighbour.
      const ReachCheck mid =
          check_pose(model, scan.start, o.seed_rad, o.min_singular_value, o.joint_margin_deg);
      std::vector<PlannedPose> poses(positions.size());
      int bad = -1;
      if (!mid.ok) bad = o.points / 2;
      const int m = o.points / 2;
      for (int dir = -1; dir <= 1 && bad < 0; dir += 2) {
        Joints seed = mid.q_rad;
        for (int k = (dir < 0 ? m : m + 1); k >= 0 && k < o.points; k += dir) {
          const Transform t =
              edge_scan_pose(scan.start, scan.direction, positions[static_cast<std::size_t>(k)]);
          const ReachCheck rc =
              check_pose(model, t, seed, o.min_singular_value, o.joint_margin_deg);
          if (!rc.ok) {
            bad = k;
            break;
          }
          seed = rc.q_rad;
          poses[static_cast<std::size_t>(k)] =
              planned(t, rc, beam_tool, f, x0 + positions[static_cast<std::size_t>(k)] * e.outward,
                      scan.water_path_mm, scan.spin_deg, k);
        }
      }
      if (bad >= 0) {
        plan.dropped.push_back(
            "edge " + std::to_string(e.index) + " crossing " + std::to_string(c) + " (" +
            std::to_string(static_cast<int>(std::lround(scan.water_path_mm))) + " mm, spin " +
            std::to_string(static_cast<int>(std::lround(scan.spin_deg))) + "°): pose " +
            std::to_string(bad) + " unreachable");
        continue;
      }
      scan.poses = std::move(poses);
      kept[e.index].push_back(std::move(scan));
    }
    plan.reachable[e.index] = static_cast<int>(kept[e.index].size());
  }
  plan.edges[0] = kept[1].size() > kept[0].size() ? 1 : 0;
  plan.edges[1] = kept[3].size() > kept[2].size() ? 3 : 2;
  if (kept[plan.edges[0]].size() < 2 || kept[plan.edges[1]].size() < 2)
    return std::unexpected(make_error_code(errc::degenerate_geometry));
  std::vector<EdgeScan> all;
  for (std::size_t e : plan.edges)
    for (auto& s : kept[e]) all.push_back(std::move(s));
  std::vector<Joints> q;
  int start = 0;
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < all.size(); ++i) {
    q.push_back(all[i].poses[all[i].poses.size() / 2].q_rad);
    const double d = chebyshev(q.back(), o.seed_rad);
    if (d < best) best = d, start = static_cast<int>(i);
  }
  const std::vector<int> order = order_nearest_neighbour_2opt(q, start);
  plan.travel_rad = path_travel_rad(q, order);
  for (std::size_t k = 0; k < order.size(); ++k) {
    plan.scans.push_back(std::move(all[static_cast<std::size_t>(order[k])]));
    plan.scans.back().index = static_cast<int>(k);
  }
  return plan;
}

std::expected<std::vector<EdgeScan>, std::error_code> plan_edge_scans(
    const Board& board, const ToolFrame& tool, const ToolFrame& nominal, const RobotModel& model,
    const EdgeScanOptions& options) {
  auto p = plan_edge_scan_set(board, tool, nominal, model, options);
  if (!p) return std::unexpected(p.error());
  return std::move(p->scans);
}

double move_time_s(const MotionTimeModel& m, const Joints& from, const Joints& to) {
  double t = 0;
  for (std::size_t i = 0; i < 6; ++i) {
    const double d = std::abs(to[i] - from[i]) * kRadToDeg;
    if (d == 0) continue;
    const double v = m.max_joint_speed_deg_s[i] * m.speed_fraction;
    const double a =
        m.max_joint_accel_deg_s2[i] * (m.acceleration_scales_with_speed ? m.speed_fraction : 1.0);
    if (!(v > 0) || !(a > 0)) return std::numeric_limits<double>::infinity();
    // Accelerate to v over v²/(2a), cruise, decelerate; if d < v²/a it never reaches v.
    const double ti = d >= v * v / a ? d / v + v / a : 2 * std::sqrt(d / a);
    t = std::max(t, ti);
  }
  return t;
}

double acquisition_time_s(int averages, double prf_hz, int round_trips, double round_trip_s,
                          double bytes, double bytes_per_s) {
  return averages / prf_hz + round_trips * round_trip_s + bytes / bytes_per_s;
}

RunTimeEstimate estimate_run_time(const MotionTimeModel& model, const std::vector<Joints>& sequence,
                                  const std::vector<bool>& acquires) {
  RunTimeEstimate r;
  for (std::size_t i = 1; i < sequence.size(); ++i) {
    ++r.moves;
    r.motion_s += move_time_s(model, sequence[i - 1], sequence[i]);
    r.fixed_s += model.command_overhead_s;
    if (i < acquires.size() && acquires[i]) {
      ++r.acquisitions;
      r.fixed_s += model.settle_s + model.acquisition_s;
    }
  }
  r.total_s = r.motion_s + r.fixed_s;
  return r;
}

RunTimeEstimate estimate_run_time(const MotionTimeModel& model,
                                  const std::vector<Joints>& sequence) {
  return estimate_run_time(model, sequence, std::vector<bool>(sequence.size(), true));
}

}  // namespace tfcal::core
