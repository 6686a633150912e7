// Planning study of the fused routine (issue 10; docs/fused-acquisition.md): for the simulated
// cell's geometry (config/tfcald-sim.toml: plane z = −600, board 300 × 200 mm centred at
// (800, 0, −600), nominal tool TCP (0, 0, 180) axis z, focus 133 mm, TOF water paths 40–100 mm,
// tilt acceptance 1°, speed 20 %), per design: moves, acquisitions, the estimated run time on a
// real arm (core::MotionTimeModel) and the Cramér–Rao bound of the design at a plausible truth
// (core::fused_information; robot 0.011 mm / 25 µrad, TOF 0.3 ns, per-record σ of the peak-ups
// and crossings from a Monte Carlo of core::fit_peak / core::fit_edge on a generic lobe and edge,
// printed). Compares the paper's 100-point TOF routine with fused designs.
// Usage: tfcal_fused_plan_study [trials]   (trials of each fit Monte Carlo; default 300)
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "tfcal/core/calibration.hpp"
#include "tfcal/core/edge.hpp"
#include "tfcal/core/fused.hpp"
#include "tfcal/core/fused_plan.hpp"
#include "tfcal/core/kinematics.hpp"
#include "tfcal/core/peakup.hpp"
#include "tfcal/core/planning.hpp"

namespace {

using namespace tfcal;
using core::kDegToRad;
using core::kRadToDeg;

constexpr double kSoundSpeed = 1.48238;  // mm/µs, 20 °C (Marczak 1997)
constexpr double kAmplitudeNoise = 0.01;

core::Board board() {
  return core::Board{core::Plane{{0, 0, 1}, 600.0}, {800, 0, -600}, {1, 0, 0}, 300, 200};
}
core::ToolFrame nominal() {
  return core::ToolFrame{{0, 0, 180}, {0, 0, 1}};
}
// A plausible hidden tool: 0.7 mm lateral and 0.8 mm axial off the drawing, axis 0.4° off z.
core::ToolFrame truth() {
  core::ToolFrame t;
  t.tcp_mm = {0.6, -0.4, 180.8};
  t.axis = Eigen::AngleAxisd(0.4 * kDegToRad, Eigen::Vector3d(1, 1, 0).normalized()) *
           Eigen::Vector3d::UnitZ();
  return t;
}

// ---- per-record σ from the fits (generic shapes, 1 % amplitude noise) ----

// Pulse-echo Airy² lobe, first zero 1.32° (the paper's probe at its focus, like
// tests/unit/core/fused_synth.hpp: −2.4 dB at 0.5°, −12.9 dB at 1°).
double lobe(double angle_rad) {
  const double x = angle_rad * (3.8317 / (1.32 * kDegToRad));
  if (x < 1e-9) return 1.0;
  const double j = 2 * std::cyl_bessel_j(1.0, x) / x;
  return j * j;
}

// RMS error per tilt component of fit_peak on a grid×grid ±h grid, the peak 0.05°/−0.03° off
// centre.
double peakup_sigma_deg(int grid, double half_deg, int trials) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  const Eigen::Vector2d peak(0.05 * kDegToRad, -0.03 * kDegToRad);
  double s2 = 0;
  int n = 0;
  for (int t = 0; t < trials; ++t) {
    std::vector<core::PeakSample> s;
    for (int j = 0; j < grid; ++j)
      for (int i = 0; i < grid; ++i) {
        const double u = half_deg * kDegToRad * (-1.0 + 2.0 * i / (grid - 1));
        const double v = half_deg * kDegToRad * (-1.0 + 2.0 * j / (grid - 1));
        const double a = lobe((Eigen::Vector2d(u, v) - peak).norm());
        s.push_back({u, v, a * (1 + kAmplitudeNoise * g(rng))});
      }
    auto f = core::fit_peak(s);
    if (!f) continue;
    s2 += (f->peak_rad - peak).squaredNorm() / 2;
    ++n;
  }
  return n > 0 ? std::sqrt(s2 / n) * kRadToDeg : std::numeric_limits<double>::infinity();
}

