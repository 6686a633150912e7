#include "tfcal/proto/solve_json.hpp"

namespace tfcal::proto {
namespace {

using nlohmann::json;

json run_json(const SlsqpRunSummary& r) {
  return {{"start", r.start},
          {"converged", r.converged},
          {"nlopt_code", r.nlopt_code},
          {"evaluations", r.evaluations},
          {"cost_mm2", r.cost_mm2},
          {"tcp_mm", r.tcp_mm},
          {"axis", r.axis},
          {"tcp_difference_mm", r.tcp_difference_mm},
          {"axis_difference_deg", r.axis_difference_deg},
          {"agrees", r.agrees}};
}

json tool_json(const StaubliPose& t) {
  return {{"x_mm", t.x_mm},     {"y_mm", t.y_mm},     {"z_mm", t.z_mm},
          {"rx_deg", t.rx_deg}, {"ry_deg", t.ry_deg}, {"rz_deg", t.rz_deg}};
}

}  // namespace

nlohmann::json to_json(const SolveSummary& s) {
  json j;
  j["tcp_mm"] = s.tcp_mm;
  j["axis"] = s.axis;
  j["tcp_sigma_mm"] = s.tcp_sigma_mm;
  j["axis_sigma_deg"] = s.axis_sigma_deg;
  j["axis_sigma_principal_deg"] = s.axis_sigma_principal_deg;
  j["axis_principal_directions"] = s.axis_principal_directions;
  j["linearisation_ratio"] = s.linearisation_ratio;
  j["linearisation_trusted"] = s.linearisation_trusted;
  j["rms_residual_mm"] = s.rms_residual_mm;
  j["max_abs_residual_mm"] = s.max_abs_residual_mm;
  j["residual_sigma_mm"] = s.residual_sigma_mm;
  j["points_used"] = s.points_used;
  j["rejected"] = s.rejected;
  j["converged"] = s.converged;
  j["tool"] = tool_json(s.tool);
  j["flange_T_tool"] = s.flange_T_tool;
  j["spin"] = "unobservable; minimal rotation from the nominal axis";
  j["sound_speed_mm_per_us"] = s.sound_speed_mm_per_us;
  j["tof_offset_us"] = s.tof_offset_us;
  j["tof_offset_given"] = s.tof_offset_given;
  j["initial_cost_mm2"] = s.initial_cost_mm2;
  j["final_cost_mm2"] = s.final_cost_mm2;
  j["reduced_hessian_min_eig"] = s.reduced_hessian_min_eig;
  j["reduced_hessian_positive"] = s.reduced_hessian_positive;
  j["condition_number"] = s.condition_number;
  j["exact"] = {{"lagrange_multiplier", s.exact_lagrange_multiplier},
                {"hard_case", s.exact_hard_case},
                {"secular_iterations", s.exact_secular_iterations}};
  if (s.slsqp_ran) {
    json sl = run_json(s.slsqp);
    sl["start_nominal"] = run_json(s.slsqp_nominal);
    sl["restart"] = s.slsqp_restart.ran ? run_json(s.slsqp_restart) : json(nullptr);
    j["slsqp"] = sl;
  }
  j["observability"] = {{"tilt_rms_deg", s.tilt_rms_deg},
                        {"tilt_max_deg", s.tilt_max_deg},
                        {"distance_min_mm", s.distance_min_mm},
                        {"distance_max_mm", s.distance_max_mm},
                        {"distance_std_mm", s.distance_std_mm}};
  return j;
}

nlohmann::json to_json(const FusedSummary& s) {
  json j;
  j["tool"] = tool_json(s.tool);
  j["tcp_mm"] = s.tcp_mm;
  j["axis"] = s.axis;
  j["flange_T_tool"] = s.flange_T_tool;
  j["spin"] = "unobservable; minimal rotation from the nominal axis";
  j["tcp_sigma_mm"] = s.tcp_sigma_mm;
  j["tcp_axial_sigma_mm"] = s.tcp_axial_sigma_mm;
  j["tcp_lateral_sigma_mm"] = s.tcp_lateral_sigma_mm;
  j["tcp_lateral_directions"] = s.tcp_lateral_directions;
  j["axis_sigma_deg"] = s.axis_sigma_deg;
  j["axis_sigma_principal_deg"] = s.axis_sigma_principal_deg;
  j["axis_principal_directions"] = s.axis_principal_directions;
  json f;
  f["records"] = {{"tof", s.tof_records}, {"peakup", s.peakup_records}, {"edge", s.edge_records}};
  f["samples"] = {{"peakup", s.peakup_samples}, {"edge", s.edge_samples}};
  f["edges"] = json::array();
  for (const auto& e : s.edges)
    f["edges"].push_back({{"edge", e.edge},
                          {"crossings", e.crossings},
                          {"sigma_rotation_deg", e.sigma_rotation_deg},
                          {"sigma_offset_mm", e.sigma_offset_mm}});
  f["chi2"] = s.chi2;
  f["dof"] = s.dof;
  f["covariance_scale"] = s.covariance_scale;
  f["rms_tof_mm"] = s.rms_tof_mm;
  f["rms_peakup_deg"] = s.rms_peakup_deg;
  f["rms_edge_mm"] = s.rms_edge_mm;
  f["condition_number"] = s.condition_number;
  f["iterations"] = s.iterations;
  f["converged"] = s.converged;
  f["start"] = s.start;
  f["peakup_fits"] = json::array();
  for (const auto& p : s.peakup_fits)
    f["peakup_fits"].push_back({{"group", p.group},
                                {"samples", p.samples},
                                {"peak_amplitude", p.peak_amplitude},
                                {"sigma_deg", p.sigma_deg},
                                {"log_residual_sigma", p.log_residual_sigma}});
  f["edge_fits"] = json::array();
  for (const auto& e : s.edge_fits)
    f["edge_fits"].push_back({{"group", e.group},
                              {"edge", e.edge},
                              {"samples", e.samples},
                              {"width_mm", e.width_mm},
                              {"crossing_sigma_mm", e.crossing_sigma_mm}});
  f["rejected"] = s.rejected;
  f["noise"] = {{"robot_position_sigma_mm", s.robot_position_sigma_mm},
                {"robot_orientation_sigma_urad", s.robot_orientation_sigma_urad},
                {"tof_sigma_us", s.tof_sigma_us}};
  j["fused"] = std::move(f);
  j["sound_speed_mm_per_us"] = s.sound_speed_mm_per_us;
  j["tof_offset_us"] = s.tof_offset_us;
  return j;
}

nlohmann::json combined_result_json(Estimator estimator, const FusedSummary* fused,
                                    const SolveSummary* baseline, std::string_view baseline_error) {
  const std::string name(to_string(estimator));
  if (estimator == Estimator::fused) {
    if (!fused) return {{"estimator", name}, {"error", "no fused solution"}};
    json j = to_json(*fused);
    j["estimator"] = name;
    if (baseline) {
      json b = to_json(*baseline);
      if (fused->baseline_split) {
        b["tcp_axial_sigma_mm"] = fused->baseline_tcp_axial_sigma_mm;
        b["tcp_lateral_sigma_mm"] = fused->baseline_tcp_lateral_sigma_mm;
      }
      j["baseline_tof_only"] = std::move(b);
    } else {
      j["baseline_tof_only"] = nullptr;
      if (!baseline_error.empty()) j["baseline_error"] = std::string(baseline_error);
    }
    return j;
  }
  if (!baseline) {
    json j = {{"estimator", name}, {"error", "no TOF-only solution"}};
    if (!baseline_error.empty()) j["error"] = std::string(baseline_error);
    return j;
  }
  json j = to_json(*baseline);
  j["estimator"] = name;
  if (fused) {
    json f = to_json(*fused);
    json details = f["fused"];
    f.erase("fused");
    f.erase("sound_speed_mm_per_us");
    f.erase("tof_offset_us");
    for (auto it = details.begin(); it != details.end(); ++it) f[it.key()] = it.value();
    if (fused->baseline_split) {
      j["tcp_axial_sigma_mm"] = fused->baseline_tcp_axial_sigma_mm;
      j["tcp_lateral_sigma_mm"] = fused->baseline_tcp_lateral_sigma_mm;
    }
    j["fused"] = std::move(f);
  }
  return j;
}

}  // namespace tfcal::proto
