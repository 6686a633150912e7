// The accuracy study on the simulated cell (docs/accuracy.md, issue 10's "Measured, side by side"):
// per seed, an in-process simulated cell (tfcal-simcell's world with the paper's probe, its hidden
// true tool drawn per seed) and an in-process tfcald Engine with config/tfcald-sim.toml, one
// calibration run to done, the result JSON (engine.result) scored against the hidden truth.
//
//   tfcal_cell_study [SEEDS] [MODES] [--routine NAME] [--points N] [--time-scale S] [--holdout N]
//     SEEDS   number of seeds (default 20); seed k = 1..SEEDS
//     MODES   letters (default "abc"):
//       a  arm kinematic errors OFF (D–H σ 0; repeatability 0.011 mm / 25 µrad and 1 % amplitude
//          jitter on): per parameter RMS error vs truth, mean reported σ, truth within 3σ (per
//          parameter, the axis as a 2-dof test, and all of TCP x, y, z and the axis jointly), the
//          Cramér–Rao bound of the run's own records at the hidden truth, for the result's top
//          level and for its "baseline_tof_only" object
//       b  arm kinematic errors ON (the world's default D–H σ): the same tables (the "truth" is
//          then only the world's tool, not the best tool for this arm), and the error of the
//          predicted beam spot and direction on the board over held-out poses (normal incidence at
//          the focus, spread over the calibrated region) for the nominal, the TOF-only and the
//          result's tool, and the arm's share (the true tool on the same commanded poses)
//       c  the paper's routine: routine "tof", 100 points, arm errors off (as a), same tables
//       d  the paper's routine with the arm's kinematic errors on (as b)
//     --routine NAME  the [acquisition] routine of modes a and b (default "fused"), written over
//                     the config's `routine = ...` line
//     --points N      acquisition.points for modes a and b (default: the config's, 100; the fused
//                     routine takes its own [fused] tof_points)
//     --time-scale S  the simulated arm's motion time × S (default 0.01)
//     --holdout N     held-out poses per seed (default 50)
//     --problems DIR  write each run's problem file to DIR/<mode><seed>.problem (also of failed
//                     runs; `tfcal solve --problem FILE` replays the daemon's solve)
// Prints markdown tables, and per run its records of each kind and its wall time.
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
#include "tfcal/core/fused_plan.hpp"
#include "tfcal/core/kinematics.hpp"
#include "tfcal/core/pose.hpp"
#include "tfcal/core/problem.hpp"
#include "tfcal/daemon/config.hpp"
#include "tfcal/daemon/engine.hpp"
#include "tfcal/daemon/logging.hpp"
#include "tfcal/drivers/pulser.hpp"
#include "tfcal/proto/problem.hpp"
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
  std::string problems_dir;  ///< --problems DIR: each run's problem file (replay: tfcal solve)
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
  /// Cramér–Rao bounds at the hidden truth (core::fused_information with the problem file's noise
  /// model) of the run's own records: its TOF records alone (the bound of the TOF-only estimate)
  /// and all its fused records (TOF + peak-ups + edge crossings, edge lines from the world's board
  /// as nuisance parameters, the plane offset fixed). Null when the run has no such records.
  std::optional<core::ToolSigma> tof_crlb, fused_crlb;
  std::string crlb_error;  ///< why a bound is missing ("" when none is)
  /// Raw records stored per kind (tof, peakup, edge samples), and the records in the fused solve.
  int raw_tof = 0, raw_peakup = 0, raw_edge = 0;
  std::string solve_records;  ///< "15 TOF + 3 peak-ups + 8 crossings", or ""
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
/// seed, points and routine.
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
  t = set_key(t, "acquisition", "routine", "\"" + mode.routine + "\"");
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