// RMS crossing error of fit_edge on `points` over ±L of a logistic step with 10–90 % = 1.21 mm
// (the simulated cell's footprint at 133 mm), the crossing 0.2 mm off the predicted one.
double edge_sigma_mm(int points, double half_mm, int trials) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> g(0, 1);
  const double tau = 1.21 / (2 * std::log(9.0)), s0 = 0.2;
  double s2 = 0;
  int n = 0;
  for (int t = 0; t < trials; ++t) {
    std::vector<core::EdgeSample> s;
    for (int k = 0; k < points; ++k) {
      const double x = half_mm * (-1.0 + 2.0 * k / (points - 1));
      const double a = 0.02 + 0.98 / (1 + std::exp((x - s0) / tau));  // falls: on → off the board
      s.push_back({x, a * (1 + kAmplitudeNoise * g(rng)) + 0.005 * 0.98 * g(rng)});
    }
    auto f = core::fit_edge(s);
    if (!f) continue;
    s2 += (f->crossing_mm - s0) * (f->crossing_mm - s0);
    ++n;
  }
  return n > 0 ? std::sqrt(s2 / n) : std::numeric_limits<double>::infinity();
}

// ---- designs ----

struct Design {
  std::string name;
  int tof = 30;
  int peakups = 4;
  int search_grid = 7;  // 0: no search pass
  double search_half_deg = 1.5;
  int fine_grid = 5;
  double fine_half_deg = 0.6;
  std::vector<double> water_paths{133, 123};
  std::vector<double> spins{0, 90, 180, 270};
  int scan_points = 21;
  double scan_half_mm = 2.5;
};

struct Outcome {
  core::RunTimeEstimate time;
  int tof = 0, peakup_samples = 0, edge_samples = 0, peakups = 0, crossings = 0;
  core::ToolSigma crlb, crlb_tof_only, crlb_no_edges;
  double sigma_peak_deg = 0, sigma_edge_mm = 0;
  double max_crossing_offset_mm = 0;
  bool ok = false;
  std::string why;
};

double tof_of(const core::Transform& flange, const core::ToolFrame& t, const core::Plane& p) {
  const Eigen::Vector3d o = flange * t.tcp_mm, b = flange.linear() * t.axis;
  const double dl = -(p.normal.dot(o) + p.d) / p.normal.dot(b);
  return 2 * dl / kSoundSpeed;
}

struct Sequence {
  std::vector<core::Joints> q;
  std::vector<bool> acquire;
  const core::RobotModel* model = nullptr;
  // The controller moves to the IK solution nearest the current joints (pointToJoint(herej())).
  void go(const core::Transform& t, bool acq) {
    const core::IkResult ik =
        q.empty()
            ? core::solve_reachable(
                  *model, t, core::Joints{0, 0, std::numbers::pi / 2, 0, std::numbers::pi / 4, 0})
            : core::solve_nearest(*model, t, q.back());
    q.push_back(ik.q_rad);
    acquire.push_back(acq);
  }
};

core::ToolSigma sigma_of(const core::FusedProblem& p, const core::FusedState& s) {
  auto info = core::fused_information(p, s);
  if (!info) return {};
  const Eigen::Matrix<double, 5, 5> c = info->covariance.topLeftCorner<5, 5>();
  return core::tool_sigma(c, s.tool);
}

core::FusedProblem base_problem() {
  core::FusedProblem p;
  p.plane = board().plane;
  p.sound_speed_mm_per_us = kSoundSpeed;
  p.nominal = nominal();
  return p;  // noise: FusedNoiseModel defaults (0.011 mm, 25 µrad, 0.3 ns)
}

Outcome run_paper(const core::MotionTimeModel& mt) {
  Outcome out;
  const core::RobotModel model = core::tx90xl_nominal();
  core::PlanOptions po;  // tfcald-sim.toml [acquisition]: 100 points, seed 1, margin 20, 40–100 mm
  auto plan = core::plan_acquisition(board(), nominal(), model, po);
  if (!plan) {
    out.why = "plan_acquisition: " + plan.error().message();
    return out;
  }
  Sequence seq{.q = {}, .acquire = {}, .model = &model};
  seq.go(plan->approach.base_T_flange, false);
  core::FusedProblem p = base_problem();
  for (const auto& pp : plan->points) {
    seq.go(pp.base_T_flange, true);
    p.tof.push_back({pp.base_T_flange, tof_of(pp.base_T_flange, truth(), p.plane), 0});
  }
  seq.go(plan->retract.base_T_flange, false);
  out.time = core::estimate_run_time(mt, seq.q, seq.acquire);
  out.tof = static_cast<int>(p.tof.size());
  core::FusedState st{truth(), 600.0, {}};
  out.crlb = out.crlb_tof_only = sigma_of(p, st);
  out.ok = true;
  return out;
}

