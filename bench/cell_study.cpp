// The accuracy study on the simulated cell (docs/accuracy.md, issue 10's "Measured, side by side"):
// per seed, an in-process simulated cell (tfcal-simcell's world with the paper's probe, its hidden
// true tool drawn per seed) and an in-process tfcald Engine with config/tfcald-sim.toml, one
// calibration run to done, the result JSON (engine.result) scored against the hidden truth.
//
//   tfcal_cell_study [SEEDS] [MODES] [--routine NAME] [--points N] [--time-scale S] [--holdout N]
//     SEEDS   number of seeds (default 20); seed k = 1..SEEDS
//     MODES   letters (default "abc"):
//       a  arm kinematic errors OFF (D–H σ 0; repeatability 0.011 mm / 25 µrad and 1 % amplitude
//          jitter on): per parameter RMS error vs truth, mean reported σ, truth within 3σ, for the
//          result's top level and for its "baseline_tof_only" object when present
//       b  arm kinematic errors ON (the world's default D–H σ): the error of the predicted beam
//       spot
//          and direction on the board over held-out poses (normal incidence at the focus, spread
//          over the calibrated region) for the nominal, the TOF-only and the result's tool, and the
//          arm's share (the true tool on the same commanded poses)
//       c  the paper's routine: routine "tof", 100 points, arm errors off (as a), same tables
//     --routine NAME  the [acquisition] routine of modes a and b (default "fused"). The key is
//                     written whenever this tfcald accepts it (also for mode c's "tof"); today's
//                     daemon rejects it: then "tof" means no key (its TOF routine) and any other
//                     routine falls back to that, said so on stdout.
//     --points N      acquisition.points for modes a and b (default: the config's, 100)
//     --time-scale S  the simulated arm's motion time × S (default 0.01)
//     --holdout N     held-out poses per seed (default 50)
//     --fake-fused    harness self-check: each TOF result is wrapped as a fused result JSON
//                     (INTERFACES.md keys; the TOF numbers relabelled) to exercise those paths
// Prints markdown tables and the wall time per run.
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <numbers>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "tfcal/core/calibration.hpp"
#include "tfcal/core/fused.hpp"
#include "tfcal/core/kinematics.hpp"
#include "tfcal/core/pose.hpp"
#include "tfcal/daemon/config.hpp"
#include "tfcal/daemon/engine.hpp"
#include "tfcal/daemon/logging.hpp"
#include "tfcal/drivers/pulser.hpp"
#include "tfcal/sim/modbus_server.hpp"
#include "tfcal/sim/pty_pulser.hpp"
#include "tfcal/sim/scpi_digitizer_server.hpp"
#include "tfcal/sim/world.hpp"
#include "tfcal/sim/world_config.hpp"

namespace {

using namespace tfcal;
using namespace std::chrono_literals;
using nlohmann::json;
namespace fs = std::filesystem;

const std::string kSource = TFCAL_SOURCE_DIR;
constexpr double kFocusMm = 133.0;

struct Args {
  int seeds = 20;
  std::string modes = "abc";
  std::string routine = "fused";
  std::optional<int> points;
  double time_scale = 0.01;
  int holdout = 50;
  /// Harness self-check: wrap each TOF result as INTERFACES.md's fused result JSON (estimator
  /// "fused", the same tool at the top level with lateral/axial σ, the TOF object as
  /// baseline_tof_only), to exercise the fused code paths before the daemon produces them. The
  /// numbers are the TOF run's, relabelled.
  bool fake_fused = false;
};

// ---------------------------------------------------------------------------------------------
// The simulated cell in-process (as tests/peers/test_engine.cpp): world, Modbus controller, pty
// pulser, SCPI digitizer on ephemeral loopback ports.
struct Cell {
  sim::WorldConfig wc;
  std::unique_ptr<sim::World> world;
  std::unique_ptr<sim::ModbusServer> modbus;
  std::unique_ptr<sim::PtyPulser> pulser;
  std::unique_ptr<sim::ScpiDigitizerServer> digitizer;

