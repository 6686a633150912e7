#include "tfcal/core/problem.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include "tfcal/core/errors.hpp"
#include "tfcal/core/records.hpp"

namespace tfcal::core {

CalibrationProblem to_calibration_problem(const proto::ProblemFile& f) {
  CalibrationProblem pb;
  for (const auto& r : f.records)
    if (r.kind == proto::RecordKind::tof) pb.records.push_back(to_tof_record(r));
  pb.plane.normal = Eigen::Vector3d(f.plane[0], f.plane[1], f.plane[2]);
  pb.plane.d = f.plane[3];
  pb.sound_speed_mm_per_us = f.sound_speed_mm_per_us;
  pb.tof_offset_us = f.tof_offset_us;
  pb.nominal.tcp_mm =
      Eigen::Vector3d(f.nominal_tcp_mm[0], f.nominal_tcp_mm[1], f.nominal_tcp_mm[2]);
  pb.nominal.axis = Eigen::Vector3d(f.nominal_axis[0], f.nominal_axis[1], f.nominal_axis[2]);
  return pb;
}

bool has_fused_records(const proto::ProblemFile& file) {
  return std::any_of(file.records.begin(), file.records.end(),
                     [](const proto::Record& r) { return r.kind != proto::RecordKind::tof; });
}

std::expected<FusedConversion, std::error_code> to_fused_problem(const proto::ProblemFile& f) {
  const CalibrationProblem tof = to_calibration_problem(f);
  FusedConversion out;
  FusedProblem& pb = out.problem;
  pb.tof = tof.records;
  pb.plane = tof.plane;
  pb.sound_speed_mm_per_us = tof.sound_speed_mm_per_us;
  pb.tof_offset_us = tof.tof_offset_us;
  pb.nominal = tof.nominal;
  if (f.robot_position_sigma_mm) pb.noise.robot_position_sigma_mm = *f.robot_position_sigma_mm;
  if (f.robot_orientation_sigma_urad)
    pb.noise.robot_orientation_sigma_rad = *f.robot_orientation_sigma_urad * 1e-6;
  if (f.tof_sigma_us) pb.noise.tof_sigma_us = *f.tof_sigma_us;
  pb.estimate_plane_offset = false;
  if (!has_fused_records(f)) return out;
  if (!(pb.plane.normal.norm() > 0)) return std::unexpected(make_error_code(errc::bad_argument));

  // The samples of each group, in file order.
  struct Group {
    std::vector<Transform> poses;
    std::vector<double> amplitude;
    std::set<long long> edges;
  };
  std::map<long long, Group> peak_groups, edge_groups;
  for (const auto& r : f.records) {
    if (r.kind == proto::RecordKind::tof) continue;
    // A record parsed from text always has a group; one built in code may not.
    Group& g =
        (r.kind == proto::RecordKind::peakup ? peak_groups : edge_groups)[r.group.value_or(-1)];
    g.poses.push_back(record_pose(r));
    g.amplitude.push_back(r.amplitude);
    if (r.kind == proto::RecordKind::edge) g.edges.insert(r.edge.value_or(-1));
  }
  for (const auto& [id, g] : peak_groups) {
    const std::string name = "peakup group " + std::to_string(id) + ": ";
    auto fit = fit_peakup_group(g.poses, g.amplitude, pb.plane.normal);
    if (!fit) {
      const std::string why = fit.error() == make_error_code(errc::degenerate_geometry)
                                  ? "no peak bracketed by the grid (the fitted curvature is not "
                                    "negative definite)"
                                  : fit.error().message();
      out.rejected.push_back(name + why + " (" + std::to_string(g.poses.size()) + " samples)");
      continue;
    }
    fit->group = id;
    out.peakups.push_back(*fit);
    pb.peakups.push_back(fit->record);
  }
  std::vector<EdgeGroupFit> fitted;
  for (const auto& [id, g] : edge_groups) {
    const std::string name = "edge group " + std::to_string(id) + ": ";
    if (g.edges.size() != 1 || *g.edges.begin() < 0) {
      std::string list;
      for (long long e : g.edges) list += (list.empty() ? "" : ", ") + std::to_string(e);
      out.rejected.push_back(name + "the samples name more than one board edge (" + list + ")");
      continue;
    }
    auto fit = fit_edge_group(g.poses, g.amplitude, static_cast<std::size_t>(*g.edges.begin()));
    if (!fit) {
      const std::string why = fit.error() == make_error_code(errc::degenerate_geometry)
                                  ? "no step resolved in the scan (the crossing is not bracketed "
                                    "by the samples, or the amplitude does not fall)"
                                  : fit.error().message();
      out.rejected.push_back(name + why + " (" + std::to_string(g.poses.size()) + " samples)");
      continue;
    }
    fit->group = id;
    fitted.push_back(*fit);
  }
  std::map<std::size_t, std::size_t> crossings;
  for (const auto& e : fitted) ++crossings[e.edge];
  for (const auto& [board_edge, count] : crossings)
    if (count >= 2) out.edge_ids.push_back(board_edge);
  for (auto& e : fitted) {
    const auto it = std::find(out.edge_ids.begin(), out.edge_ids.end(), e.edge);
    if (it == out.edge_ids.end()) {
      out.rejected.push_back("edge group " + std::to_string(e.group) +
                             ": the only fitted crossing of board edge " + std::to_string(e.edge) +
                             " (an edge line needs at least 2)");
      continue;
    }
    e.record.edge = static_cast<std::size_t>(it - out.edge_ids.begin());
    out.edges.push_back(e);
    pb.edges.push_back(e.record);
  }
  return out;
}

namespace {

std::array<double, 3> arr(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

}  // namespace

proto::FusedSummary summarize_fused(const FusedConversion& c, const FusedResult& r,
                                    const CalibrationResult* baseline) {
  proto::FusedSummary s;
  s.tool = r.tool_staubli;
  s.tcp_mm = arr(r.state.tool.tcp_mm);
  s.axis = arr(r.state.tool.axis);
  for (int i = 0; i < 4; ++i)
    for (int k = 0; k < 4; ++k)
      s.flange_T_tool[static_cast<std::size_t>(i)][static_cast<std::size_t>(k)] =
          r.flange_T_tool.matrix()(i, k);
  const ToolSigma& g = r.sigma;
  s.tcp_sigma_mm = arr(g.tcp_sigma_mm);
  s.tcp_axial_sigma_mm = g.tcp_axial_sigma_mm;
  s.tcp_lateral_sigma_mm = {g.tcp_lateral_sigma_mm(0), g.tcp_lateral_sigma_mm(1)};
  s.tcp_lateral_directions = {arr(g.tcp_lateral_directions.col(0)),
                              arr(g.tcp_lateral_directions.col(1))};
  s.axis_sigma_deg = g.axis_sigma_deg;
  // ToolSigma lists the largest first; the TOF JSON's key of the same name the smallest first.
  s.axis_sigma_principal_deg = {g.axis_principal_sigma_deg(1), g.axis_principal_sigma_deg(0)};
  s.axis_principal_directions = {arr(g.axis_principal_directions.col(1)),
                                 arr(g.axis_principal_directions.col(0))};
  const FusedProblem& pb = c.problem;
  s.tof_records = pb.tof.size();
  s.peakup_records = pb.peakups.size();
  s.edge_records = pb.edges.size();
  for (const auto& p : c.peakups) {
    s.peakup_samples += p.samples;
    s.peakup_fits.push_back({p.group, p.samples, p.fit.peak_amplitude,
                             std::sqrt(std::max(0.0, p.fit.covariance_rad2.trace())) * kRadToDeg,
                             p.fit.log_residual_sigma});
  }
  for (const auto& e : c.edges) {
    s.edge_samples += e.samples;
    s.edge_fits.push_back({e.group, e.edge, e.samples, e.fit.width_mm, e.fit.crossing_sigma_mm});
  }
  for (std::size_t k = 0; k < c.edge_ids.size(); ++k) {
    proto::EdgeLineSummary line;
    line.edge = c.edge_ids[k];
    line.crossings = static_cast<std::size_t>(std::count_if(
        pb.edges.begin(), pb.edges.end(), [&](const EdgeRecord& e) { return e.edge == k; }));
    if (k < r.edge_sigma.size()) {
      line.sigma_rotation_deg = r.edge_sigma[k](0) * kRadToDeg;
      line.sigma_offset_mm = r.edge_sigma[k](1);
    }
    s.edges.push_back(line);
  }
  s.chi2 = r.chi2;
  s.dof = r.dof;
  s.covariance_scale = r.covariance_scale;
  s.rms_tof_mm = r.rms_tof_mm;
  s.rms_peakup_deg = r.rms_peakup_deg;
  s.rms_edge_mm = r.rms_edge_mm;
  s.condition_number = r.condition_number;
  s.iterations = r.iterations;
  s.converged = r.converged;
  s.start = r.start;
  s.rejected = c.rejected;
  s.robot_position_sigma_mm = pb.noise.robot_position_sigma_mm;
  s.robot_orientation_sigma_urad = pb.noise.robot_orientation_sigma_rad * 1e6;
  s.tof_sigma_us = pb.noise.tof_sigma_us;
  s.sound_speed_mm_per_us = pb.sound_speed_mm_per_us;
  s.tof_offset_us = pb.tof_offset_us;
  if (baseline) {
    const ToolSigma b = tool_sigma(baseline->uncertainty.covariance, baseline->tool);
    s.baseline_split = true;
    s.baseline_tcp_axial_sigma_mm = b.tcp_axial_sigma_mm;
    s.baseline_tcp_lateral_sigma_mm = {b.tcp_lateral_sigma_mm(0), b.tcp_lateral_sigma_mm(1)};
  }
  return s;
}

proto::Estimator file_estimator(const proto::ProblemFile& file) {
  if (file.estimator) return *file.estimator;
  return has_fused_records(file) ? proto::Estimator::fused : proto::Estimator::tof_only;
}

FileSolution solve_problem_file(const proto::ProblemFile& file,
                                std::optional<proto::Estimator> estimator,
                                const SolveOptions& tof_options,
                                const FusedOptions& fused_options) {
  FileSolution s;
  s.estimator = estimator.value_or(file_estimator(file));
  s.tof_problem = to_calibration_problem(file);
  s.baseline = solve_calibration(s.tof_problem, tof_options);
  s.fused_attempted = s.estimator == proto::Estimator::fused || has_fused_records(file);
  s.conversion = std::unexpected(make_error_code(errc::bad_argument));
  s.fused = std::unexpected(make_error_code(errc::bad_argument));
  if (!s.fused_attempted) return s;
  s.conversion = to_fused_problem(file);
  if (s.conversion) s.fused = solve_fused(s.conversion->problem, fused_options);
  return s;
}

std::string baseline_error_text(const FileSolution& s) {
  if (s.baseline) return {};
  std::string t = "TOF-only baseline: " + s.baseline.error().message();
  if (s.baseline.error() == errc::too_few_points)
    t += " (" + std::to_string(s.tof_problem.records.size()) + " tof records, at least 6 needed)";
  return t;
}

std::string fused_error_text(const FileSolution& s) {
  if (!s.fused_attempted) return {};
  if (!s.conversion) return "fused: the records do not convert: " + s.conversion.error().message();
  if (!s.fused) {
    std::string t = "fused: " + s.fused.error().message();
    if (s.fused.error() == errc::degenerate_geometry) {
      // Name what the records hold: the usual cause is an edge line with too few good crossings.
      const auto& c = *s.conversion;
      t = "fused: the records do not determine the tool and the edge lines (" +
          std::to_string(c.problem.tof.size()) + " TOF, " +
          std::to_string(c.problem.peakups.size()) +
          " peak-up records; fitted crossings per "
          "board edge:";
      for (std::size_t k = 0; k < c.edge_ids.size(); ++k) {
        std::size_t n = 0;
        for (const auto& e : c.problem.edges) n += e.edge == k;
        t += (k ? ", " : " ") + std::string("edge ") + std::to_string(c.edge_ids[k]) + " " +
             std::to_string(n);
      }
      if (c.edge_ids.empty()) t += " none";
      t += "; each edge line needs ≥ 2 crossings at different spins)";
    }
    if (!s.conversion->rejected.empty())
      t += "; rejected: " + std::to_string(s.conversion->rejected.size()) + " groups";
    return t;
  }
  return {};
}

nlohmann::json result_json(const FileSolution& s, bool tof_offset_given) {
  std::optional<proto::SolveSummary> base;
  if (s.baseline) base = summarize(s.tof_problem, *s.baseline, tof_offset_given);
  std::optional<proto::FusedSummary> fused;
  if (s.fused)
    fused = summarize_fused(*s.conversion, *s.fused, s.baseline ? &*s.baseline : nullptr);
  nlohmann::json j = proto::combined_result_json(s.estimator, fused ? &*fused : nullptr,
                                                 base ? &*base : nullptr, baseline_error_text(s));
  if (s.estimator == proto::Estimator::fused && !fused) j["error"] = fused_error_text(s);
  return j;
}

}  // namespace tfcal::core
