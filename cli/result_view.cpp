#include "result_view.hpp"

#include <cmath>
#include <iomanip>
#include <ostream>
#include <sstream>
#include <string>

namespace tfcal::cli {
namespace {

using nlohmann::json;

const json kNull;

const json& at(const json& j, const char* key) {
  return j.is_object() && j.contains(key) ? j[key] : kNull;
}

const json& el(const json& j, std::size_t i) {
  return j.is_array() && i < j.size() ? j[i] : kNull;
}

std::string num(const json& v, int decimals) {
  if (!v.is_number()) return "-";
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << v.get<double>();
  return o.str();
}

std::string pm(const json& v, const json& sigma, int decimals) {
  if (!v.is_number()) return "-";
  std::string s = num(v, decimals);
  if (sigma.is_number()) s += " +/- " + num(sigma, decimals);
  return s;
}

std::string pair(const json& v, int decimals) {
  if (!v.is_array()) return "-";
  return num(el(v, 0), decimals) + ", " + num(el(v, 1), decimals);
}

std::string count(const json& v) {
  return v.is_number_integer() ? std::to_string(v.get<long long>()) : "-";
}

}  // namespace

bool is_combined_result(const json& r) {
  return r.is_object() && r.contains("estimator");
}

void print_combined_result(const json& r, std::ostream& out) {
  const bool fused_chosen = at(r, "estimator") == "fused";
  // The fused tool and its details; the TOF-only object.
  const json& fused_tool = fused_chosen ? r : at(r, "fused");
  const json& details = fused_chosen ? at(r, "fused") : at(r, "fused");
  const json& tof = fused_chosen ? at(r, "baseline_tof_only") : r;
  const bool have_fused = fused_tool.is_object() && fused_tool.contains("tcp_mm");
  const bool have_tof = tof.is_object() && tof.contains("tcp_mm");

  out << "estimator: " << (fused_chosen ? "fused" : "tof_only")
      << (fused_chosen ? " (TOF-only, the paper's solve, beside it)"
                       : " (the paper's TOF-only solve)")
      << "\n";
  if (r.contains("error")) out << "  error: " << at(r, "error").get<std::string>() << "\n";
  const json& rec = at(details, "records");
  const json& samples = at(details, "samples");
  if (rec.is_object()) {
    out << "records: " << count(at(rec, "tof")) << " tof, " << count(at(rec, "peakup"))
        << " peak-ups (" << count(at(samples, "peakup")) << " samples), " << count(at(rec, "edge"))
        << " edge crossings (" << count(at(samples, "edge")) << " samples)";
    const json& edges = at(details, "edges");
    if (edges.is_array() && !edges.empty()) {
      out << " on board edges";
      for (std::size_t i = 0; i < edges.size(); ++i)
        out << (i ? ", " : " ") << count(at(edges[i], "edge")) << " ("
            << count(at(edges[i], "crossings")) << ")";
    }
    out << "\n";
  }

  const int w = 30;
  const auto row = [&](const std::string& label, const std::string& f, const std::string& t) {
    out << "  " << std::left << std::setw(27) << label << std::setw(w) << (have_fused ? f : "-")
        << (have_tof ? t : "-") << "\n"
        << std::right;
  };
  row("", fused_chosen ? "fused (result)" : "fused",
      fused_chosen ? "TOF-only" : "TOF-only (result)");
  const char* xyz[] = {"x", "y", "z"};
  for (std::size_t i = 0; i < 3; ++i)
    row(std::string("TCP ") + xyz[i] + " [mm]",
        pm(el(at(fused_tool, "tcp_mm"), i), el(at(fused_tool, "tcp_sigma_mm"), i), 4),
        pm(el(at(tof, "tcp_mm"), i), el(at(tof, "tcp_sigma_mm"), i), 4));
  row("TCP axial 1 sigma [mm]", num(at(fused_tool, "tcp_axial_sigma_mm"), 4),
      num(at(tof, "tcp_axial_sigma_mm"), 4));
  row("TCP lateral 1 sigma [mm]", pair(at(fused_tool, "tcp_lateral_sigma_mm"), 4),
      pair(at(tof, "tcp_lateral_sigma_mm"), 4));
  for (std::size_t i = 0; i < 3; ++i)
    row(std::string("axis ") + xyz[i], num(el(at(fused_tool, "axis"), i), 6),
        num(el(at(tof, "axis"), i), 6));
  row("axis 1 sigma [deg]", num(at(fused_tool, "axis_sigma_deg"), 5),
      num(at(tof, "axis_sigma_deg"), 5));
  row("  principal [deg]", pair(at(fused_tool, "axis_sigma_principal_deg"), 5),
      pair(at(tof, "axis_sigma_principal_deg"), 5));
  const json& ft = at(fused_tool, "tool");
  const json& tt = at(tof, "tool");
  const auto triple = [&](const json& t, const char* a, const char* b, const char* c) {
    return num(at(t, a), 4) + ", " + num(at(t, b), 4) + ", " + num(at(t, c), 4);
  };
  row("Staubli x,y,z [mm]", triple(ft, "x_mm", "y_mm", "z_mm"), triple(tt, "x_mm", "y_mm", "z_mm"));
  row("Staubli rx,ry,rz [deg]", triple(ft, "rx_deg", "ry_deg", "rz_deg"),
      triple(tt, "rx_deg", "ry_deg", "rz_deg"));
  const auto yes = [](const json& b) {
    return b.is_boolean() ? (b.get<bool>() ? "yes" : "NO") : "-";
  };
  row("converged", yes(at(details, "converged")), yes(at(tof, "converged")));
  if (!have_tof && r.contains("baseline_error"))
    out << "  TOF-only: " << at(r, "baseline_error").get<std::string>() << "\n";
  if (details.is_object()) {
    out << "fused fit: chi2 " << num(at(details, "chi2"), 1) << " / dof "
        << num(at(details, "dof"), 0) << " (covariance scale "
        << num(at(details, "covariance_scale"), 3) << "), " << count(at(details, "iterations"))
        << " iterations from "
        << (at(details, "start").is_string() ? at(details, "start").get<std::string>() : "-")
        << "; RMS tof " << num(at(details, "rms_tof_mm"), 4) << " mm, peak-up "
        << num(at(details, "rms_peakup_deg"), 5) << " deg, edge "
        << num(at(details, "rms_edge_mm"), 4) << " mm\n";
    const json& rej = at(details, "rejected");
    if (!rej.is_array() || rej.empty()) {
      out << "rejected groups: none\n";
    } else {
      out << "rejected groups: " << rej.size() << "\n";
      for (const auto& s : rej)
        out << "  " << (s.is_string() ? s.get<std::string>() : s.dump()) << "\n";
    }
  }
  out << "(spin about the axis unobservable: minimal rotation from the nominal)\n";
}

}  // namespace tfcal::cli