  explicit Cell(sim::WorldConfig config) : wc(std::move(config)) {
    wc.modbus.port = 0;
    wc.scpi_port = 0;
    world = std::make_unique<sim::World>(wc);
    modbus = std::make_unique<sim::ModbusServer>(world->controller(), wc.modbus);
    modbus->start();
    sim::PtyPulserConfig pc;
    pc.table = drivers::load_pulser_config(kSource + "/config/pulser_5077pr.toml").table;
    pc.initial.gain_db = wc.initial_gain_db;
    pulser = std::make_unique<sim::PtyPulser>(pc);
    pulser->start();
    sim::ScpiServerConfig sc;
    sc.model = wc.digitizer;
    sc.full_scale_v = wc.digitizer_full_scale_v;
    sc.seed = wc.seed;
    sim::World* w = world.get();
    sim::PtyPulser* p = pulser.get();
    digitizer = std::make_unique<sim::ScpiDigitizerServer>(sc, [w, p](std::uint64_t) {
      return w->acquire_echoes(p->settings().gain_db.value_or(20.0));
    });
  }
  ~Cell() {
    digitizer->stop();
    pulser->stop();
    modbus->stop();
  }
  Cell(const Cell&) = delete;
  Cell& operator=(const Cell&) = delete;
};

// Replaces KEY's value inside [SECTION] of TOML text (the key must exist there).
std::string set_key(const std::string& text, const std::string& section, const std::string& key,
                    const std::string& value) {
  std::istringstream in(text);
  std::ostringstream out;
  std::string line, current;
  bool done = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '[') current = line.substr(0, line.find(']') + 1);
    if (!done && current == "[" + section + "]" && line.rfind(key + " ", 0) == 0) {
      out << key << " = " << value << '\n';
      done = true;
      continue;
    }
    out << line << '\n';
  }
  if (!done) throw std::runtime_error("config/tfcald-sim.toml has no " + section + "." + key);
  return out.str();
}

// Inserts `line` right after the [SECTION] header.
std::string insert_after_section(const std::string& text, const std::string& section,
                                 const std::string& line) {
  const std::string header = "\n[" + section + "]\n";
  const auto at = text.find(header);
  if (at == std::string::npos) throw std::runtime_error("no [" + section + "] section");
  std::string out = text;
  out.insert(at + header.size(), line + "\n");
  return out;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// ---------------------------------------------------------------------------------------------
struct Mode {
  char letter = 'a';
  std::string name;
  bool arm_errors = false;
  std::string routine;
  std::optional<int> points;
  bool write_routine_key = false;  ///< `routine = "..."` in [acquisition] (see main)
};

/// One tool estimate scored on held-out poses.
struct Holdout {
  int poses = 0;
  double spot_rms_mm = 0, spot_max_mm = 0, dir_rms_deg = 0, dir_max_deg = 0, path_rms_mm = 0;
};

struct RunOutcome {
  bool ok = false;
  std::string error;
  double wall_s = 0;  ///< from start to done
  core::ToolFrame truth;
  json result;
  std::vector<std::pair<std::string, Holdout>> holdout;  ///< per tool label
  /// Cramér–Rao bound of the run's TOF records at the hidden truth (core::fused_information with
  /// the default noise model: 0.011 mm, 25 µrad, 0.3 ns), the bound of the TOF-only estimate.
  std::optional<core::ToolSigma> tof_crlb;
};

core::ToolFrame tool_of(const json& j) {
  core::ToolFrame t;
  for (int i = 0; i < 3; ++i) {
    t.tcp_mm(i) = j.at("tcp_mm").at(static_cast<std::size_t>(i)).get<double>();
    t.axis(i) = j.at("axis").at(static_cast<std::size_t>(i)).get<double>();
  }
  t.axis.normalize();
  return t;
}

/// The hidden true tool of seed k: TCP within ±0.8 mm laterally and ±0.5 mm axially of the world
/// default's (0.8, −1.3, 182.4) = nominal (0, 0, 180) + a fixed offset; axis up to 0.5° off z
/// (uniform over the disc of directions).
core::ToolFrame draw_truth(int k) {
  std::mt19937_64 rng(static_cast<std::uint64_t>(1000 + k));
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  core::ToolFrame t;
  t.tcp_mm = Eigen::Vector3d(0.8 + 0.8 * u(rng), -1.3 + 0.8 * u(rng), 182.4 + 0.5 * u(rng));
  const double tilt = 0.5 * core::kDegToRad * std::sqrt(u01(rng));
  const double az = 2 * std::numbers::pi * u01(rng);
  t.axis =
      Eigen::Vector3d(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), std::cos(tilt));
  return t;
}

