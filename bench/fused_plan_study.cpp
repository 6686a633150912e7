// Planning study of the fused routine (issue 10; docs/fused-acquisition.md): for the simulated
// cell's geometry (config/tfcald-sim.toml: plane z = −600, board 300 × 200 mm centred at
// (800, 0, −600), nominal tool TCP (0, 0, 180) axis z, focus 133 mm, TOF water paths 40–100 mm,
// tilt acceptance 1°, speed 20 %), per design: moves, acquisitions, the estimated run time on a
// real arm (core::MotionTimeModel) and the Cramér–Rao bound of the design at a plausible truth
// (core::fused_information; robot 0.011 mm / 25 µrad, TOF 0.3 ns, per-record σ of the peak-ups
// and crossings from a Monte Carlo of core::fit_peak / core::fit_edge on a generic lobe and edge,
// printed). Compares the paper's 100-point TOF routine with fused designs, and solves each design
// (core::solve_fused) on its records perturbed by the noise model.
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
// A plausible hidden tool: the simulated cell's (config/simcell.toml [tool]): TCP 1.5 mm lateral
// and 2.4 mm axial off the drawing, axis 0.62° off z.
core::ToolFrame truth() {
  core::ToolFrame t;
  t.tcp_mm = {0.8, -1.3, 182.4};
  t.axis = Eigen::Vector3d(0.006, -0.009, 1.0).normalized();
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

struct FitStats {
  double rms = 0;     // per component (peak-up [deg]) or of the crossing [mm]
  double failed = 0;  // fraction of trials whose fit failed
};

// fit_peak on a grid×grid ±h grid of the lobe with 1 % noise. The true peak is `offset_deg` off
// the grid centre (fine passes), or uniform on a disk of that radius (search passes, which fit
// with a 3 % floor so that the far flanks count). RMS error per tilt component.
FitStats peakup_fit(int grid, double half_deg, double offset_deg, bool search, int trials) {
  std::mt19937_64 rng(11);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> u01(0, 1);
  core::PeakFitOptions fo;
  if (search) fo.floor_fraction = core::PeakupPlanOptions{}.search_floor_fraction;
  double s2 = 0;
  int n = 0, failed = 0;
  for (int t = 0; t < trials; ++t) {
    Eigen::Vector2d peak(offset_deg * kDegToRad, -0.6 * offset_deg * kDegToRad);
    if (search) {
      const double r = offset_deg * std::sqrt(u01(rng)), a = 2 * std::numbers::pi * u01(rng);
      peak = r * kDegToRad * Eigen::Vector2d(std::cos(a), std::sin(a));
    }
    std::vector<core::PeakSample> s;
    for (int j = 0; j < grid; ++j)
      for (int i = 0; i < grid; ++i) {
        const double u = half_deg * kDegToRad * (-1.0 + 2.0 * i / (grid - 1));
        const double v = half_deg * kDegToRad * (-1.0 + 2.0 * j / (grid - 1));
        const double a = lobe((Eigen::Vector2d(u, v) - peak).norm());
        s.push_back({u, v, a * (1 + kAmplitudeNoise * g(rng))});
      }
    auto f = core::fit_peak(s, fo);
    if (!f || (f->peak_rad - peak).norm() > 0.5 * kDegToRad) {
      ++failed;
      continue;
    }
    s2 += (f->peak_rad - peak).squaredNorm() / 2;
    ++n;
  }
  return {n > 0 ? std::sqrt(s2 / n) * kRadToDeg : std::numeric_limits<double>::infinity(),
          static_cast<double>(failed) / trials};
}

// fit_edge on `points` over ±L of a logistic step with 10–90 % = 1.21 mm (the simulated cell's
// footprint at 133 mm), 1 % + 0.5 % of the step noise; the true crossing off the predicted one
// by N(0, prior_mm²) (the lateral σ of the tool the scans are planned with).
FitStats edge_fit(int points, double half_mm, double prior_mm, int trials, double width_mm = 1.21) {
  std::mt19937_64 rng(12);
  std::normal_distribution<double> g(0, 1);
  const double tau = width_mm / (2 * std::log(9.0));
  double s2 = 0;
  int n = 0, failed = 0;
  for (int t = 0; t < trials; ++t) {
    const double s0 = prior_mm * g(rng);
    std::vector<core::EdgeSample> s;
    for (int k = 0; k < points; ++k) {
      const double x = half_mm * (-1.0 + 2.0 * k / (points - 1));
      const double a = 0.02 + 0.98 / (1 + std::exp((x - s0) / tau));  // falls: on → off the board
      s.push_back({x, a * (1 + kAmplitudeNoise * g(rng)) + 0.005 * 0.98 * g(rng)});
    }
    auto f = core::fit_edge(s);
    if (!f || std::abs(f->crossing_mm - s0) > 0.2) {
      ++failed;
      continue;
    }
    s2 += (f->crossing_mm - s0) * (f->crossing_mm - s0);
    ++n;
  }
  return {n > 0 ? std::sqrt(s2 / n) : std::numeric_limits<double>::infinity(),
          static_cast<double>(failed) / trials};
}

// ---- designs ----

struct Design {
  std::string name;
  int tof = 30;
  int peakups = 4;
  int search_grid = 7;  // first peak-up only; 0: no search pass
  double search_half_deg = 1.5;
  int fine_grid = 5;
  double fine_half_deg = 0.6;
  std::vector<double> water_paths{133, 123};
  std::vector<double> spins{0, 90, 180, 270};
  int scan_points = 21;
  double scan_half_mm = 2.5;
  bool search_is_record = false;  // the first peak-up is its search pass alone (its fit the record)
};

// The tool the daemon plans the fine passes and the edge scans with: after the TOF stage and the
// first peak-up, the axis is known to ~0.003° and the lateral TCP to ~0.3 mm (1σ, TOF + peak-ups).
core::ToolFrame estimate() {
  core::ToolFrame t = truth();
  t.tcp_mm += Eigen::Vector3d(0.3, -0.3, 0.0);
  return t;
}

struct Outcome {
  core::RunTimeEstimate time, tof_time, peakup_time, edge_time;
  int tof = 0, peakup_samples = 0, edge_samples = 0, peakups = 0, crossings = 0;
  core::ToolSigma crlb, crlb_tof_only, crlb_no_edges;
  FitStats search, fine, edge;
  double max_crossing_offset_mm = 0;
  core::FusedProblem problem;  // noise-free records at the truth
  core::FusedState truth_state;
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
  // The controller moves to the IK solution nearest the current joints (VAL3 pointToJoint with
  // herej(); the simulated cell's solve_nearest).
  void go(const core::Transform& t, bool acq) {
    const core::IkResult ik = q.empty()
                                  ? core::solve_reachable(*model, t, core::PlanOptions{}.seed_rad)
                                  : core::solve_nearest(*model, t, q.back());
    q.push_back(ik.q_rad);
    acquire.push_back(acq);
  }
  // The moves from index `from` (the arm at q[from − 1]) up to `to` (exclusive).
  core::RunTimeEstimate part(const core::MotionTimeModel& m, std::size_t from,
                             std::size_t to) const {
    std::vector<core::Joints> qq(q.begin() + static_cast<std::ptrdiff_t>(from - 1),
                                 q.begin() + static_cast<std::ptrdiff_t>(to));
    std::vector<bool> aa(acquire.begin() + static_cast<std::ptrdiff_t>(from - 1),
                         acquire.begin() + static_cast<std::ptrdiff_t>(to));
    return core::estimate_run_time(m, qq, aa);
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
  out.tof_time = out.time;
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
  // 1. TOF stage (the paper's planner with fewer points).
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
  const std::size_t peakup_start = seq.q.size();
  // 2. Peak-ups, planned with the nominal tool (the design's geometry is what matters here; the
  // daemon plans each with its current estimate). Records: the orientation where the TRUE beam
  // is along −n, with the fine pass's fit σ.
  if (d.search_grid > 0)
    out.search = peakup_fit(d.search_grid, d.search_half_deg, 1.0, true, trials);  // ≤ 1° off
  out.fine = peakup_fit(d.fine_grid, d.fine_half_deg, 0.05, false, trials);
  core::PeakupPlanOptions pk;
  pk.peakups = d.peakups;
  auto sites = core::plan_peakup_sites(b, nominal(), model, pk);
  if (!sites) {
    out.why = "plan_peakup_sites: " + sites.error().message();
    return out;
  }
  const Eigen::Matrix<double, 3, 2> axes = core::tangent_basis(n);
  for (const auto& site : *sites) {
    struct Pass {
      int grid;
      double half;
      bool on_nominal;  // centred on the nominal axis (the first search), else on the estimate
    };
    std::vector<Pass> passes;
    const bool first = site.index == 0 && d.search_grid > 0;
    if (first) passes.push_back({d.search_grid, d.search_half_deg, true});
    if (!first || !d.search_is_record) passes.push_back({d.fine_grid, d.fine_half_deg, false});
    core::Transform last_centre = core::Transform::Identity();
    for (const Pass& ps : passes) {
      pk.seed_rad = seq.q.back();
      // The search is centred on the nominal axis; fine passes on the current estimate.
      const core::ToolFrame tool = ps.on_nominal ? nominal() : estimate();
      auto pass = core::plan_peakup_pass(b, site, tool, nominal(), Eigen::Vector2d::Zero(), ps.half,
                                         ps.grid, model, pk);
      if (!pass) {
        out.why = "plan_peakup_pass: " + pass.error().message();
        return out;
      }
      for (const auto& pp : pass->poses) seq.go(pp.base_T_flange, true);
      out.peakup_samples += static_cast<int>(pass->poses.size());
      last_centre = pass->centre;
    }
    const Eigen::Matrix3d r0 = last_centre.linear();
    core::PeakupRecord rec;
    rec.base_T_flange = last_centre;
    rec.base_T_flange.linear() = core::minimal_rotation((r0 * truth().axis).normalized(), -n) * r0;
    const double s = (first && d.search_is_record ? out.search.rms : out.fine.rms) * kDegToRad;
    rec.rotation_covariance_rad2 = s * s * axes * axes.transpose();
    p.peakups.push_back(rec);
  }
  out.peakups = static_cast<int>(p.peakups.size());
  const std::size_t edge_start = seq.q.size();
  {
    core::FusedProblem ne = p;
    out.crlb_no_edges = sigma_of(ne, core::FusedState{truth(), 600.0, {}});
  }
  // 3. Edge scans, ordered from where the peak-ups left the arm; the crossing prior is the
  // lateral σ of TOF + peak-ups.
  out.edge =
      edge_fit(d.scan_points, d.scan_half_mm, out.crlb_no_edges.tcp_lateral_sigma_mm(0), trials);
  core::EdgeScanOptions eo;
  eo.water_paths_mm = d.water_paths;
  eo.spins_deg = d.spins;
  eo.points = d.scan_points;
  eo.half_length_mm = d.scan_half_mm;
  eo.seed_rad = seq.q.back();
  auto scans = core::plan_edge_scan_set(b, estimate(), nominal(), model, eo);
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
    rec.crossing_sigma_mm = out.edge.rms;
    rec.edge = line;
    p.edges.push_back(rec);
  }
  out.crossings = static_cast<int>(p.edges.size());
  // Retract 50 mm above the last pose.
  core::Transform up = core::forward_kinematics(model, seq.q.back());
  up.translation() += 50.0 * n;
  seq.go(up, false);
  out.time = core::estimate_run_time(mt, seq.q, seq.acquire);
  out.tof_time = seq.part(mt, 1, peakup_start);
  out.peakup_time = seq.part(mt, peakup_start, edge_start);
  out.edge_time = seq.part(mt, edge_start, seq.q.size());
  out.tof = static_cast<int>(p.tof.size());
  out.crlb = sigma_of(p, st);
  out.problem = p;
  out.truth_state = st;
  core::FusedProblem t = p;
  t.peakups.clear();
  t.edges.clear();
  out.crlb_tof_only = sigma_of(t, core::FusedState{truth(), 600.0, {}});
  out.ok = true;
  return out;
}

// The design solved: each record perturbed by the noise model (the arm stands at its commanded
// pose moved by 0.011 mm / 25 µrad per axis, one draw per record; TOF + 0.3 ns; peak-up and
// crossing + their fit σ), then core::solve_fused from the nominal tool. A check that the design
// is solvable and reaches its bound, not a test of the fits (those are in accuracy.md).
struct SolveStats {
  double lat = 0, ax = 0, axis = 0;        // RMS errors: lateral per axis [mm], axial, axis [deg]
  double lat_s = 0, ax_s = 0, axis_s = 0;  // mean reported σ
  int runs = 0, failed = 0;
};
SolveStats solve_mc(const Outcome& o, int runs) {
  SolveStats r;
  std::mt19937_64 rng(2026);
  std::normal_distribution<double> g(0, 1);
  const core::FusedNoiseModel nm;
  const Eigen::Vector3d n = board().plane.normal.normalized();
  const Eigen::Matrix<double, 3, 2> axes = core::tangent_basis(n);
  const core::ToolFrame tt = truth();
  const auto arm = [&](const core::Transform& c) {
    core::Transform a = c;
    const Eigen::Vector3d w(g(rng), g(rng), g(rng));
    a.linear() =
        Eigen::AngleAxisd(nm.robot_orientation_sigma_rad * w.norm(), w.normalized()) * c.linear();
    a.translation() += nm.robot_position_sigma_mm * Eigen::Vector3d(g(rng), g(rng), g(rng));
    return a;
  };
  for (int k = 0; k < runs; ++k) {
    core::FusedProblem p = o.problem;
    for (auto& t : p.tof)
      t.tof_us = tof_of(arm(t.base_T_flange), tt, p.plane) + nm.tof_sigma_us * g(rng);
    for (auto& pk : p.peakups) {
      // The commanded orientation at which the actual beam is normal: Exp(−δφ)·R*, then the fit.
      const core::Transform a = arm(pk.base_T_flange);
      const Eigen::Matrix3d back = pk.base_T_flange.linear() * a.linear().transpose();
      const double s = std::sqrt(pk.rotation_covariance_rad2.trace() / 2);
      const Eigen::Vector3d w = axes * Eigen::Vector2d(s * g(rng), s * g(rng));
      pk.base_T_flange.linear() =
          Eigen::AngleAxisd(w.norm(), w.norm() > 0 ? w.normalized() : Eigen::Vector3d::UnitX()) *
          back * pk.base_T_flange.linear();
    }
    for (auto& e : p.edges) {
      const core::EdgeLine& el = o.truth_state.edge_lines[e.edge];
      const core::Transform a = arm(e.base_T_flange);
      const Eigen::Vector3d orig = a * tt.tcp_mm, b = a.linear() * tt.axis;
      const Eigen::Vector3d x = orig + (-(n.dot(orig) + p.plane.d) / n.dot(b)) * b;
      const double ds = -(el.normal.dot(x) + el.offset_mm) / el.normal.dot(e.scan_direction);
      e.base_T_flange = core::edge_scan_pose(e.base_T_flange, e.scan_direction,
                                             ds + e.crossing_sigma_mm * g(rng));
    }
    auto f = core::solve_fused(p);
    if (!f) {
      ++r.failed;
      continue;
    }
    const Eigen::Vector3d ax = tt.axis, err = f->state.tool.tcp_mm - tt.tcp_mm;
    r.lat += (err - ax * ax.dot(err)).squaredNorm() / 2;
    r.ax += ax.dot(err) * ax.dot(err);
    const double ang =
        std::atan2(f->state.tool.axis.cross(ax).norm(), f->state.tool.axis.dot(ax)) * kRadToDeg;
    r.axis += ang * ang;
    r.lat_s += f->sigma.tcp_lateral_sigma_mm.norm() / std::sqrt(2.0);
    r.ax_s += f->sigma.tcp_axial_sigma_mm;
    r.axis_s += f->sigma.axis_sigma_deg;
    ++r.runs;
  }
  if (r.runs > 0) {
    r.lat = std::sqrt(r.lat / r.runs);
    r.ax = std::sqrt(r.ax / r.runs);
    r.axis = std::sqrt(r.axis / r.runs);
    r.lat_s /= r.runs;
    r.ax_s /= r.runs;
    r.axis_s /= r.runs;
  }
  return r;
}

std::string num(double x, int prec = 1) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", prec, x);
  return b;
}