Outcome run_fused(const Design& d, const core::MotionTimeModel& mt, int trials) {
  Outcome out;
  const core::RobotModel model = core::tx90xl_nominal();
  const core::Board b = board();
  const Eigen::Vector3d n = b.plane.normal.normalized();
  core::FusedProblem p = base_problem();
  Sequence seq{.q = {}, .acquire = {}, .model = &model};
  // 1. TOF stage.
  core::PlanOptions po;
  po.points = d.tof;
  auto plan = core::plan_acquisition(b, nominal(), model, po);
  if (!plan) {
    out.why = "plan_acquisition: " + plan.error().message();
    return out;
  }
  seq.go(plan->approach.base_T_flange, false);
  for (const auto& pp : plan->points) {
    seq.go(pp.base_T_flange, true);
    p.tof.push_back({pp.base_T_flange, tof_of(pp.base_T_flange, truth(), p.plane), 0});
  }
  // 2. Peak-ups (planned with the nominal tool: the geometry is what matters for time and CRLB).
  out.sigma_peak_deg = peakup_sigma_deg(d.fine_grid, d.fine_half_deg, trials);
  core::PeakupPlanOptions pk;
  pk.peakups = d.peakups;
  auto sites = core::plan_peakup_sites(b, nominal(), model, pk);
  if (!sites) {
    out.why = "plan_peakup_sites: " + sites.error().message();
    return out;
  }
  const Eigen::Matrix<double, 3, 2> axes = core::tangent_basis(n);
  for (const auto& site : *sites) {
    std::vector<std::pair<int, double>> passes;
    if (site.index == 0 && d.search_grid > 0) passes.emplace_back(d.search_grid, d.search_half_deg);
    passes.emplace_back(d.fine_grid, d.fine_half_deg);
    core::Transform last_centre = core::Transform::Identity();
    for (const auto& [grid, half] : passes) {
      auto pass = core::plan_peakup_pass(b, site, nominal(), nominal(), Eigen::Vector2d::Zero(),
                                         half, grid, model, pk);
      if (!pass) {
        out.why = "plan_peakup_pass: " + pass.error().message();
        return out;
      }
      for (const auto& pp : pass->poses) seq.go(pp.base_T_flange, true);
      out.peakup_samples += static_cast<int>(pass->poses.size());
      last_centre = pass->centre;
    }
    // The record of the fine pass: the orientation where the TRUE beam is along −n.
    const Eigen::Matrix3d r0 = last_centre.linear();
    core::PeakupRecord rec;
    rec.base_T_flange = last_centre;
    rec.base_T_flange.linear() = core::minimal_rotation((r0 * truth().axis).normalized(), -n) * r0;
    const double s = out.sigma_peak_deg * kDegToRad;
    rec.rotation_covariance_rad2 = s * s * axes * axes.transpose();
    p.peakups.push_back(rec);
  }
  out.peakups = static_cast<int>(p.peakups.size());
  // 3. Edge scans.
  out.sigma_edge_mm = edge_sigma_mm(d.scan_points, d.scan_half_mm, trials);
  core::EdgeScanOptions eo;
  eo.water_paths_mm = d.water_paths;
  eo.spins_deg = d.spins;
  eo.points = d.scan_points;
  eo.half_length_mm = d.scan_half_mm;
  auto scans = core::plan_edge_scan_set(b, nominal(), nominal(), model, eo);
  if (!scans) {
    out.why = "plan_edge_scan_set: " + scans.error().message();
    return out;
  }
  const auto edges = core::board_edges(b);
  core::FusedState st{truth(), 600.0, {}};
  for (std::size_t k = 0; k < 2; ++k) {
    const core::BoardEdge& e = edges[scans->edges[k]];
    st.edge_lines.push_back({e.outward, -e.outward.dot(e.point_mm)});
  }
  for (const auto& sc : scans->scans) {
    for (const auto& pp : sc.poses) seq.go(pp.base_T_flange, true);
    out.edge_samples += static_cast<int>(sc.poses.size());
    const std::size_t line = sc.edge == scans->edges[0] ? 0 : 1;
    // Where the TRUE beam axis crosses the edge line along the scan.
    const Eigen::Vector3d o = sc.start * truth().tcp_mm, bd = sc.start.linear() * truth().axis;
    const Eigen::Vector3d x0 = o + (-(n.dot(o) + 600.0) / n.dot(bd)) * bd;
    const core::EdgeLine& el = st.edge_lines[line];
    const double s0 = -(el.normal.dot(x0) + el.offset_mm) / el.normal.dot(sc.direction);
    out.max_crossing_offset_mm = std::max(out.max_crossing_offset_mm, std::abs(s0));
    core::EdgeRecord rec;
    rec.base_T_flange = core::edge_scan_pose(sc.start, sc.direction, s0);
    rec.scan_direction = sc.direction;
    rec.crossing_sigma_mm = out.sigma_edge_mm;
    rec.edge = line;
    p.edges.push_back(rec);
  }
  out.crossings = static_cast<int>(p.edges.size());
  // Retract above the last pose.
  core::Transform up =
      seq.q.empty() ? core::Transform::Identity() : core::forward_kinematics(model, seq.q.back());
  up.translation() += 50.0 * n;
  seq.go(up, false);
  out.time = core::estimate_run_time(mt, seq.q, seq.acquire);
  out.tof = static_cast<int>(p.tof.size());
  out.crlb = sigma_of(p, st);
  core::FusedProblem t = p;
  t.peakups.clear();
  t.edges.clear();
  out.crlb_tof_only = sigma_of(t, core::FusedState{truth(), 600.0, {}});
  core::FusedProblem ne = p;
  ne.edges.clear();
  out.crlb_no_edges = sigma_of(ne, core::FusedState{truth(), 600.0, {}});
  out.ok = true;
  return out;
}