/// Held-out poses: incidence points uniform over the board less 40 mm from every edge (inside the
/// calibrated region: the plan keeps incidence points 20 mm inside), normal incidence at the focus,
/// a spin about the beam uniform in ±90°. For each tool estimate the flange is commanded so that
/// the ESTIMATED beam meets the point along −n at 133 mm (the controller's nominal IK); the TRUE
/// beam (the arm's true D–H × the true tool) then meets the board somewhere: its distance from the
/// point is the spot error, its angle from −n the direction error.
std::vector<std::pair<std::string, Holdout>> score_holdout(
    const sim::World& world, const std::vector<std::pair<std::string, core::ToolFrame>>& tools,
    int poses, std::uint64_t seed) {
  const auto& r = world.config().reflector;
  const Eigen::Vector3d n = r.plane.normal.normalized();
  const Eigen::Vector3d bx = r.board_x_axis, by = n.cross(bx);
  const core::RobotModel& nominal = world.config().arm.nominal;
  const core::ToolFrame& truth = world.config().true_tool;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uu(-(r.board_width_mm / 2 - 40),
                                            r.board_width_mm / 2 - 40);
  std::uniform_real_distribution<double> uv(-(r.board_height_mm / 2 - 40),
                                            r.board_height_mm / 2 - 40);
  std::uniform_real_distribution<double> spin(-90.0, 90.0);
  struct Target {
    Eigen::Vector3d point;
    double spin_deg;
  };
  std::vector<Target> targets;
  for (int i = 0; i < poses; ++i) {
    Eigen::Vector3d p = r.board_centre_mm + uu(rng) * bx + uv(rng) * by;
    p -= r.plane.signed_distance(p) * n;
    targets.push_back({p, spin(rng)});
  }
  std::vector<std::pair<std::string, Holdout>> out;
  for (const auto& [label, tool] : tools) {
    const core::Transform flange_T_tool = core::tool_transform(tool, Eigen::Vector3d::UnitZ());
    Holdout h;
    double s2 = 0, d2 = 0, p2 = 0;
    for (const Target& t : targets) {
      core::Transform base_T_tool = core::Transform::Identity();
      base_T_tool.linear() =
          Eigen::AngleAxisd(t.spin_deg * core::kDegToRad, -n).toRotationMatrix() *
          core::minimal_rotation(Eigen::Vector3d::UnitZ(), -n);
      base_T_tool.translation() = t.point + kFocusMm * n;
      const core::Transform command = base_T_tool * flange_T_tool.inverse();
      const core::IkResult ik = core::solve_nearest(nominal, command, world.config().arm.home_rad);
      if (!ik.reachable()) continue;
      const core::Transform f = world.flange_for_joints(ik.q_rad).true_base_T_flange;
      const Eigen::Vector3d o = f * truth.tcp_mm, d = (f.linear() * truth.axis).normalized();
      const double path = -r.plane.signed_distance(o) / n.dot(d);
      const Eigen::Vector3d hit = o + path * d;
      const double spot = (hit - t.point).norm();
      const double dir = std::acos(std::clamp(-n.dot(d), -1.0, 1.0)) * core::kRadToDeg;
      ++h.poses;
      s2 += spot * spot;
      d2 += dir * dir;
      p2 += (path - kFocusMm) * (path - kFocusMm);
      h.spot_max_mm = std::max(h.spot_max_mm, spot);
      h.dir_max_deg = std::max(h.dir_max_deg, dir);
    }
    if (h.poses > 0) {
      h.spot_rms_mm = std::sqrt(s2 / h.poses);
      h.dir_rms_deg = std::sqrt(d2 / h.poses);
      h.path_rms_mm = std::sqrt(p2 / h.poses);
    }
    out.emplace_back(label, h);
  }
  return out;
}