std::string describe(const Design& d) {
  std::string spins;
  for (double x : d.spins) spins += (spins.empty() ? "" : "/") + num(x, 0);
  std::string paths;
  for (double x : d.water_paths) paths += (paths.empty() ? "" : "/") + num(x, 0);
  std::string s = std::to_string(d.tof) + " TOF + " + std::to_string(d.peakups) + " peak-ups (";
  if (d.search_grid > 0)
    s += "first " + std::to_string(d.search_grid) + "×" + std::to_string(d.search_grid) + " ±" +
         num(d.search_half_deg) + (d.search_is_record ? "° alone, others " : "° then ");
  s += std::to_string(d.fine_grid) + "×" + std::to_string(d.fine_grid) + " ±" +
       num(d.fine_half_deg) + "°) + 2 edges × spins " + spins + " × paths " + paths + " mm, " +
       std::to_string(d.scan_points) + " points ±" + num(d.scan_half_mm) + " mm";
  return s;
}

void print_row(const std::string& name, const std::string& what, const Outcome& o) {
  if (!o.ok) {
    std::printf("| %s | %s | FAILED: %s |\n", name.c_str(), what.c_str(), o.why.c_str());
    return;
  }
  std::printf(
      "| %s | %s | %d | %.1f | %.1f | %.1f | %d: %.1f (%.1f) / %d: %.1f (%.1f) / %d: %.1f (%.1f) | "
      "%.4f | %.4f | %.5f |\n",
      name.c_str(), what.c_str(), o.time.moves, o.time.motion_s, o.time.fixed_s, o.time.total_s,
      o.tof_time.moves, o.tof_time.total_s, o.tof_time.motion_s, o.peakup_time.moves,
      o.peakup_time.total_s, o.peakup_time.motion_s, o.edge_time.moves, o.edge_time.total_s,
      o.edge_time.motion_s, o.crlb.axis_sigma_deg, o.crlb.tcp_lateral_sigma_mm(0),
      o.crlb.tcp_axial_sigma_mm);
}

}  // namespace

