#include "tfcal/core/problem.hpp"

#include <algorithm>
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
      out.rejected.push_back(name + fit.error().message() + " (" + std::to_string(g.poses.size()) +
                             " samples)");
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
      out.rejected.push_back(name + fit.error().message() + " (" + std::to_string(g.poses.size()) +
                             " samples)");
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

}  // namespace tfcal::core