/// The Cramér–Rao bounds of the run's records at the hidden truth (RunOutcome::tof_crlb,
/// fused_crlb): the run's problem file as the daemon solved it (proto::parse_problem,
/// core::to_fused_problem: the same peak-up and edge fits), the state = the true tool, the world's
/// plane offset (fixed) and the world's board edges (core::board_edges numbering, matched by
/// conversion.edge_ids): outward·X + offset = 0 on the edge.
void crlb(const daemon::Engine& engine, const std::string& id, const sim::World& world,
          RunOutcome& out) {
  const auto text = engine.problem_file(id);
  if (!text) {
    out.crlb_error = "problem_file: " + text.error().message;
    return;
  }
  const auto file = proto::parse_problem(*text);
  if (!file) {
    out.crlb_error = "parse_problem: " + file.error().to_string();
    return;
  }
  auto conv = core::to_fused_problem(*file);
  if (!conv) {
    out.crlb_error = "to_fused_problem: " + conv.error().message();
    return;
  }
  const auto& r = world.config().reflector;
  core::FusedProblem fp = conv->problem;
  fp.plane = r.plane;
  fp.estimate_plane_offset = false;
  core::FusedState truth;
  truth.tool = out.truth;
  truth.plane_d_mm = r.plane.d / r.plane.normal.norm();
  const core::Board board{r.plane, r.board_centre_mm, r.board_x_axis, r.board_width_mm,
                          r.board_height_mm};
  const auto edges = core::board_edges(board);
  for (const std::size_t k : conv->edge_ids) {
    const core::BoardEdge& e = edges.at(k);
    truth.edge_lines.push_back({e.outward, -e.outward.dot(e.point_mm)});
  }
  auto bound = [&](const core::FusedProblem& p,
                   const core::FusedState& s) -> std::optional<core::ToolSigma> {
    auto info = core::fused_information(p, s);
    if (!info) {
      out.crlb_error = "fused_information: " + info.error().message();
      return std::nullopt;
    }
    const Eigen::Matrix<double, 5, 5> c = info->covariance.topLeftCorner<5, 5>();
    return core::tool_sigma(c, out.truth);
  };
  if (!fp.peakups.empty() || !fp.edges.empty()) out.fused_crlb = bound(fp, truth);
  if (fp.tof.size() >= 6) {
    core::FusedProblem tof_only = fp;
    tof_only.peakups.clear();
    tof_only.edges.clear();
    core::FusedState s = truth;
    s.edge_lines.clear();
    out.tof_crlb = bound(tof_only, s);
  }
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
  if (!args.problems_dir.empty()) {
    if (auto text = engine.problem_file(*id)) {
      fs::create_directories(args.problems_dir);
      std::ofstream(fs::path(args.problems_dir) /
                    (std::string(1, mode.letter) + std::to_string(seed) + ".problem"))
          << *text;
    }
  }
  if (auto recs = engine.records(*id)) {
    for (const json& r : recs->at("records")) {
      const std::string kind = r.value("kind", std::string("tof"));
      (kind == "peakup" ? out.raw_peakup : kind == "edge" ? out.raw_edge : out.raw_tof) += 1;
    }
  }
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
  if (out.result.contains("fused") && out.result["fused"].contains("records")) {
    const json& n = out.result["fused"]["records"];
    out.solve_records = std::to_string(n.value("tof", 0)) + " TOF + " +
                        std::to_string(n.value("peakup", 0)) + " peak-ups + " +
                        std::to_string(n.value("edge", 0)) + " crossings";
    // Crossings whose fit reports σ = 0 or > 1 mm: no real step in the scan (a fit that should
    // have been refused; σ 0 is an infinite weight in the solve).
    int suspect = 0;
    for (const json& e : out.result["fused"].value("edge_fits", json::array())) {
      const double sg = e.value("crossing_sigma_mm", 0.0);
      suspect += (!(sg > 0) || sg > 1.0) ? 1 : 0;
    }
    if (suspect > 0) out.solve_records += " (" + std::to_string(suspect) + " with σ 0 or > 1 mm)";
  }
  crlb(engine, *id, *cell.world, out);
  return out;
}

// ---------------------------------------------------------------------------------------------
// Tables.
struct ParamStats {
  std::vector<double> err, sigma, crlb;
  std::vector<int> inside;  ///< per run: |error| ≤ 3σ (1/0), or −1 without a σ
};

/// The 3σ region of a 2-dof Gaussian: χ²₂ ≤ −2 ln(1 − 0.9973) = 11.83 (the same 99.73 % as ±3σ
/// in one dimension).
constexpr double kChi2TwoDof3Sigma = 11.829;

struct Table {
  std::vector<ParamStats> p = std::vector<ParamStats>(6);
  int runs = 0;
  int axis_inside = 0;   ///< axis error inside the 2-dof 3σ region of its reported covariance
  int joint_inside = 0;  ///< TCP x, y, z each within 3σ and the axis inside its 2-dof region
};