int main(int argc, char** argv) {
  const int trials = argc > 1 ? std::atoi(argv[1]) : 300;
  const core::MotionTimeModel mt;  // speed 20 %, settle 50 ms (tfcald-sim.toml)
  std::printf(
      "motion model: speed %.0f %%, accel = 4 x max speed, full speed in 0.25 s (assumption, "
      "unverified; the simulated cell's [robot] max_joint_accel_deg_s2), "
      "settle %.3f s, acquisition %.3f s, command %.3f s\n",
      100 * mt.speed_fraction, mt.settle_s, mt.acquisition_s, mt.command_overhead_s);
  std::printf(
      "acquisition estimate: acquisition_time_s(16, 1000 Hz, 4, 5 ms, 32768 B, 1 MB/s) = %.3f s\n"
      "truth: TCP (0.8, -1.3, 182.4) mm, axis (0.006, -0.009, 1) (config/simcell.toml)\n\n",
      core::acquisition_time_s(16, 1000, 4, 0.005, 32768, 1e6));

  // The search pass of the first peak-up: which grid finds a peak up to 1° (or 0.7°) off its
  // centre (the axis prior: the nominal axis or the TOF stage's estimate).
  std::printf(
      "search pass (first peak-up): fit_peak with a 3 %% floor, peak uniform on a disk of the "
      "prior radius\n\n| grid | ±h [deg] | moves | prior 0.7°: RMS [deg], failures | prior 1.0°: "
      "RMS [deg], failures |\n|---|---|---|---|---|\n");
  for (const auto& [grid, half] : std::vector<std::pair<int, double>>{
           {5, 1.0}, {5, 1.2}, {5, 1.5}, {6, 1.25}, {6, 1.5}, {7, 1.2}, {7, 1.5}}) {
    const FitStats a = peakup_fit(grid, half, 0.7, true, trials);
    const FitStats b = peakup_fit(grid, half, 1.0, true, trials);
    std::printf("| %d×%d | %.2f | %d | %.4f, %.1f %% | %.4f, %.1f %% |\n", grid, grid, half,
                grid * grid, a.rms, 100 * a.failed, b.rms, 100 * b.failed);
  }
  std::printf("\n");

  // The edge scans: σ of the crossing and failures vs points and footprint width (10–90 %: 1.21 mm
  // at 133 mm, 0.86 mm at 100 mm on the simulated cell), the crossing N(0, 0.38 mm²) off.
  std::printf(
      "edge scan: fit_edge, crossing N(0, 0.38 mm^2) off the predicted one\n\n| points | ±L [mm] | "
      "10–90 %% 1.21 mm: RMS [mm], failures | 10–90 %% 0.86 mm: RMS [mm], failures |\n"
      "|---|---|---|---|\n");
  for (const auto& [points, half] :
       std::vector<std::pair<int, double>>{{7, 2.0}, {9, 2.0}, {11, 2.5}, {21, 2.5}}) {
    const FitStats a = edge_fit(points, half, 0.38, trials, 1.21);
    const FitStats b = edge_fit(points, half, 0.38, trials, 0.86);
    std::printf("| %d | %.1f | %.4f, %.1f %% | %.4f, %.1f %% |\n", points, half, a.rms,
                100 * a.failed, b.rms, 100 * b.failed);
  }
  std::printf("\n");

  std::vector<Design> designs;
  Design brief;
  brief.name = "F0 (brief)";
  designs.push_back(brief);
  const auto make = [](std::string name, int tof, int peakups, int search, double search_half,
                       int fine, std::vector<double> spins, int points, double half) {
    Design d;
    d.name = std::move(name);
    d.tof = tof;
    d.peakups = peakups;
    d.search_grid = search;
    d.search_half_deg = search_half;
    d.fine_grid = fine;
    d.spins = std::move(spins);
    d.scan_points = points;
    d.scan_half_mm = half;
    return d;
  };
  const auto quick = [&](std::string name, int tof, int peakups, int points, double half) {
    Design d = make(std::move(name), tof, peakups, 5, 1.0, 4, {0, 180}, points, half);
    d.search_is_record = true;
    return d;
  };
  designs.push_back(make("F1", 30, 4, 7, 1.5, 5, {0, 180}, 11, 2.5));
  designs.push_back(quick("F2", 20, 3, 9, 2.0));
  designs.push_back(quick("F3", 20, 3, 7, 2.0));
  designs.push_back(quick("F4", 15, 3, 7, 2.0));
  designs.push_back(quick("F5", 20, 2, 7, 2.0));
  {
    // The defaults of core/fused_plan.hpp (the chosen design; F6 of the search above).
    const core::PeakupPlanOptions pk;
    const core::EdgeScanOptions eo;
    Design d =
        make("D (default)", core::kFusedTofPoints, pk.peakups, pk.search_grid,
             pk.search_half_range_deg, pk.fine_grid, eo.spins_deg, eo.points, eo.half_length_mm);
    d.fine_half_deg = pk.fine_half_range_deg;
    d.water_paths = eo.water_paths_mm;
    d.search_is_record = true;
    // The design tfcald runs (docs/fused-acquisition.md "What tfcald does"); stop if the core
    // defaults drift from it.
    if (d.tof != 15 || d.peakups != 2 || d.search_grid != 5 || d.search_half_deg != 1.0 ||
        d.fine_grid != 4 || d.fine_half_deg != 0.6 || pk.water_path_mm != 133.0 ||
        d.spins != std::vector<double>{0, 180} || d.water_paths != std::vector<double>{133, 123} ||
        d.scan_points != 7 || d.scan_half_mm != 2.0) {
      std::fprintf(stderr, "the core defaults are not the documented default design\n");
      return 2;
    }
    designs.push_back(d);
    // The same when the search's peak is more than half its range (but less than its range) off
    // the centre: tfcald then adds a fine pass at that site centred on the peak. On the simulated
    // cell, whose axis is 0.62° off the nominal one the search is centred on, it does.
    d.name = "D + fine pass";
    d.search_is_record = false;
    designs.push_back(d);
  }
  designs.push_back(quick("F7", 15, 3, 9, 2.0));
  std::printf(
      "| design | what | moves | motion [s] | fixed [s] | total [s] | TOF / peak-up / edge stage: "
      "moves: total [s] (motion [s]) | CRLB axis [deg] | CRLB lateral, largest [mm] | CRLB axial "
      "[mm] |\n"
      "|---|---|---|---|---|---|---|---|---|---|\n");
  const Outcome paper = run_paper(mt);
  print_row("paper", "100 TOF (plan_acquisition, tfcald-sim.toml [acquisition])", paper);
  std::vector<Outcome> outs;
  for (const Design& d : designs) {
    outs.push_back(run_fused(d, mt, trials));
    print_row(d.name, describe(d), outs.back());
  }
  std::printf(
      "\nper design: the per-record σ used (fit Monte Carlo, %d trials; failures = fit failed or "
      "off by > 0.5° / 0.2 mm), samples, and the CRLB of its TOF records alone and of TOF + "
      "peak-ups (= the σ of the crossing the scans are planned around):\n\n",
      trials);
  std::printf(
      "| design | search pass: RMS [deg], failures (peak ≤ 1° off) | fine pass σ [deg/axis] | "
      "crossing σ [mm], failures | TOF / peak-up / edge samples | peak-ups / crossings | max "
      "abs(s0) "
      "[mm] | TOF-only CRLB axis, lateral | TOF + peak-up lateral σ |\n"
      "|---|---|---|---|---|---|---|---|---|\n");
  for (std::size_t i = 0; i < designs.size(); ++i) {
    const Outcome& o = outs[i];
    if (!o.ok) continue;
    std::printf(
        "| %s | %.4f, %.1f %% | %.4f | %.4f, %.1f %% | %d / %d / %d | %d / %d | %.2f | %.3f°, "
        "%.3f mm | %.3f mm |\n",
        designs[i].name.c_str(), o.search.rms, 100 * o.search.failed, o.fine.rms, o.edge.rms,
        100 * o.edge.failed, o.tof, o.peakup_samples, o.edge_samples, o.peakups, o.crossings,
        o.max_crossing_offset_mm, o.crlb_tof_only.axis_sigma_deg,
        o.crlb_tof_only.tcp_lateral_sigma_mm(0), o.crlb_no_edges.tcp_lateral_sigma_mm(0));
  }
  // The designs solved with noisy records.
  std::printf(
      "\nsolve_fused on the design's records perturbed by the noise model (%d runs each; lateral "
      "per axis):\n\n| design | runs (failed) | RMS lateral [mm] | mean σ lateral | RMS axial [mm] "
      "| "
      "mean σ axial | RMS axis [deg] | mean σ axis |\n|---|---|---|---|---|---|---|---|\n",
      trials / 5);
  for (std::size_t i = 0; i < designs.size(); ++i) {
    if (!outs[i].ok) continue;
    const SolveStats r = solve_mc(outs[i], trials / 5);
    std::printf("| %s | %d (%d) | %.4f | %.4f | %.5f | %.5f | %.4f | %.4f |\n",
                designs[i].name.c_str(), r.runs, r.failed, r.lat, r.lat_s, r.ax, r.ax_s, r.axis,
                r.axis_s);
  }
  // Sensitivity of the time to the unverified parts of the motion model.
  std::printf("\nsensitivity of the total [s] to the motion model\n\n| model | paper |");
  for (const Design& d : designs) std::printf(" %s |", d.name.c_str());
  std::printf("\n|---|---|");
  for (std::size_t i = 0; i < designs.size(); ++i) std::printf("---|");
  std::printf("\n");
  const auto sens = [&](const char* name, const core::MotionTimeModel& m) {
    std::printf("| %s | %.1f |", name, run_paper(m).time.total_s);
    for (const Design& d : designs) std::printf(" %.1f |", run_fused(d, m, 10).time.total_s);
    std::printf("\n");
  };
  sens("the model above", mt);
  core::MotionTimeModel slow = mt;
  for (std::size_t i = 0; i < 6; ++i) slow.max_joint_accel_deg_s2[i] = mt.max_joint_speed_deg_s[i];
  sens("full speed in 1 s (accel / 4)", slow);
  core::MotionTimeModel mid = mt;
  for (std::size_t i = 0; i < 6; ++i)
    mid.max_joint_accel_deg_s2[i] = mt.max_joint_speed_deg_s[i] / 0.4;
  sens("full speed in 0.4 s (accel / 1.6; the earlier assumption)", mid);
  core::MotionTimeModel fast = mt;
  for (std::size_t i = 0; i < 6; ++i)
    fast.max_joint_accel_deg_s2[i] = mt.max_joint_speed_deg_s[i] / 0.1;
  sens("full speed in 0.1 s (accel × 2.5)", fast);
  core::MotionTimeModel scaled = mt;
  scaled.acceleration_scales_with_speed = true;
  sens("accel scaled by the speed fraction too", scaled);
  core::MotionTimeModel slow_acq = mt;
  slow_acq.acquisition_s = 0.15;
  sens("acquisition 0.15 s", slow_acq);
  core::MotionTimeModel settle = mt;
  settle.settle_s = 0.3;
  sens("settle 0.3 s (config/tfcald.toml)", settle);
  core::MotionTimeModel speed10 = mt;
  speed10.speed_fraction = 0.1;
  sens("speed 10 % (config/tfcald.toml)", speed10);
  return paper.ok ? 0 : 1;
}
