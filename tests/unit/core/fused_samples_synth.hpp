#pragma once
// Raw peak-up and edge-scan SAMPLES (records of kinds peakup and edge, docs/record-format.md) and
// TOF records from an independent synthetic cell, for the tests of core/fused_records.hpp,
// core::to_fused_problem and `tfcal solve` on such files. The physics are fused_synth.hpp's (its
// pulse-echo Airy lobe, logistic edge, ray geometry and robot noise: not the core's erf step or
// log-quartic lobe); unlike fused_synth.hpp nothing here calls the core's fits: the grid and the
// scans are rendered and written as raw samples, and the test's code under test fits them.
//
// Robot noise: the records hold the commanded poses; the arm stands at that pose perturbed by one
// draw per TOF record, per peak-up and per edge scan (nearby poses share the arm's error).
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "fused_synth.hpp"
#include "tfcal/core/pose.hpp"
#include "tfcal/proto/problem.hpp"

namespace tfcal::synth {

struct SampleDesign {
  std::uint64_t seed = 1;
  double robot_position_sigma_mm = 0.011;
  double robot_orientation_sigma_rad = 25e-6;
  double tof_sigma_us = 0.0003;
  double amplitude_noise = 0.01;  // relative
  double sound_speed_mm_per_us = 1.48238;
  int tof_records = 100;
  double tof_tilt_max_deg = 1.0;
  double tof_distance_min_mm = 45, tof_distance_max_mm = 75;
  int peakups = 8;
  int grid = 7;                  // grid × grid tilts per peak-up
  double grid_half_deg = 0.75;   // ±, about the grid centre
  double grid_offset_deg = 0.2;  // the centre is up to this far from the true peak (a 2nd pass)
  int crossings_per_edge = 8;
  std::size_t board_edges[2] = {0, 2};  // CSV edge ids of the two scanned edges (⟂ each other)
  int scan_points = 41;
  double scan_length_mm = 8;  // centred where the nominal tool crosses
  double focus_mm = 133;
};

struct SampleData {
  core::ToolFrame truth;
  proto::ProblemFile file;  // every record: tof, then peakup groups 0.., then edge groups 0..
  Eigen::Vector3d normal{0, 0, 1};
  // Per edge group: the flange translation at which the ACTUAL beam axis crosses the edge, had the
  // scan been noise-free (the commanded position; the arm's error included), and the scan's
  // direction; per peak-up group: the commanded flange orientation with R·a_true = −n under the
  // arm's error (the peak). Second derivations for the group-fit tests.
  std::vector<Eigen::Vector3d> true_crossing_mm;
  std::vector<Eigen::Matrix3d> true_peak_rotation;
};

inline proto::Record sample_record(const core::Transform& cmd, double tof_us, double amplitude) {
  proto::Record r;
  r.flange = core::to_staubli(cmd);
  r.tof_us = tof_us;
  r.amplitude = amplitude;
  return r;
}

inline SampleData make_sample_data(const SampleDesign& d) {
  using namespace detail;
  std::mt19937_64 rng(d.seed);
  std::uniform_real_distribution<double> u01(0, 1);
  std::normal_distribution<double> n01;
  Arm arm{rng, d.robot_position_sigma_mm, d.robot_orientation_sigma_rad};

  SampleData out;
  out.truth.tcp_mm =
      Eigen::Vector3d(1.6 * u01(rng) - 0.8, 1.6 * u01(rng) - 0.8, 180 + u01(rng) - 0.5);
  {
    const double tilt = 0.5 * kDeg * std::sqrt(u01(rng)), az = 2 * std::numbers::pi * u01(rng);
    out.truth.axis = Eigen::Vector3d(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az),
                                     std::cos(tilt));
  }
  const core::ToolFrame nominal{{0, 0, 180}, {0, 0, 1}};
  const Eigen::Vector3d n = Eigen::Vector3d(0.012, -0.021, 1).normalized();
  out.normal = n;
  const Eigen::Vector3d centre(650, 40, -250);
  const double plane_d = -n.dot(centre);
  const Eigen::Matrix<double, 3, 2> fb = plane_basis(n);

  proto::ProblemFile& f = out.file;
  f.plane = {n.x(), n.y(), n.z(), plane_d};
  f.sound_speed_mm_per_us = d.sound_speed_mm_per_us;
  f.nominal_tcp_mm = {0, 0, 180};
  f.nominal_axis = {0, 0, 1};
  f.robot_position_sigma_mm = d.robot_position_sigma_mm;
  f.robot_orientation_sigma_urad = d.robot_orientation_sigma_rad * 1e6;
  f.tof_sigma_us = d.tof_sigma_us;

  const auto hit = [&](const core::Transform& pose, double* path) {
    const Eigen::Vector3d o = pose.translation() + pose.linear() * out.truth.tcp_mm;
    const Eigen::Vector3d b = pose.linear() * out.truth.axis;
    const double t = -(n.dot(o) + plane_d) / n.dot(b);
    if (path) *path = t;
    return Eigen::Vector3d(o + t * b);
  };
  const auto tof_of = [&](const core::Transform& actual) {
    double path = 0;
    hit(actual, &path);
    return 2 * path / d.sound_speed_mm_per_us;
  };