std::string fmt_spins(const std::vector<double>& v) {
  std::string s;
  for (double x : v) s += (s.empty() ? "" : "/") + std::to_string(static_cast<int>(x));
  return s;
}

void print_row(const char* name, const std::string& what, const Outcome& o) {
  if (!o.ok) {
    std::printf("| %s | %s | FAILED: %s |\n", name, what.c_str(), o.why.c_str());
    return;
  }
  std::printf("| %s | %s | %d | %d | %.1f | %.1f | %.1f | %.4f | %.4f | %.5f |\n", name,
              what.c_str(), o.time.moves, o.time.acquisitions, o.time.motion_s, o.time.fixed_s,
              o.time.total_s, o.crlb.axis_sigma_deg, o.crlb.tcp_lateral_sigma_mm(0),
              o.crlb.tcp_axial_sigma_mm);
}

}  // namespace

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 300;
  core::MotionTimeModel mt;  // speed 20 %, settle 50 ms (tfcald-sim.toml), defaults documented
  std::printf(
      "motion model: speed %.0f %%, accel = max speed / 0.4 s (assumption, unverified), "
      "settle %.3f s, acquisition %.3f s, command %.3f s\n",
      100 * mt.speed_fraction, mt.settle_s, mt.acquisition_s, mt.command_overhead_s);
  std::printf(
      "acquisition estimate: acquisition_time_s(16, 1000 Hz, 4, 5 ms, 32768 B, 1 MB/s) = "
      "%.3f s\n\n",
      core::acquisition_time_s(16, 1000, 4, 0.005, 32768, 1e6));

  std::vector<Design> designs;
  Design brief;
  brief.name = "F0 brief";
  designs.push_back(brief);
  Design a = brief;
  a.name = "F1";
  a.scan_points = 11;
  designs.push_back(a);
  Design b2 = a;
  b2.name = "F2";
  b2.spins = {0, 180};
  designs.push_back(b2);
  Design c = b2;
  c.name = "F3";
  c.search_grid = 5;
  designs.push_back(c);
  Design e = c;
  e.name = "F4";
  e.peakups = 3;
  e.scan_points = 9;
  e.scan_half_mm = 2.0;
  designs.push_back(e);
  Design f = c;
  f.name = "F5";
  f.tof = 20;
  f.spins = {0, 90, 180, 270};
  f.water_paths = {133};
  designs.push_back(f);

  std::printf(
      "| design | what | moves | acquisitions | motion [s] | fixed [s] | total [s] | CRLB axis "
      "[deg] | CRLB lateral (largest) [mm] | CRLB axial [mm] |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n");
  const Outcome paper = run_paper(mt);
  print_row("paper", "100 TOF (plan_acquisition)", paper);
  std::vector<Outcome> outs;
  for (const Design& d : designs) {
    const std::string what =
        std::to_string(d.tof) + " TOF + " + std::to_string(d.peakups) + " peak-ups (" +
        (d.search_grid > 0 ? std::to_string(d.search_grid) + "×" + std::to_string(d.search_grid) +
                                 " ±" + std::to_string(d.search_half_deg).substr(0, 3) + "° + "
                           : std::string()) +
        std::to_string(d.fine_grid) + "×" + std::to_string(d.fine_grid) + " ±" +
        std::to_string(d.fine_half_deg).substr(0, 3) + "°) + 2 edges × " +
        std::to_string(d.spins.size()) + " spins (" + fmt_spins(d.spins) + ") × " +
        std::to_string(d.water_paths.size()) + " paths × " + std::to_string(d.scan_points) +
        " pts ±" + std::to_string(d.scan_half_mm).substr(0, 3) + " mm";
    outs.push_back(run_fused(d, mt, trials));
    print_row(d.name.c_str(), what, outs.back());
  }
  std::printf(
      "\nper design: per-record σ used (fit Monte Carlo, %d trials), samples, CRLB of its "
      "TOF records alone and of TOF + peak-ups (no edges):\n\n",
      trials);
  std::printf(
      "| design | σ peak-up [deg/axis] | σ crossing [mm] | TOF / peak-up / edge samples | "
      "peak-ups / crossings | max |s0| [mm] | TOF-only CRLB axis, lateral | TOF+peak-up lateral "
      "(predicted-crossing σ) |\n|---|---|---|---|---|---|---|---|\n");
  for (std::size_t i = 0; i < designs.size(); ++i) {
    const Outcome& o = outs[i];
    if (!o.ok) continue;
    std::printf("| %s | %.4f | %.4f | %d / %d / %d | %d / %d | %.2f | %.3f°, %.3f mm | %.3f mm |\n",
                designs[i].name.c_str(), o.sigma_peak_deg, o.sigma_edge_mm, o.tof, o.peakup_samples,
                o.edge_samples, o.peakups, o.crossings, o.max_crossing_offset_mm,
                o.crlb_tof_only.axis_sigma_deg, o.crlb_tof_only.tcp_lateral_sigma_mm(0),
                o.crlb_no_edges.tcp_lateral_sigma_mm(0));
  }
  // Sensitivity of the time to the two unverified motion assumptions.
  std::printf("\nsensitivity (total [s]): paper vs each design\n\n| model | paper |");
  for (const Design& d : designs) std::printf(" %s |", d.name.c_str());
  std::printf("\n|---|---|");
  for (std::size_t i = 0; i < designs.size(); ++i) std::printf("---|");
  std::printf("\n");
  const auto sens = [&](const char* name, core::MotionTimeModel m) {
    std::printf("| %s | %.1f |", name, run_paper(m).time.total_s);
    for (const Design& d : designs) std::printf(" %.1f |", run_fused(d, m, 20).time.total_s);
    std::printf("\n");
  };
  core::MotionTimeModel slow = mt;
  for (std::size_t i = 0; i < 6; ++i) slow.max_joint_accel_deg_s2[i] = mt.max_joint_speed_deg_s[i];
  sens("accel = max speed / 1 s", slow);
  core::MotionTimeModel scaled = mt;
  scaled.acceleration_scales_with_speed = true;
  sens("accel scaled by the speed fraction too", scaled);
  core::MotionTimeModel slow_acq = mt;
  slow_acq.acquisition_s = 0.15;
  sens("acquisition 0.15 s", slow_acq);
  core::MotionTimeModel sim_settle = mt;
  sim_settle.settle_s = 0.3;
  sens("settle 0.3 s (tfcald.toml)", sim_settle);
  return paper.ok ? 0 : 1;
}