bool terminal(daemon::RunState s) {
  using daemon::RunState;
  return s == RunState::done || s == RunState::failed || s == RunState::aborted ||
         s == RunState::interrupted;
}

/// The daemon's config: config/tfcald-sim.toml with the cell's ports, a temporary store, the run's
/// seed and points, and `routine = "..."` in [acquisition] when mode.write_routine_key.
daemon::DaemonConfig daemon_config(const Cell& cell, const std::string& dir, const Mode& mode,
                                   int seed) {
  const std::string file = kSource + "/config/tfcald-sim.toml";
  std::string t = read_text(file);
  t = set_key(t, "robot", "port", std::to_string(cell.modbus->port()));
  t = set_key(t, "robot", "settle_ms", "0");  // the simulated arm settles on its own (scaled)
  t = set_key(t, "pulser", "device_override", "\"" + cell.pulser->path() + "\"");
  t = set_key(t, "digitizer", "port", std::to_string(cell.digitizer->port()));
  t = set_key(t, "digitizer", "points", std::to_string(cell.wc.digitizer.points));
  t = set_key(t, "acquisition", "seed", std::to_string(seed));
  if (mode.points) t = set_key(t, "acquisition", "points", std::to_string(*mode.points));
  t = set_key(t, "verify", "points", "0");
  t = set_key(t, "store", "database", "\"" + dir + "/tfcal.db\"");
  t = set_key(t, "log", "level", "\"warn\"");
  if (mode.write_routine_key)
    t = insert_after_section(t, "acquisition", "routine = \"" + mode.routine + "\"");
  return daemon::parse_config(t, file);
}

sim::WorldConfig world_config(const Mode& mode, int seed, const Args& args) {
  sim::WorldConfig w = sim::load_world_config(kSource + "/config/simcell.toml");
  w.seed = static_cast<std::uint64_t>(seed);
  w.arm.seed = w.seed;
  w.true_tool = draw_truth(seed);
  w.arm.time_scale = args.time_scale;
  w.digitizer.points = 32768;  // 328 µs at 100 MS/s: the focus (2·133/c = 179 µs) in the record
  w.echo.amplitude_jitter = 0.01;
  w.arm.repeatability_mm = 0.011;
  w.arm.repeatability_rad = 25e-6;
  if (!mode.arm_errors) {
    w.arm.dh_length_sigma_mm = 0;
    w.arm.dh_angle_sigma_deg = 0;
  }
  return w;
}