  // 1. TOF records (fused_synth.hpp's design).
  for (int i = 0; i < d.tof_records; ++i) {
    const double th = d.tof_tilt_max_deg * kDeg * std::sqrt(u01(rng));
    const double az = 2 * std::numbers::pi * u01(rng), psi = 2 * std::numbers::pi * u01(rng);
    const Eigen::Vector3d beam =
        (-n * std::cos(th) + std::sin(th) * (std::cos(az) * fb.col(0) + std::sin(az) * fb.col(1)))
            .normalized();
    const double dl =
        d.tof_distance_min_mm + (d.tof_distance_max_mm - d.tof_distance_min_mm) * u01(rng);
    const Eigen::Vector3d x =
        centre + fb * Eigen::Vector2d(100 * u01(rng) - 50, 100 * u01(rng) - 50);
    core::Transform cmd = core::Transform::Identity();
    cmd.linear() = orient(out.truth.axis, beam, psi);
    cmd.translation() = x - dl * beam - cmd.linear() * out.truth.tcp_mm;
    const core::Transform act = arm.actual(cmd);
    f.records.push_back(sample_record(cmd, tof_of(act) + d.tof_sigma_us * n01(rng), 1.0));
  }

  // 2. Peak-ups: a grid × grid of tilts about the base axes fb (⟂ n) turning the flange about the
  // NOMINAL TCP, centred within grid_offset of the orientation at which the actual beam is −n.
  for (int k = 0; k < d.peakups; ++k) {
    const double psi = 2 * std::numbers::pi * k / d.peakups;
    const core::Transform err = arm.actual(core::Transform::Identity());
    // The commanded orientation at the peak: err·R·a = −n.
    const Eigen::Matrix3d r_peak = err.linear().transpose() * orient(out.truth.axis, -n, psi);
    out.true_peak_rotation.push_back(r_peak);
    const double off = d.grid_offset_deg * kDeg * std::sqrt(u01(rng)),
                 az = 2 * std::numbers::pi * u01(rng);
    const Eigen::Vector3d w0 = off * (std::cos(az) * fb.col(0) + std::sin(az) * fb.col(1));
    const Eigen::Matrix3d r0 = exp_so3(w0) * r_peak;
    const Eigen::Vector3d x = centre + fb * Eigen::Vector2d(30 * std::cos(psi), 30 * std::sin(psi));
    const Eigen::Vector3d tcp_base = x + d.focus_mm * n;  // the nominal TCP stays here
    for (int i = 0; i < d.grid; ++i)
      for (int j = 0; j < d.grid; ++j) {
        const double h = d.grid_half_deg * kDeg;
        const double u = h * (-1 + 2.0 * i / (d.grid - 1)), v = h * (-1 + 2.0 * j / (d.grid - 1));
        core::Transform cmd = core::Transform::Identity();
        cmd.linear() = exp_so3(u * fb.col(0) + v * fb.col(1)) * r0;
        cmd.translation() = tcp_base - cmd.linear() * nominal.tcp_mm;
        core::Transform act = cmd;
        act.linear() = err.linear() * cmd.linear();
        act.translation() += err.translation();
        const Eigen::Vector3d beam = act.linear() * out.truth.axis;
        const double ang = std::atan2(beam.cross(-n).norm(), beam.dot(-n));
        proto::Record r =
            sample_record(cmd, tof_of(act), 2.3 * lobe(ang) * (1 + d.amplitude_noise * n01(rng)));
        r.kind = proto::RecordKind::peakup;
        r.group = k;
        f.records.push_back(r);
      }
  }

  // 3. Edge scans: two edges at right angles, 60 mm from the centre; crossings spread ±40 mm along
  // each, spun j·45° about the beam, water paths focus ± 5 mm; on the board → off it.
  long long group = 0;
  for (std::size_t e = 0; e < 2; ++e) {
    const Eigen::Vector3d out_n = e == 0 ? fb.col(0) : fb.col(1);
    const Eigen::Vector3d along = n.cross(out_n);
    const Eigen::Vector3d q = centre + 60 * out_n;
    for (int j = 0; j < d.crossings_per_edge; ++j, ++group) {
      const double s_along = -40 + 80.0 * j / std::max(1, d.crossings_per_edge - 1);
      const double psi = j * std::numbers::pi / 4;
      const double path = d.focus_mm + (j % 2 ? 5 : -5);
      core::Transform start = core::Transform::Identity();
      start.linear() = orient(nominal.axis, -n, psi);
      const Eigen::Vector3d y = q + s_along * along - 0.5 * d.scan_length_mm * out_n;
      start.translation() = y + path * n - start.linear() * nominal.tcp_mm;
      const core::Transform err = arm.actual(core::Transform::Identity());
      const auto actual = [&](const core::Transform& cmd) {
        core::Transform act = cmd;
        act.linear() = err.linear() * cmd.linear();
        act.translation() += err.translation();
        return act;
      };
      // A translation along out_n (⟂ n) moves the hit point by the same vector, so the crossing is
      // the distance still to go at the start.
      const double to_go = -out_n.dot(hit(actual(start), nullptr) - q);
      out.true_crossing_mm.push_back(start.translation() + to_go * out_n);
      for (int i = 0; i < d.scan_points; ++i) {
        const double si = d.scan_length_mm * i / (d.scan_points - 1);
        core::Transform cmd = start;
        cmd.translation() += si * out_n;
        const core::Transform act = actual(cmd);
        const double past = out_n.dot(hit(act, nullptr) - q);  // > 0: off the board
        const double frac = 1.0 / (1.0 + std::exp(past / 0.296));
        const double a = 0.03 + 0.97 * frac;
        proto::Record r = sample_record(
            cmd, tof_of(act),
            a * (1 + d.amplitude_noise * n01(rng)) + 0.5 * d.amplitude_noise * n01(rng));
        r.kind = proto::RecordKind::edge;
        r.group = group;
        r.edge = static_cast<long long>(d.board_edges[e]);
        f.records.push_back(r);
      }
    }
  }
  return out;
}

}  // namespace tfcal::synth
