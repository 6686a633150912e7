#include "commands.hpp"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>

#include <fstream>
#include "args.hpp"
#include "client.hpp"
#include "result_view.hpp"
#include "tfcal/core/calibration.hpp"
#include "tfcal/core/errors.hpp"
#include "tfcal/core/plane.hpp"
#include "tfcal/core/problem.hpp"
#include "tfcal/core/records.hpp"
#include "tfcal/core/signal/tof.hpp"
#include "tfcal/core/sound_speed.hpp"
#include "tfcal/proto/record.hpp"
#include "tfcal/proto/solve_json.hpp"
#include "tfcal/proto/version.hpp"
#include "tfcal/sim/synthetic.hpp"

namespace tfcal::cli {
namespace {

using nlohmann::json;

json vec_json(const Eigen::Vector3d& v) {
  return json::array({v.x(), v.y(), v.z()});
}

struct BadInput {
  std::string message;
};

template <std::size_t N>
Eigen::Matrix<double, static_cast<int>(N), 1> parse_vector(const std::string& text,
                                                           const std::string& option) {
  auto v = parse_list(text, N);
  if (!v) throw BadInput{option + ": " + v.error()};
  Eigen::Matrix<double, static_cast<int>(N), 1> out;
  for (std::size_t i = 0; i < N; ++i) out(static_cast<Eigen::Index>(i)) = (*v)[i];
  return out;
}

struct SolveArgs {
  std::string problem;  ///< a calibration-problem file (docs/problem-format.md) instead of the rest
  std::string records;
  std::string plane;
  std::optional<double> sound_speed;
  std::optional<double> water_temp;
  std::optional<double> tof_offset;
  std::string nominal_tcp = "0,0,0";
  std::string nominal_axis = "0,0,1";
  bool json = false;
  bool no_slsqp = false;
  std::string estimator;  ///< "fused" | "tof_only" | "" (the file's, else by the record kinds)
  std::optional<double> robot_position_sigma_mm;       ///< fused noise model, CSV input only
  std::optional<double> robot_orientation_sigma_urad;  ///< fused noise model, CSV input only
  std::optional<double> tof_sigma_us;                  ///< fused noise model, CSV input only
};

struct SynthArgs {
  std::string out;
  std::string truth;
  std::size_t count = 100;
  std::uint64_t seed = 1;
  std::string true_tcp = "0.8,-1.3,182.4";
  std::string true_axis = "0.006,-0.009,1";
  std::string plane = "0,0,1,600";
  std::string hit_centre = "800,0";
  double hit_half_width = 50;
  std::string distance_range = "40,80";
  double tilt_max_deg = 2.0;
  double water_temp = 20.0;
  double tof_offset = 0;
  std::string robot_noise = "0.011,25";
  double tof_noise_ns = 0.3;
};

struct TofArgs {
  std::string waveform;
  std::string method;
  std::string gate;
  std::string reference;
  std::optional<double> margin_db;
  bool json = false;
};

struct PlaneArgs {
  std::string points;
  std::string compare;
  bool json = false;
};

// The records CSV and the options as a problem file, so that CSV input and --problem go through
// the same conversions (core/problem.hpp): the same doubles as the options give.
proto::ProblemFile file_from_options(const SolveArgs& a) {
  if (a.records.empty() || a.plane.empty())
    throw BadInput{"--records and --plane are required (or --problem FILE)"};
  proto::ProblemFile f;
  const auto plane = parse_vector<4>(a.plane, "--plane");
  if (plane.head<3>().norm() < 1e-9) throw BadInput{"--plane: the normal (NX,NY,NZ) is zero"};
  f.plane = {plane(0), plane(1), plane(2), plane(3)};
  if (a.sound_speed && a.water_temp)
    throw BadInput{"give either --sound-speed or --water-temp, not both"};
  if (a.sound_speed) {
    if (!(*a.sound_speed > 0.5 && *a.sound_speed < 10.0))
      throw BadInput{"--sound-speed: " + std::to_string(*a.sound_speed) +
                     " mm/us is outside 0.5..10 mm/us (water is about 1.48)"};
    f.sound_speed_mm_per_us = *a.sound_speed;
  } else if (a.water_temp) {
    if (!(*a.water_temp >= core::kMarczakMinTempC && *a.water_temp <= core::kMarczakMaxTempC))
      throw BadInput{"--water-temp: " + std::to_string(*a.water_temp) +
                     " C is outside the Marczak formula's range 0..95 C"};
    f.sound_speed_mm_per_us = core::water_sound_speed_marczak(*a.water_temp);
  } else {
    throw BadInput{"one of --sound-speed MM_PER_US or --water-temp C is required"};
  }
  f.tof_offset_us = a.tof_offset.value_or(0.0);
  const auto tcp = parse_vector<3>(a.nominal_tcp, "--nominal-tcp");
  const auto axis = parse_vector<3>(a.nominal_axis, "--nominal-axis");
  if (axis.norm() < 1e-9) throw BadInput{"--nominal-axis: the axis is zero"};
  f.nominal_tcp_mm = {tcp(0), tcp(1), tcp(2)};
  f.nominal_axis = {axis(0), axis(1), axis(2)};
  const auto sigma = [](const std::optional<double>& v, const char* option) {
    if (v && !(*v >= 0)) throw BadInput{std::string(option) + ": a sigma must be >= 0"};
    return v;
  };
  f.robot_position_sigma_mm = sigma(a.robot_position_sigma_mm, "--robot-position-sigma-mm");
  f.robot_orientation_sigma_urad =
      sigma(a.robot_orientation_sigma_urad, "--robot-orientation-sigma-urad");
  f.tof_sigma_us = sigma(a.tof_sigma_us, "--tof-sigma-us");

  auto text = read_file(a.records);
  if (!text) throw BadInput{text.error()};
  auto recs = proto::parse_records_csv(*text);
  if (!recs) throw BadInput{a.records + ": " + recs.error().to_string()};
  f.records = std::move(*recs);
  return f;
}

// A calibration-problem file (docs/problem-format.md), e.g. exported from a tfcald run.
proto::ProblemFile file_from_problem(const SolveArgs& a) {
  if (a.sound_speed || a.water_temp || a.tof_offset || a.nominal_tcp != "0,0,0" ||
      a.nominal_axis != "0,0,1")
    throw BadInput{
        "--problem: the file carries the sound speed, TOF offset and nominal tool; "
        "do not give --sound-speed, --water-temp, --tof-offset or --nominal-* too"};
  if (a.robot_position_sigma_mm || a.robot_orientation_sigma_urad || a.tof_sigma_us)
    throw BadInput{
        "--problem: the file carries the noise model (robot_position_sigma_mm, "
        "robot_orientation_sigma_urad, tof_sigma_us keys); do not give the --*-sigma-* options "
        "too"};
  if (!a.records.empty() || !a.plane.empty())
    throw BadInput{"--problem replaces --records and --plane: give one or the other"};
  const std::string& path = a.problem;
  auto text = read_file(path);
  if (!text) throw BadInput{text.error()};
  auto file = proto::parse_problem(*text);
  if (!file) throw BadInput{path + ": " + file.error().to_string()};
  return *file;
}

void tof_offset_note(const SolveArgs& a, bool tof_offset_given, std::ostream& err) {
  if (!tof_offset_given && !a.json)
    err << "tfcal solve: note: no --tof-offset given, so t0 = 0 us is assumed; a real TOF offset "
           "t0 moves the TCP by c*t0/2 along the beam (z) and cannot be told apart from it\n";
}

// Records with peak-up or edge samples (or --estimator fused): the fused solve and the TOF-only
// baseline of the tof records, side by side (core::solve_problem_file: the daemon's path too).
int cmd_solve_fused(const SolveArgs& a, const proto::ProblemFile& file,
                    std::optional<proto::Estimator> estimator, std::ostream& out,
                    std::ostream& err) {
  const std::string& source = a.problem.empty() ? a.records : a.problem;
  core::SolveOptions opts;
  opts.run_slsqp = !a.no_slsqp;
  const core::FileSolution sol = core::solve_problem_file(file, estimator, opts);
  const bool fused_chosen = sol.estimator == proto::Estimator::fused;
  if (fused_chosen && !sol.fused) throw BadInput{source + ": " + core::fused_error_text(sol)};
  if (!fused_chosen && !sol.baseline)
    throw BadInput{source + ": " + core::baseline_error_text(sol)};
  const bool tof_offset_given = a.tof_offset.has_value() || !a.problem.empty();
  const json j = core::result_json(sol, tof_offset_given);
  if (a.json) {
    out << j.dump() << '\n';
  } else {
    print_combined_result(j, out);
  }
  tof_offset_note(a, tof_offset_given, err);
  if (fused_chosen && !sol.fused->converged) {
    err << "tfcal solve: " << source << ": the fused solve did not converge in "
        << sol.fused->iterations << " iterations\n";
    return kExitCheckFailed;
  }
  if (!fused_chosen && !sol.baseline->converged) {
    err << "tfcal solve: " << source << ": the TOF-only solution failed its checks (see "
        << "slsqp and reduced_hessian_positive in --json)\n";
    return kExitCheckFailed;
  }
  return kExitOk;
}

int cmd_solve(const SolveArgs& a, std::ostream& out, std::ostream& err) {
  std::optional<proto::Estimator> estimator;
  if (!a.estimator.empty()) {
    estimator = proto::parse_estimator(a.estimator);
    if (!estimator)
      throw BadInput{"--estimator: unknown '" + a.estimator + "' (fused or tof_only)"};
  }
  const proto::ProblemFile file = a.problem.empty() ? file_from_options(a) : file_from_problem(a);
  if (estimator.value_or(core::file_estimator(file)) == proto::Estimator::fused ||
      core::has_fused_records(file))
    return cmd_solve_fused(a, file, estimator, out, err);

  // TOF records only, TOF-only estimator: the paper's solve, output as it always was.
  const core::CalibrationProblem pb = core::to_calibration_problem(file);
  const std::string& source = a.problem.empty() ? a.records : a.problem;
  core::SolveOptions opts;
  opts.run_slsqp = !a.no_slsqp;
  auto res = core::solve_calibration(pb, opts);
  if (!res) {
    std::string detail = res.error().message();
    if (res.error() == core::errc::too_few_points)
      detail += ": " + std::to_string(pb.records.size()) + " records, at least 6 needed";
    throw BadInput{source + ": " + detail};
  }
  const core::CalibrationResult& r = *res;
  const auto& u = r.uncertainty;
  // A problem file carries its TOF offset: it counts as given.
  const bool tof_offset_given = a.tof_offset.has_value() || !a.problem.empty();
  const proto::SolveSummary summary = core::summarize(pb, r, tof_offset_given);
  if (a.json) {
    out << proto::to_json(summary).dump() << '\n';
  } else {
    out << std::fixed;
    out << "tool frame in the flange frame (" << r.points_used << " records, "
        << (r.converged ? "converged" : "NOT converged") << ")\n";
    out << std::setprecision(4);
    out << "  TCP      x " << std::setw(10) << r.tool.tcp_mm.x() << "  y " << std::setw(10)
        << r.tool.tcp_mm.y() << "  z " << std::setw(10) << r.tool.tcp_mm.z() << "  mm\n";
    out << "  1 sigma  x " << std::setw(10) << u.tcp_sigma_mm.x() << "  y " << std::setw(10)
        << u.tcp_sigma_mm.y() << "  z " << std::setw(10) << u.tcp_sigma_mm.z() << "  mm\n";
    out << std::setprecision(6);
    out << "  axis     " << r.tool.axis.x() << ' ' << r.tool.axis.y() << ' ' << r.tool.axis.z()
        << '\n';
    const auto& dir = u.axis_principal_directions;
    out << std::setprecision(4) << "  axis 1 sigma " << u.axis_sigma_principal_deg(0)
        << " deg along (" << dir(0, 0) << ", " << dir(1, 0) << ", " << dir(2, 0) << "), "
        << u.axis_sigma_principal_deg(1) << " deg along (" << dir(0, 1) << ", " << dir(1, 1) << ", "
        << dir(2, 1) << "); total " << u.axis_sigma_deg << " deg\n";
    if (!u.linearisation_trusted)
      out << std::setprecision(3) << "  linearisation NOT to be trusted (ratio "
          << u.linearisation_ratio << " > " << core::kLinearisationRatioLimit
          << "): the sigmas above are rough; see docs/method.md\n";
    const auto& s = r.tool_staubli;
    out << std::setprecision(4) << "  Staubli  x,y,z " << s.x_mm << ", " << s.y_mm << ", " << s.z_mm
        << " mm  rx,ry,rz " << s.rx_deg << ", " << s.ry_deg << ", " << s.rz_deg
        << " deg  (spin about the axis unobservable: minimal rotation from nominal)\n";
    out << std::setprecision(5) << "  residual RMS " << r.rms_residual_mm * 1000 << " um, max "
        << r.max_abs_residual_mm * 1000 << " um\n";
    out << std::setprecision(3) << "  tilts RMS " << r.observability.tilt_rms_deg << " deg, max "
        << r.observability.tilt_max_deg << " deg; distances " << r.observability.distance_min_mm
        << ".." << r.observability.distance_max_mm << " mm\n";
    const auto slsqp_line = [&](const core::SlsqpRun& run) {
      out << std::scientific << std::setprecision(2) << "  SLSQP (start " << run.report.start
          << ", " << run.report.evaluations << " evaluations) vs exact: dTCP "
          << run.tcp_difference_mm << " mm, daxis " << run.axis_difference_deg << " deg"
          << (run.agrees ? "" : "  DISAGREES") << '\n';
    };
    if (r.slsqp_nominal.ran) slsqp_line(r.slsqp_nominal);
    if (r.slsqp_restart.ran) slsqp_line(r.slsqp_restart);
    out << std::scientific << std::setprecision(3) << "  reduced Hessian min eigenvalue "
        << r.reduced_hessian_min_eig << '\n';
  }
  tof_offset_note(a, tof_offset_given, err);
  if (!r.converged) {
    std::string why;
    if (opts.run_slsqp && !r.slsqp_agrees) why = "SLSQP disagrees with the exact solution";
    if (!r.reduced_hessian_positive)
      why += std::string(why.empty() ? "" : "; ") +
             "the reduced Hessian is not positive definite (the minimum is not isolated: the "
             "records do not determine the tool; add tilt and distance diversity)";
    err << "tfcal solve: " << source << ": the solution failed its checks: " << why << '\n';
    return kExitCheckFailed;
  }
  return kExitOk;
}

int cmd_synth(const SynthArgs& a, std::ostream& out) {
  sim::SyntheticDesign d;
  if (a.count < 1 || a.count > 1000000) throw BadInput{"--count: must be 1..1000000"};
  d.count = a.count;
  d.seed = a.seed;
  d.true_tool.tcp_mm = parse_vector<3>(a.true_tcp, "--true-tcp");
  const Eigen::Vector3d axis = parse_vector<3>(a.true_axis, "--true-axis");
  if (axis.norm() < 1e-9) throw BadInput{"--true-axis: the axis is zero"};
  d.true_tool.axis = axis.normalized();
  const auto pl = parse_vector<4>(a.plane, "--plane");
  if (pl.head<3>().norm() < 1e-9) throw BadInput{"--plane: the normal is zero"};
  d.plane = core::Plane{pl.head<3>().normalized(), pl(3) / pl.head<3>().norm()};
  d.hit_centre_mm = parse_vector<2>(a.hit_centre, "--hit-centre");
  d.hit_half_width_mm = a.hit_half_width;
  const auto dr = parse_vector<2>(a.distance_range, "--distance-range");
  if (!(dr(0) > 0 && dr(1) >= dr(0))) throw BadInput{"--distance-range: need 0 < MIN <= MAX"};
  d.distance_min_mm = dr(0);
  d.distance_max_mm = dr(1);
  if (!(a.tilt_max_deg >= 0 && a.tilt_max_deg < 45)) throw BadInput{"--tilt-max-deg: need 0..45"};
  d.tilt_max_deg = a.tilt_max_deg;
  if (!(a.water_temp >= core::kMarczakMinTempC && a.water_temp <= core::kMarczakMaxTempC))
    throw BadInput{"--water-temp: outside 0..95 C"};
  d.sound_speed_mm_per_us = core::water_sound_speed_marczak(a.water_temp);
  d.tof_offset_us = a.tof_offset;
  const auto rn = parse_vector<2>(a.robot_noise, "--robot-noise");
  d.robot_position_sigma_mm = rn(0);
  d.robot_orientation_sigma_rad = rn(1) * 1e-6;
  d.tof_sigma_us = a.tof_noise_ns * 1e-3;
  if (d.robot_position_sigma_mm < 0 || d.robot_orientation_sigma_rad < 0 || d.tof_sigma_us < 0)
    throw BadInput{"noise levels must be >= 0"};

  const sim::SyntheticSet set = sim::make_plane_records(d);
  std::ofstream f(a.out);
  if (!f) throw BadInput{"--out: cannot write '" + a.out + "'"};
  f << "# tfcal synthetic plane-echo records (tfcal synth --seed " << a.seed << ")\n";
  f << proto::format_records_csv(set.records);
  if (!f) throw BadInput{"--out: write to '" + a.out + "' failed"};
  json truth = {{"tcp_mm", vec_json(d.true_tool.tcp_mm)},
                {"axis", vec_json(d.true_tool.axis)},
                {"plane", json::array({d.plane.normal.x(), d.plane.normal.y(), d.plane.normal.z(),
                                       d.plane.d})},
                {"sound_speed_mm_per_us", d.sound_speed_mm_per_us},
                {"water_temp_c", a.water_temp},
                {"tof_offset_us", d.tof_offset_us},
                {"seed", a.seed},
                {"count", a.count}};
  if (!a.truth.empty()) {
    std::ofstream t(a.truth);
    if (!t) throw BadInput{"--truth: cannot write '" + a.truth + "'"};
    t << truth.dump(2) << '\n';
  }
  out << "wrote " << set.records.size() << " records to " << a.out << '\n';
  return kExitOk;
}

int cmd_plane(const PlaneArgs& a, std::ostream& out) {
  auto text = read_file(a.points);
  if (!text) throw BadInput{text.error()};
  auto rows = proto::parse_numeric_columns(*text, {"x_mm", "y_mm", "z_mm"});
  if (!rows) throw BadInput{a.points + ": " + rows.error().to_string()};
  std::vector<Eigen::Vector3d> pts;
  for (const auto& r : *rows) pts.emplace_back(r[0], r[1], r[2]);
  auto fit = core::fit_plane(pts);
  if (!fit)
    throw BadInput{a.points + ": " + fit.error().message() + " (" + std::to_string(pts.size()) +
                   " points)"};
  std::optional<core::PlaneFit> other;
  if (!a.compare.empty()) {
    const auto v = parse_vector<4>(a.compare, "--compare");
    const double nn = v.head<3>().norm();
    if (nn < 1e-9) throw BadInput{"--compare: the normal is zero"};
    core::Plane p{v.head<3>() / nn, v(3) / nn};
    other = core::evaluate_plane(p, pts);
  }
  if (a.json) {
    json j = {{"normal", vec_json(fit->plane.normal)},
              {"d", fit->plane.d},
              {"rms_mm", fit->rms_mm},
              {"max_abs_mm", fit->max_abs_mm},
              {"points", fit->points}};
    if (other)
      j["compare"] = {{"normal", vec_json(other->plane.normal)},
                      {"d", other->plane.d},
                      {"rms_mm", other->rms_mm},
                      {"max_abs_mm", other->max_abs_mm}};
    out << j.dump() << '\n';
  } else {
    out << std::setprecision(6) << std::fixed;
    const auto print = [&](const char* label, const core::PlaneFit& f) {
      out << label << " n = (" << f.plane.normal.x() << ", " << f.plane.normal.y() << ", "
          << f.plane.normal.z() << ")  d = " << std::setprecision(4) << f.plane.d << " mm   RMS "
          << f.rms_mm << " mm, max " << f.max_abs_mm << " mm\n"
          << std::setprecision(6);
    };
    print("TLS fit     ", *fit);
    if (other) print("--compare   ", *other);
    out << "(" << fit->points << " points; plane n.x + d = 0 in the points' frame)\n";
  }
  return kExitOk;
}

/// Reads a `t_us,v` CSV into an A-scan; the sampling must be uniform.
core::signal::AScan read_waveform(const std::string& path) {
  auto text = read_file(path);
  if (!text) throw BadInput{text.error()};
  auto rows = proto::parse_numeric_columns(*text, {"t_us", "v"});
  if (!rows) throw BadInput{path + ": " + rows.error().to_string()};
  if (rows->size() < 16)
    throw BadInput{path + ": " + std::to_string(rows->size()) +
                   " samples; a waveform needs at least 16 rows of t_us,v"};
  core::signal::AScan scan;
  scan.t0_us = (*rows)[0][0];
  scan.dt_us = (*rows)[1][0] - (*rows)[0][0];
  if (!(scan.dt_us > 0))
    throw BadInput{path + ": t_us must increase (rows 1 and 2 give a step of " +
                   std::to_string(scan.dt_us) + " us)"};
  scan.v.reserve(rows->size());
  for (std::size_t i = 0; i < rows->size(); ++i) {
    const double expected = scan.t0_us + scan.dt_us * static_cast<double>(i);
    if (std::abs((*rows)[i][0] - expected) > 1e-3 * scan.dt_us)
      throw BadInput{path + ": sample " + std::to_string(i + 1) +
                     " at t_us = " + std::to_string((*rows)[i][0]) +
                     " breaks the uniform sampling (expected " + std::to_string(expected) + ")"};
    scan.v.push_back((*rows)[i][1]);
  }
  return scan;
}

int cmd_tof(const TofArgs& a, std::ostream& out, std::ostream& err) {
  core::signal::TofOptions opt;
  if (!a.method.empty()) {
    const auto m = core::signal::parse_tof_method(a.method);
    if (!m)
      throw BadInput{"--method: unknown '" + a.method +
                     "' (model_fit, xcorr, envelope, peak, threshold)"};
    opt.method = *m;
  } else if (!a.reference.empty()) {
    opt.method = core::signal::TofMethod::xcorr;
  }
  if (opt.method == core::signal::TofMethod::xcorr && a.reference.empty())
    throw BadInput{"--method xcorr needs --reference REF.csv (a recorded reference echo)"};
  if (!a.gate.empty()) {
    const auto g = parse_vector<2>(a.gate, "--gate");
    if (!(g(1) > g(0))) throw BadInput{"--gate: need T0 < T1 (us after the trigger)"};
    opt.gate = core::signal::Gate{g(0), g(1)};
  }
  if (a.margin_db) opt.detection_margin_db = *a.margin_db;
  const core::signal::AScan scan = read_waveform(a.waveform);
  if (opt.gate && (opt.gate->end_us <= scan.t0_us || opt.gate->start_us >= scan.end_us()))
    throw BadInput{"--gate: " + a.gate + " us lies outside the waveform (" +
                   std::to_string(scan.t0_us) + " .. " + std::to_string(scan.end_us()) + " us)"};
  core::signal::TofEstimator est(opt);
  if (!a.reference.empty()) {
    const core::signal::AScan ref = read_waveform(a.reference);
    if (std::abs(ref.dt_us - scan.dt_us) > 1e-6 * scan.dt_us)
      throw BadInput{"--reference: sample period " + std::to_string(ref.dt_us) +
                     " us differs from the waveform's " + std::to_string(scan.dt_us) + " us"};
    auto r = est.set_reference(ref);
    if (!r) throw BadInput{a.reference + ": no clean echo found to use as the reference pulse"};
  }
  auto r = est.estimate(scan);
  if (!r)
    throw BadInput{a.waveform + ": " + r.error().message() +
                   " (gate of at least 8 samples "
                   "inside the record needed)"};
  const auto method_name = std::string(core::signal::to_string(r->method));
  if (a.json) {
    json j = {{"echo", r->echo},
              {"snr_db", r->snr_db},
              {"noise_sigma_v", r->noise_sigma_v},
              {"amplitude_pp_v", r->amplitude_pp_v},
              {"method", method_name}};
    if (r->echo) {
      j["tof_us"] = r->tof_us;
      j["amplitude"] = r->envelope_peak_v;
      j["converged"] = r->converged;
      j["offset_us"] = r->offset_us;
      j["frequency_mhz"] = r->frequency_mhz;
      j["sigma_t_us"] = r->sigma_t_us;
    }
    out << j.dump() << '\n';
  } else if (r->echo) {
    out << std::setprecision(9) << "tof_us " << r->tof_us << '\n'
        << std::setprecision(6) << "amplitude " << r->envelope_peak_v << '\n'
        << std::setprecision(4) << "snr_db " << r->snr_db << '\n'
        << "method " << method_name << (r->converged ? "" : " (refinement failed)") << '\n';
  }
  if (r->echo && !opt.gate && std::abs(r->tof_us) < 1.0)
    err << "tfcal tof: note: the largest echo is within 1 us of the trigger (the initial bang?); "
           "give --gate T0,T1 to search after it\n";
  if (!r->echo) {
    err << "tfcal tof: " << a.waveform << ": no echo in the gate (envelope peak "
        << std::setprecision(3) << r->snr_db << " dB above the noise, margin "
        << opt.detection_margin_db << " dB)\n";
    return kExitNoEcho;
  }
  return kExitOk;
}

// Every subcommand's arguments, and the subcommands once registered.
struct Commands {
  SolveArgs sa;
  SynthArgs ya;
  PlaneArgs pa;
  TofArgs ta;
  CLI::App* solve = nullptr;
  CLI::App* synth = nullptr;
  CLI::App* plane = nullptr;
  CLI::App* tof = nullptr;
  std::shared_ptr<ClientCommands> client;  ///< status, start, abort, result, watch (client.cpp)
};

// The one place where options are named: run() parses with it, value_options() lists from it.
void register_commands(CLI::App& app, Commands& c) {
  app.require_subcommand(1);
  app.set_version_flag("--version", "tfcal " + std::string(TFCAL_VERSION) + " (protocol " +
                                        std::to_string(proto::kProtocolVersion) + ")");

  SolveArgs& sa = c.sa;
  auto* solve = c.solve =
      app.add_subcommand("solve",
                         "solve the tool frame from recorded plane echoes (and peak-up and edge "
                         "samples: the fused solve beside the TOF-only one)");
  solve->add_option("--problem", sa.problem,
                    "calibration-problem file (docs/problem-format.md) to replay, instead of "
                    "--records and --plane");
  solve->add_option("--records", sa.records, "records CSV (docs/record-format.md)");
  solve->add_option("--plane", sa.plane,
                    "reflector plane NX,NY,NZ,D (n.x + d = 0, base frame, mm)");
  solve->add_option("--sound-speed", sa.sound_speed, "speed of sound [mm/us]");
  solve->add_option("--water-temp", sa.water_temp, "water temperature [C] (Marczak 1997)");
  solve->add_option("--tof-offset", sa.tof_offset, "TOF offset subtracted from every TOF [us]");
  solve->add_option("--nominal-tcp", sa.nominal_tcp, "nominal TCP X,Y,Z [mm] (default 0,0,0)");
  solve->add_option("--nominal-axis", sa.nominal_axis,
                    "nominal beam axis AX,AY,AZ (default 0,0,1)");
  solve->add_flag("--json", sa.json, "print one JSON object");
  solve->add_flag("--no-slsqp", sa.no_slsqp, "skip the SLSQP cross-check");
  solve->add_option("--estimator", sa.estimator,
                    "fused or tof_only: whose tool is the result (default: fused when the records "
                    "include peakup/edge samples, else tof_only)");
  solve->add_option("--robot-position-sigma-mm", sa.robot_position_sigma_mm,
                    "fused noise model: robot position 1 sigma per axis [mm] (0.011)");
  solve->add_option("--robot-orientation-sigma-urad", sa.robot_orientation_sigma_urad,
                    "fused noise model: robot orientation 1 sigma per axis [urad] (25)");
  solve->add_option("--tof-sigma-us", sa.tof_sigma_us,
                    "fused noise model: round-trip TOF 1 sigma [us] (0.0003)");

  SynthArgs& ya = c.ya;
  auto* synth = c.synth =
      app.add_subcommand("synth", "write synthetic plane-echo records from a known tool");
  synth->add_option("--out", ya.out, "records CSV to write")->required();
  synth->add_option("--truth", ya.truth, "also write the hidden truth as JSON here");
  synth->add_option("--count", ya.count, "number of records (default 100)");
  synth->add_option("--seed", ya.seed, "random seed (default 1)");
  synth->add_option("--true-tcp", ya.true_tcp, "true TCP X,Y,Z [mm] in the flange frame");
  synth->add_option("--true-axis", ya.true_axis, "true beam axis AX,AY,AZ in the flange frame");
  synth->add_option("--plane", ya.plane, "reflector NX,NY,NZ,D (default 0,0,1,600)");
  synth->add_option("--hit-centre", ya.hit_centre, "centre X,Y of the incidence points [mm]");
  synth->add_option("--hit-half-width", ya.hit_half_width, "half width of the hit square [mm]");
  synth->add_option("--distance-range", ya.distance_range, "MIN,MAX water path [mm] (40,80)");
  synth->add_option("--tilt-max-deg", ya.tilt_max_deg, "largest beam tilt [deg] (2)");
  synth->add_option("--water-temp", ya.water_temp, "water temperature [C] (20)");
  synth->add_option("--tof-offset", ya.tof_offset, "TOF offset added to every TOF [us]");
  synth->add_option("--robot-noise", ya.robot_noise, "POS_MM,ROT_URAD 1 sigma (0.011,25)");
  synth->add_option("--tof-noise-ns", ya.tof_noise_ns, "TOF noise 1 sigma [ns] (0.3)");

  PlaneArgs& pa = c.pa;
  auto* plane = c.plane = app.add_subcommand("plane", "fit the reflector plane to contact points");
  plane->add_option("--points", pa.points, "CSV with columns x_mm,y_mm,z_mm")->required();
  plane->add_option("--compare", pa.compare, "also evaluate the plane NX,NY,NZ,D on the points");
  plane->add_flag("--json", pa.json, "print one JSON object");

  TofArgs& ta = c.ta;
  auto* tof = c.tof =
      app.add_subcommand("tof", "time of flight, amplitude and SNR of an echo in an A-scan");
  tof->add_option("--waveform", ta.waveform, "A-scan CSV with columns t_us,v")->required();
  tof->add_option("--method", ta.method,
                  "model_fit (default), xcorr (default with --reference), envelope, peak, "
                  "threshold");
  tof->add_option("--gate", ta.gate, "search window T0,T1 [us after the trigger]");
  tof->add_option("--reference", ta.reference, "reference echo CSV t_us,v (same sample rate)");
  tof->add_option("--margin-db", ta.margin_db, "detection margin above the noise [dB] (15)");
  tof->add_flag("--json", ta.json, "print one JSON object");

  c.client = add_client_commands(app);  // the daemon's client verbs (cli/client.cpp)
}

// Every option of `app` and its subcommands that takes a value (not a flag), as "--name".
void collect_value_options(const CLI::App& app, const std::string& command,
                           std::vector<ValueOption>& out) {
  for (const CLI::Option* o : app.get_options())
    if (o->get_type_size() != 0)
      for (const auto& l : o->get_lnames()) out.push_back({command, "--" + l, o->get_type_name()});
  for (const CLI::App* sub : app.get_subcommands([](const CLI::App*) { return true; }))
    collect_value_options(*sub, sub->get_name(), out);
}

}  // namespace

std::vector<ValueOption> value_options() {
  CLI::App app;
  Commands c;
  register_commands(app, c);
  std::vector<ValueOption> out;
  collect_value_options(app, "", out);
  return out;
}

int run(const std::vector<std::string>& raw_args, std::ostream& out, std::ostream& err) {
  CLI::App app{"tfcal: tool-frame calibration for robot-assisted ultrasonic testing", "tfcal"};
  Commands c;
  register_commands(app, c);
  auto* solve = c.solve;
  auto* synth = c.synth;
  auto* plane = c.plane;
  auto* tof = c.tof;

  // The names of the value-taking options come from the App itself, so an option added above can
  // never be left out: "--opt -1.5" always reaches CLI11 as "--opt=-1.5".
  std::vector<std::string> names;
  for (const auto& v : value_options()) names.push_back(v.name);
  std::vector<std::string> args = join_negative_values(raw_args, names);
  std::reverse(args.begin(), args.end());  // CLI11 consumes from the back
  try {
    app.parse(args);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e, out, err);
    return code == 0 ? kExitOk : kExitBadInput;
  }
  if (const auto code = run_client_command(*c.client, out, err)) return *code;
  try {
    if (*solve) return cmd_solve(c.sa, out, err);
    if (*plane) return cmd_plane(c.pa, out);
    if (*synth) return cmd_synth(c.ya, out);
    if (*tof) return cmd_tof(c.ta, out, err);
  } catch (const BadInput& e) {
    err << "tfcal "
        << (*solve   ? "solve"
            : *plane ? "plane"
            : *tof   ? "tof"
                     : "synth")
        << ": " << e.message << '\n';
    return kExitBadInput;
  }
  return kExitBadInput;
}

}  // namespace tfcal::cli