/// Per-parameter errors of one result object (top level or baseline_tof_only) vs the truth.
/// `crlb`: the bound of the same records, or null.
void accumulate(const json& r, const core::ToolFrame& truth, Table& t,
                const std::optional<core::ToolSigma>& crlb) {
  auto& p = t.p;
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
  auto add = [](ParamStats& ps, double err, double sigma) {
    ps.err.push_back(err);
    ps.sigma.push_back(sigma);
    ps.inside.push_back(std::isfinite(sigma) ? (std::abs(err) <= 3 * sigma ? 1 : 0) : -1);
  };
  bool joint = true;
  for (int i = 0; i < 3; ++i) {
    add(p[static_cast<std::size_t>(i)], e(i),
        r.at("tcp_sigma_mm").at(static_cast<std::size_t>(i)).get<double>());
    joint = joint && p[static_cast<std::size_t>(i)].inside.back() == 1;
  }
  // Lateral (⟂ the true axis, norm) and axial (along it): σ from the fused keys when present.
  double lat_sigma = std::nan("");
  if (r.contains("tcp_lateral_sigma_mm")) {
    const auto& l = r["tcp_lateral_sigma_mm"];
    lat_sigma = std::hypot(l.at(0).get<double>(), l.at(1).get<double>());
  }
  add(p[3], lateral.norm(), lat_sigma);
  add(p[4], e.dot(a),
      r.contains("tcp_axial_sigma_mm") ? r["tcp_axial_sigma_mm"].get<double>() : std::nan(""));
  const double angle =
      std::acos(std::clamp(est.axis.dot(truth.axis.normalized()), -1.0, 1.0)) * core::kRadToDeg;
  add(p[5], angle, r.at("axis_sigma_deg").get<double>());
  // The axis as a 2-dof test: the error (estimate − truth, in the flange frame) on the reported
  // principal directions, each over its principal σ.
  const Eigen::Vector3d da = (est.axis - a) * core::kRadToDeg;
  double m2 = 0;
  for (std::size_t k = 0; k < 2; ++k) {
    Eigen::Vector3d dir;
    for (std::size_t i = 0; i < 3; ++i)
      dir(static_cast<int>(i)) = r.at("axis_principal_directions").at(k).at(i).get<double>();
    const double sg = r.at("axis_sigma_principal_deg").at(k).get<double>();
    const double c = da.dot(dir.normalized()) / sg;
    m2 += c * c;
  }
  const bool axis_in = m2 <= kChi2TwoDof3Sigma;
  ++t.runs;
  t.axis_inside += axis_in ? 1 : 0;
  t.joint_inside += (joint && axis_in) ? 1 : 0;
}