RunOutcome run_one(const Mode& mode, int seed, const Args& args) {
  RunOutcome out;
  Cell cell(world_config(mode, seed, args));
  out.truth = cell.wc.true_tool;
  const fs::path dir =
      fs::temp_directory_path() /
      ("tfcal_cell_study_" + std::to_string(::getpid()) + "_" + mode.letter + std::to_string(seed));
  fs::remove_all(dir);
  fs::create_directories(dir);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{dir};
  daemon::EngineOptions o;
  o.idle_period = 20ms;
  o.watch_pendant = false;
  o.device_retry_delay = 20ms;
  o.reconnect_initial = 20ms;
  o.reconnect_max = 200ms;
  daemon::Engine engine(daemon_config(cell, dir.string(), mode, seed), o);
  const auto t0 = std::chrono::steady_clock::now();
  auto id = engine.start({});
  if (!id) {
    out.error = id.error().message;
    return out;
  }
  daemon::StatusSnapshot s;
  for (;;) {
    s = engine.status();
    if (terminal(s.state)) break;
    if (std::chrono::steady_clock::now() - t0 > 900s) {
      (void)engine.abort();
      out.error = "timed out after 900 s";
      return out;
    }
    std::this_thread::sleep_for(20ms);
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (s.state != daemon::RunState::done) {
    out.error = "run ended " + std::string(daemon::to_string(s.state)) + ": " + s.last_error;
    return out;
  }
  auto res = engine.result(*id);
  if (!res) {
    out.error = res.error().message;
    return out;
  }
  out.result = *res;
  out.ok = true;
  if (args.fake_fused && !out.result.contains("estimator")) {
    json fused = out.result;
    fused["estimator"] = "fused";
    const auto& sg = out.result.at("tcp_sigma_mm");
    fused["tcp_lateral_sigma_mm"] = {sg.at(0), sg.at(1)};
    fused["tcp_axial_sigma_mm"] = sg.at(2);
    fused["baseline_tof_only"] = out.result;
    out.result = std::move(fused);
  }
  std::vector<std::pair<std::string, core::ToolFrame>> tools;
  tools.emplace_back("nominal", core::ToolFrame{{0, 0, 180}, {0, 0, 1}});
  const std::string est = out.result.value("estimator", std::string("tof_only"));
  if (out.result.contains("baseline_tof_only") && out.result["baseline_tof_only"].is_object())
    tools.emplace_back("TOF-only", tool_of(out.result["baseline_tof_only"]));
  if (est == "tof_only" && !out.result.contains("baseline_tof_only"))
    tools.emplace_back("TOF-only", tool_of(out.result));
  else
    tools.emplace_back(est, tool_of(out.result));
  tools.emplace_back("true tool (the arm's share)", cell.wc.true_tool);
  out.holdout =
      score_holdout(*cell.world, tools, args.holdout, static_cast<std::uint64_t>(5000 + seed));
  if (auto recs = engine.records(*id)) {
    core::FusedProblem fp;
    for (const json& r : recs->at("records")) {
      if (r.value("kind", std::string("tof")) != "tof" || r.value("status", std::string()) != "ok")
        continue;
      const core::StaubliPose p{r.at("x_mm").get<double>(),   r.at("y_mm").get<double>(),
                                r.at("z_mm").get<double>(),   r.at("rx_deg").get<double>(),
                                r.at("ry_deg").get<double>(), r.at("rz_deg").get<double>()};
      fp.tof.push_back({.base_T_flange = core::to_transform(p),
                        .tof_us = r.at("tof_us").get<double>(),
                        .amplitude = r.value("amplitude_v", 0.0)});
    }
    fp.plane = cell.world->config().reflector.plane;
    fp.sound_speed_mm_per_us = out.result.at("sound_speed_mm_per_us").get<double>();
    fp.tof_offset_us = out.result.value("tof_offset_us", 0.0);
    fp.nominal = core::ToolFrame{{0, 0, 180}, {0, 0, 1}};
    core::FusedState truth_state;
    truth_state.tool = out.truth;
    truth_state.plane_d_mm = fp.plane.d;
    if (auto info = core::fused_information(fp, truth_state))
      out.tof_crlb = core::tool_sigma(info->covariance.topLeftCorner<5, 5>(), out.truth);
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Tables.
struct ParamStats {
  std::vector<double> err, sigma, crlb;
};

/// Per-parameter errors of one result object (top level or baseline_tof_only) vs the truth.
/// `crlb`: the bound of the same records (TOF-only objects), or null.
void accumulate(const json& r, const core::ToolFrame& truth, std::vector<ParamStats>& p,
                const std::optional<core::ToolSigma>& crlb) {
  if (crlb) {
    for (int i = 0; i < 3; ++i)
      p[static_cast<std::size_t>(i)].crlb.push_back(crlb->tcp_sigma_mm(i));
    p[3].crlb.push_back(std::hypot(crlb->tcp_lateral_sigma_mm(0), crlb->tcp_lateral_sigma_mm(1)));
    p[4].crlb.push_back(crlb->tcp_axial_sigma_mm);
    p[5].crlb.push_back(crlb->axis_sigma_deg);
  }
  const core::ToolFrame est = tool_of(r);
  const Eigen::Vector3d e = est.tcp_mm - truth.tcp_mm;
  const Eigen::Vector3d a = truth.axis.normalized();
  const Eigen::Vector3d lateral = e - e.dot(a) * a;
  for (int i = 0; i < 3; ++i) {
    p[static_cast<std::size_t>(i)].err.push_back(e(i));
    p[static_cast<std::size_t>(i)].sigma.push_back(
        r.at("tcp_sigma_mm").at(static_cast<std::size_t>(i)).get<double>());
  }
  // Lateral (⟂ the true axis, norm) and axial (along it): σ from the fused keys when present.
  p[3].err.push_back(lateral.norm());
  double lat_sigma = std::nan("");
  if (r.contains("tcp_lateral_sigma_mm")) {
    const auto& l = r["tcp_lateral_sigma_mm"];
    lat_sigma = std::hypot(l.at(0).get<double>(), l.at(1).get<double>());
  }
  p[3].sigma.push_back(lat_sigma);
  p[4].err.push_back(e.dot(a));
  p[4].sigma.push_back(r.contains("tcp_axial_sigma_mm") ? r["tcp_axial_sigma_mm"].get<double>()
                                                        : std::nan(""));
  const double angle =
      std::acos(std::clamp(est.axis.dot(truth.axis.normalized()), -1.0, 1.0)) * core::kRadToDeg;
  p[5].err.push_back(angle);
  p[5].sigma.push_back(r.at("axis_sigma_deg").get<double>());
}

void print_param_table(const std::string& title, const std::vector<ParamStats>& p) {
  static const char* names[] = {"TCP x [mm]",     "TCP y [mm]",
                                "TCP z [mm]",     "TCP lateral, norm ⟂ axis [mm]",
                                "TCP axial [mm]", "axis angle [°]"};
  std::printf("\n%s (%zu runs)\n\n", title.c_str(), p[0].err.size());
  const bool bound = !p[0].crlb.empty();
  std::printf(
      "| parameter | RMS error | mean reported σ | truth within 3σ |%s\n|---|---|---|---|%s\n",
      bound ? " CRLB, same records |" : "", bound ? "---|" : "");
  for (std::size_t k = 0; k < p.size(); ++k) {
    double s2 = 0, sig = 0;
    int inside = 0, with_sigma = 0;
    for (std::size_t i = 0; i < p[k].err.size(); ++i) {
      s2 += p[k].err[i] * p[k].err[i];
      if (std::isfinite(p[k].sigma[i])) {
        sig += p[k].sigma[i];
        ++with_sigma;
        // Lateral: a 2-D norm vs the hypot of the two σ; axis: the angle vs its σ (as reported).
        if (std::abs(p[k].err[i]) <= 3 * p[k].sigma[i]) ++inside;
      }
    }
    const double n = static_cast<double>(p[k].err.size());
    if (with_sigma > 0)
      std::printf("| %s | %.4f | %.4f | %d/%d |", names[k], std::sqrt(s2 / n), sig / with_sigma,
                  inside, with_sigma);
    else
      std::printf("| %s | %.4f | — | — |", names[k], std::sqrt(s2 / n));
    if (bound) {
      double b = 0;
      for (const double x : p[k].crlb) b += x;
      std::printf(" %.4f |", b / static_cast<double>(p[k].crlb.size()));
    }
    std::printf("\n");
  }
}

void print_holdout_table(const std::string& title, const std::vector<RunOutcome>& runs) {
  // label → (sum of squares, max, count) over all poses of all runs
  struct Acc {
    double s2 = 0, smax = 0, d2 = 0, dmax = 0, p2 = 0;
    int poses = 0, runs = 0;
  };
  std::vector<std::pair<std::string, Acc>> acc;
  for (const auto& r : runs)
    for (const auto& [label, h] : r.holdout) {
      auto it =
          std::find_if(acc.begin(), acc.end(), [&](const auto& x) { return x.first == label; });
      if (it == acc.end()) {
        acc.emplace_back(label, Acc{});
        it = acc.end() - 1;
      }
      Acc& a = it->second;
      a.s2 += h.spot_rms_mm * h.spot_rms_mm * h.poses;
      a.d2 += h.dir_rms_deg * h.dir_rms_deg * h.poses;
      a.p2 += h.path_rms_mm * h.path_rms_mm * h.poses;
      a.smax = std::max(a.smax, h.spot_max_mm);
      a.dmax = std::max(a.dmax, h.dir_max_deg);
      a.poses += h.poses;
      ++a.runs;
    }
  std::printf("\n%s\n\n", title.c_str());
  std::printf(
      "| tool | runs | poses | spot error RMS [mm] | spot max [mm] | direction RMS [°] | direction "
      "max [°] | water path RMS [mm] |\n|---|---|---|---|---|---|---|---|\n");
  for (const auto& [label, a] : acc) {
    const double n = std::max(1, a.poses);
    std::printf("| %s | %d | %d | %.4f | %.4f | %.4f | %.4f | %.4f |\n", label.c_str(), a.runs,
                a.poses, std::sqrt(a.s2 / n), a.smax, std::sqrt(a.d2 / n), a.dmax,
                std::sqrt(a.p2 / n));
  }
}

int parse_args(int argc, char** argv, Args& a) {
  int positional = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(s + " needs a value");
      return argv[++i];
    };
    if (s == "--routine")
      a.routine = next();
    else if (s == "--points")
      a.points = std::stoi(next());
    else if (s == "--time-scale")
      a.time_scale = std::stod(next());
    else if (s == "--holdout")
      a.holdout = std::stoi(next());
    else if (s == "--fake-fused")
      a.fake_fused = true;
    else if (positional == 0 && !s.empty() && std::isdigit(static_cast<unsigned char>(s[0])))
      a.seeds = std::stoi(s), ++positional;
    else if (positional <= 1 && s.find_first_not_of("abc") == std::string::npos)
      a.modes = s, positional = 2;
    else
      return 2;
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  try {
    if (parse_args(argc, argv, args) != 0) {
      std::fprintf(stderr,
                   "usage: tfcal_cell_study [SEEDS] [MODES=abc] [--routine NAME] [--points N] "
                   "[--time-scale S] [--holdout N] [--fake-fused]\n");
      return 2;
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "tfcal_cell_study: %s\n", e.what());
    return 2;
  }
  daemon::logging::init("warn", daemon::logging::Target::stderr_plain);
  std::vector<Mode> modes;
  for (const char m : args.modes) {
    if (m == 'a')
      modes.push_back({'a', "arm kinematic errors OFF", false, args.routine, args.points});
    if (m == 'b')
      modes.push_back({'b', "arm kinematic errors ON", true, args.routine, args.points});
    if (m == 'c')
      modes.push_back(
          {'c', "the paper's routine (TOF, 100 points), arm errors OFF", false, "tof", 100});
  }
  std::printf(
      "# tfcal_cell_study: %d seeds, modes %s, routine %s, time_scale %g, %d held-out poses\n",
      args.seeds, args.modes.c_str(), args.routine.c_str(), args.time_scale, args.holdout);
  // Does this tfcald know the routine key and the value? A daemon without the key (today's) rejects
  // it as unknown and runs its TOF routine when the key is absent. So: the key is written whenever
  // the daemon accepts it (also "tof": once the fused routine is the default, "no key" no longer
  // means the paper's routine); a rejected "tof" is left out (today's TOF routine); a rejected
  // other routine falls back to that, said so on stdout.
  const auto accepted = [](const std::string& routine, std::string* why) {
    try {
      const std::string file = kSource + "/config/tfcald-sim.toml";
      (void)daemon::parse_config(
          insert_after_section(read_text(file), "acquisition", "routine = \"" + routine + "\""),
          file);
      return true;
    } catch (const daemon::ConfigError& e) {
      if (why) *why = e.what();
      return false;
    }
  };
  const bool tof_key = accepted("tof", nullptr);
  for (Mode& m : modes) {
    std::string why;
    if (m.routine != "tof" && !accepted(m.routine, &why)) {
      std::printf(
          "\nnote: this tfcald rejects routine = \"%s\" (%s): mode %c runs today's TOF "
          "routine\n",
          m.routine.c_str(), why.c_str(), m.letter);
      m.routine = "tof";
    }
    m.write_routine_key = m.routine != "tof" || tof_key;
  }
  for (const Mode& mode : modes) {
    std::printf("\n## Mode %c: %s (routine %s%s%s)\n", mode.letter, mode.name.c_str(),
                mode.routine.c_str(), mode.write_routine_key ? "" : ", no routine key",
                mode.points ? (", " + std::to_string(*mode.points) + " points").c_str() : "");
    std::fflush(stdout);
    std::vector<RunOutcome> runs;
    std::vector<ParamStats> top(6), base(6);
    std::string top_label = "top level";
    double wall = 0;
    int failed = 0;
    for (int k = 1; k <= args.seeds; ++k) {
      RunOutcome r;
      try {
        r = run_one(mode, k, args);
      } catch (const std::exception& e) {
        r.error = e.what();
      }
      if (!r.ok) {
        ++failed;
        std::printf("seed %d: FAILED: %s\n", k, r.error.c_str());
        std::fflush(stdout);
        continue;
      }
      wall += r.wall_s;
      top_label =
          "top level (estimator " + r.result.value("estimator", std::string("tof_only")) + ")";
      const bool top_is_tof = r.result.value("estimator", std::string("tof_only")) == "tof_only";
      accumulate(r.result, r.truth, top, top_is_tof ? r.tof_crlb : std::nullopt);
      if (r.result.contains("baseline_tof_only") && r.result["baseline_tof_only"].is_object())
        accumulate(r.result["baseline_tof_only"], r.truth, base, r.tof_crlb);
      std::fprintf(stderr, "mode %c seed %d: %.1f s\n", mode.letter, k, r.wall_s);
      runs.push_back(std::move(r));
    }
    if (runs.empty()) continue;
    const double per_run = wall / static_cast<double>(runs.size());
    std::printf(
        "\nruns: %zu done, %d failed; wall time per run %.1f s (start → done) → %d runs in "
        "10 minutes\n",
        runs.size(), failed, per_run, static_cast<int>(600 / std::max(per_run, 1e-3)));
    print_param_table("Against the hidden truth, " + top_label, top);
    if (!base[0].err.empty())
      print_param_table("Against the hidden truth, baseline_tof_only", base);
    else
      std::printf("\n(no baseline_tof_only object in the result: today's TOF routine)\n");
    print_holdout_table(
        "Held-out poses (normal incidence at the focus, " + std::to_string(args.holdout) +
            " per seed, over the board less 40 mm): the true beam vs the commanded spot",
        runs);
    std::fflush(stdout);
  }
  return 0;
}