void print_param_table(const std::string& title, const Table& t) {
  const auto& p = t.p;
  static const char* names[] = {"TCP x [mm]",     "TCP y [mm]",
                                "TCP z [mm]",     "TCP lateral, norm ⟂ axis [mm]",
                                "TCP axial [mm]", "axis angle [°]"};
  std::printf("\n%s (%zu runs)\n\n", title.c_str(), p[0].err.size());
  const bool bound = !p[0].crlb.empty();
  std::printf(
      "| parameter | RMS error | mean reported σ | truth within 3σ |%s\n|---|---|---|---|%s\n",
      bound ? " CRLB, same records (mean) |" : "", bound ? "---|" : "");
  for (std::size_t k = 0; k < p.size(); ++k) {
    double s2 = 0, sig = 0;
    int inside = 0, with_sigma = 0;
    for (std::size_t i = 0; i < p[k].err.size(); ++i) {
      s2 += p[k].err[i] * p[k].err[i];
      if (p[k].inside[i] >= 0) {
        sig += p[k].sigma[i];
        ++with_sigma;
        // Lateral: a 2-D norm vs the hypot of the two σ; axis angle vs its total σ (as reported).
        inside += p[k].inside[i];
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
  std::printf("| axis, 2-dof (χ²₂ ≤ 11.83 on the reported principal σ) | | | %d/%d |%s\n",
              t.axis_inside, t.runs, bound ? " |" : "");
  std::printf("| jointly: TCP x, y, z each ≤ 3σ and the axis 2-dof | | | %d/%d |%s\n",
              t.joint_inside, t.runs, bound ? " |" : "");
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
    else if (s == "--problems")
      a.problems_dir = next();
    else if (positional == 0 && !s.empty() && std::isdigit(static_cast<unsigned char>(s[0])))
      a.seeds = std::stoi(s), ++positional;
    else if (positional <= 1 && s.find_first_not_of("abcd") == std::string::npos)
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
      std::fprintf(
          stderr,
          "usage: tfcal_cell_study [SEEDS] [MODES=abc, of abcd] [--routine NAME] [--points N] "
          "[--time-scale S] [--holdout N] [--problems DIR]\n");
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
    if (m == 'd')
      modes.push_back(
          {'d', "the paper's routine (TOF, 100 points), arm errors ON", true, "tof", 100});
  }
  std::printf(
      "# tfcal_cell_study: %d seeds, modes %s, routine %s, time_scale %g, %d held-out poses\n",
      args.seeds, args.modes.c_str(), args.routine.c_str(), args.time_scale, args.holdout);
  for (const Mode& mode : modes) {
    std::printf("\n## Mode %c: %s (routine %s%s)\n\n", mode.letter, mode.name.c_str(),
                mode.routine.c_str(),
                mode.points ? (", " + std::to_string(*mode.points) + " points").c_str() : "");
    std::printf(
        "| seed | outcome | wall time [s] | raw records tof / peakup / edge | in the fused "
        "solve | held-out spot RMS [mm]: nominal / TOF-only / result / true tool "
        "|\n|---|---|---|---|---|---|\n");
    std::fflush(stdout);
    std::vector<RunOutcome> runs;
    Table top, base;
    std::string top_label = "top level";
    double wall = 0;
    int failed = 0;
    std::vector<std::string> notes;
    for (int k = 1; k <= args.seeds; ++k) {
      RunOutcome r;
      try {
        r = run_one(mode, k, args);
      } catch (const std::exception& e) {
        r.error = e.what();
      }
      std::string spots;
      for (const auto& [label, h] : r.holdout) {
        char b[32];
        std::snprintf(b, sizeof b, "%s%.3f", spots.empty() ? "" : " / ", h.spot_rms_mm);
        spots += b;
      }
      std::printf("| %d | %s | %.1f | %d / %d / %d | %s | %s |\n", k,
                  r.ok ? "done" : ("FAILED: " + r.error).c_str(), r.wall_s, r.raw_tof, r.raw_peakup,
                  r.raw_edge, r.solve_records.empty() ? "—" : r.solve_records.c_str(),
                  spots.empty() ? "—" : spots.c_str());
      std::fflush(stdout);
      if (!r.crlb_error.empty())
        notes.push_back("seed " + std::to_string(k) + ": no CRLB: " + r.crlb_error);
      if (!r.ok) {
        ++failed;
        continue;
      }
      wall += r.wall_s;
      const std::string est = r.result.value("estimator", std::string("tof_only"));
      top_label = "top level (estimator " + est + ")";
      accumulate(r.result, r.truth, top, est == "tof_only" ? r.tof_crlb : r.fused_crlb);
      if (r.result.contains("baseline_tof_only") && r.result["baseline_tof_only"].is_object())
        accumulate(r.result["baseline_tof_only"], r.truth, base, r.tof_crlb);
      runs.push_back(std::move(r));
    }
    for (const auto& n : notes) std::printf("\nnote: %s\n", n.c_str());
    if (runs.empty()) continue;
    const double per_run = wall / static_cast<double>(runs.size());
    std::printf(
        "\nruns: %zu done, %d failed; wall time per run %.1f s (start → done, motion time × %g) "
        "→ %d runs in 10 minutes\n",
        runs.size(), failed, per_run, args.time_scale,
        static_cast<int>(600 / std::max(per_run, 1e-3)));
    print_param_table("Against the hidden truth, " + top_label, top);
    if (base.runs > 0)
      print_param_table("Against the hidden truth, baseline_tof_only", base);
    else
      std::printf("\n(no baseline_tof_only object in the result)\n");
    print_holdout_table(
        "Held-out poses (normal incidence at the focus, " + std::to_string(args.holdout) +
            " per seed, over the board less 40 mm): the true beam vs the commanded spot",
        runs);
    std::fflush(stdout);
  }
  return 0;
}
