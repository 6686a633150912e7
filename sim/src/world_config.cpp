#include "tfcal/sim/world_config.hpp"

#include <toml++/toml.h>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace tfcal::sim {
namespace {

// A strict reader: every key read is remembered; keys left over are errors (typos surface).
class Reader {
 public:
  Reader(const toml::table& root, std::string file) : root_(root), file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& key, const std::string& why) const {
    throw WorldConfigError(file_ + ": key '" + key + "': " + why);
  }

  const toml::node* find(const std::string& key) {
    used_.insert(key);
    return root_.at_path(key).node();
  }

  double number(const std::string& key, double def, double lo, double hi) {
    const toml::node* n = find(key);
    if (!n) return def;
    double v = 0;
    if (auto i = n->value_exact<std::int64_t>())
      v = static_cast<double>(*i);
    else if (auto d = n->value_exact<double>())
      v = *d;
    else
      fail(key, "expected a number");
    if (!std::isfinite(v) || v < lo || v > hi)
      fail(key, "value " + std::to_string(v) + " outside " + std::to_string(lo) + " .. " +
                    std::to_string(hi));
    return v;
  }
  std::optional<double> opt_number(const std::string& key, double lo, double hi) {
    if (!root_.at_path(key).node()) {
      used_.insert(key);
      return std::nullopt;
    }
    return number(key, 0, lo, hi);
  }
  int integer(const std::string& key, int def, int lo, int hi) {
    const toml::node* n = find(key);
    if (!n) return def;
    auto i = n->value_exact<std::int64_t>();
    if (!i) fail(key, "expected an integer");
    if (*i < lo || *i > hi)
      fail(key, "value " + std::to_string(*i) + " outside " + std::to_string(lo) + " .. " +
                    std::to_string(hi));
    return static_cast<int>(*i);
  }
  bool boolean(const std::string& key, bool def) {
    const toml::node* n = find(key);
    if (!n) return def;
    auto b = n->value_exact<bool>();
    if (!b) fail(key, "expected true or false");
    return *b;
  }
  std::string string(const std::string& key, const std::string& def) {
    const toml::node* n = find(key);
    if (!n) return def;
    auto s = n->value_exact<std::string>();
    if (!s) fail(key, "expected a string");
    return *s;
  }
  template <int N>
  Eigen::Matrix<double, N, 1> vector(const std::string& key,
                                     const Eigen::Matrix<double, N, 1>& def) {
    const toml::node* n = find(key);
    if (!n) return def;
    const toml::array* a = n->as_array();
    if (!a || a->size() != static_cast<std::size_t>(N))
      fail(key, "expected an array of " + std::to_string(N) + " numbers");
    Eigen::Matrix<double, N, 1> v;
    for (int i = 0; i < N; ++i) {
      const toml::node& e = *a->get(static_cast<std::size_t>(i));
      if (auto x = e.value<double>())
        v(i) = *x;
      else
        fail(key, "element " + std::to_string(i) + " is not a number");
      if (!std::isfinite(v(i))) fail(key, "element " + std::to_string(i) + " is not finite");
    }
    return v;
  }
  std::set<int> int_set(const std::string& key) {
    std::set<int> out;
    const toml::node* n = find(key);
    if (!n) return out;
    const toml::array* a = n->as_array();
    if (!a) fail(key, "expected an array of integers");
    for (const auto& e : *a) {
      auto i = e.value_exact<std::int64_t>();
      if (!i || *i < 1) fail(key, "expected positive integers (1-based counts)");
      out.insert(static_cast<int>(*i));
    }
    return out;
  }

  void check_unused() const {
    std::vector<std::string> leftovers;
    collect("", root_, leftovers);
    if (!leftovers.empty()) fail(leftovers.front(), "unknown key (typo?)");
  }

 private:
  void collect(const std::string& prefix, const toml::table& t,
               std::vector<std::string>& out) const {
    for (const auto& [k, v] : t) {
      const std::string key =
          prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (const toml::table* sub = v.as_table())
        collect(key, *sub, out);
      else if (!used_.contains(key))
        out.push_back(key);
    }
  }
  const toml::table& root_;
  std::string file_;
  std::set<std::string> used_;
};

}  // namespace

WorldConfig parse_world_config(const std::string& text, const std::filesystem::path& origin) {
  toml::table root;
  try {
    root = toml::parse(text, origin.string());
  } catch (const toml::parse_error& e) {
    std::ostringstream os;
    os << origin.string() << ":" << e.source().begin.line << ": TOML syntax: " << e.description();
    throw WorldConfigError(os.str());
  }
  Reader r(root, origin.string());
  WorldConfig w;
  w.seed = static_cast<std::uint64_t>(r.integer("seed", 1, 0, 2147483647));

  w.true_tool.tcp_mm = r.vector<3>("tool.tcp_mm", w.true_tool.tcp_mm);
  const Eigen::Vector3d axis = r.vector<3>("tool.axis", w.true_tool.axis);
  if (axis.norm() < 1e-9) r.fail("tool.axis", "the axis is zero");
  w.true_tool.axis = axis.normalized();

  const Eigen::Vector4d plane = r.vector<4>("reflector.plane", Eigen::Vector4d(0, 0, 1, 600));
  if (plane.head<3>().norm() < 1e-9) r.fail("reflector.plane", "the normal is zero");
  w.reflector.plane = {plane.head<3>(), plane(3)};
  w.reflector.board_centre_mm =
      r.vector<3>("reflector.board_centre_mm", w.reflector.board_centre_mm);
  w.reflector.board_x_axis = r.vector<3>("reflector.board_x_axis", w.reflector.board_x_axis);
  const Eigen::Vector2d size = r.vector<2>("reflector.board_size_mm", Eigen::Vector2d(300, 200));
  if (size.minCoeff() <= 0) r.fail("reflector.board_size_mm", "sizes must be > 0");
  w.reflector.board_width_mm = size(0);
  w.reflector.board_height_mm = size(1);

  w.water_temperature_c = r.number("water.temperature_c", 20.0, 0.0, 95.0);

  w.transducer.frequency_mhz = r.number("transducer.frequency_mhz", 25.0, 0.5, 100.0);
  w.transducer.fractional_bandwidth = r.number("transducer.fractional_bandwidth", 0.6, 0.05, 2.0);
  w.transducer.element_diameter_mm = r.number("transducer.element_diameter_mm", 6.35, 0.5, 50.0);
  // Absent: a flat piston. Focused: F longer than a few element diameters (the paraxial model).
  w.transducer.focal_length_mm = r.opt_number("transducer.focal_length_mm", 5.0, 10000.0);

  w.echo.amplitude_v = r.number("echo.amplitude_v", 0.5, 0.0, 100.0);
  w.echo.second_bounce_ratio = r.number("echo.second_bounce_ratio", 0.3, 0.0, 1.0);
  w.echo.electronic_delay_us = r.number("echo.electronic_delay_us", 0.0, -10.0, 100.0);
  w.echo.detection_floor_v = r.number("echo.detection_floor_v", 0.0, 0.0, 10.0);
  w.echo.amplitude_jitter = r.number("echo.amplitude_jitter", 0.01, 0.0, 0.5);

  auto& dz = w.digitizer;
  dz.sample_rate_msps = r.number("digitizer.sample_rate_msps", 100.0, 1.0, 10000.0);
  dz.points = static_cast<std::size_t>(r.integer("digitizer.points", 16384, 16, 1 << 22));
  dz.start_us = r.number("digitizer.start_us", 0.0, -1000.0, 100000.0);
  dz.noise_v = r.number("digitizer.noise_v", 0.002, 0.0, 10.0);
  dz.averages = r.integer("digitizer.averages", 1, 1, 65536);
  dz.initial_bang_v = r.number("digitizer.initial_bang_v", 1.0, 0.0, 100.0);
  w.digitizer_full_scale_v = r.number("digitizer.full_scale_v", 2.0, 1e-3, 100.0);
  dz.pulse.centre_frequency_mhz = w.transducer.frequency_mhz;
  dz.pulse.fractional_bandwidth = w.transducer.fractional_bandwidth;
  // [pulse]: the rest of the pulse chain (sim/echo.hpp, docs/simcell.md "The pulse").
  dz.pulse.excitation_width_ns = r.number("pulse.excitation_width_ns", 0.0, 0.0, 1000.0);
  dz.pulse.receiver_highpass_mhz = r.number("pulse.receiver_highpass_mhz", 1.0, 0.0, 100.0);
  dz.pulse.receiver_lowpass_mhz = r.number("pulse.receiver_lowpass_mhz", 35.0, 0.0, 1000.0);
  dz.pulse.water_attenuation_db_per_cm_mhz2 =
      r.number("pulse.water_attenuation_db_per_cm_mhz2", 2.17e-3, 0.0, 1.0);

  auto& arm = w.arm;
  arm.seed = w.seed;
  arm.dh_length_sigma_mm = r.number("robot.dh_length_sigma_mm", 0.1, 0.0, 10.0);
  arm.dh_angle_sigma_deg = r.number("robot.dh_angle_sigma_deg", 0.01, 0.0, 1.0);
  arm.repeatability_mm = r.number("robot.repeatability_mm", 0.011, 0.0, 1.0);
  arm.repeatability_rad = r.number("robot.repeatability_urad", 25.0, 0.0, 10000.0) * 1e-6;
  using Vector6d = Eigen::Matrix<double, 6, 1>;
  Vector6d speeds = Eigen::Map<const Vector6d>(arm.max_joint_speed_deg_s.data());
  speeds = r.vector<6>("robot.max_joint_speed_deg_s", speeds);
  if (speeds.minCoeff() < 1.0 || speeds.maxCoeff() > 2000.0)
    r.fail("robot.max_joint_speed_deg_s", "each speed must be 1 .. 2000 °/s");
  for (int i = 0; i < 6; ++i) arm.max_joint_speed_deg_s[static_cast<std::size_t>(i)] = speeds(i);
  Vector6d accels = Eigen::Map<const Vector6d>(arm.max_joint_accel_deg_s2.data());
  accels = r.vector<6>("robot.max_joint_accel_deg_s2", accels);
  if (accels.minCoeff() < 1.0 || accels.maxCoeff() > 100000.0)
    r.fail("robot.max_joint_accel_deg_s2", "each acceleration must be 1 .. 100000 °/s²");
  for (int i = 0; i < 6; ++i) arm.max_joint_accel_deg_s2[static_cast<std::size_t>(i)] = accels(i);
  arm.encoder_noise_deg = r.number("robot.encoder_noise_deg", arm.encoder_noise_deg, 0.0, 0.1);
  Vector6d home_deg;
  for (int i = 0; i < 6; ++i)
    home_deg(i) = arm.home_rad[static_cast<std::size_t>(i)] * core::kRadToDeg;
  home_deg = r.vector<6>("robot.home_deg", home_deg);
  for (int i = 0; i < 6; ++i) {
    const auto k = static_cast<std::size_t>(i);
    arm.home_rad[k] = home_deg(i) * core::kDegToRad;
    const auto& lim = arm.nominal.limits[k];
    if (arm.home_rad[k] < lim.min_rad - 1e-12 || arm.home_rad[k] > lim.max_rad + 1e-12)
      r.fail("robot.home_deg", "J" + std::to_string(i + 1) + " = " + std::to_string(home_deg(i)) +
                                   "° is outside its range " +
                                   std::to_string(lim.min_rad * core::kRadToDeg) + " .. " +
                                   std::to_string(lim.max_rad * core::kRadToDeg) + "°");
  }
  arm.time_scale = r.number("robot.time_scale", 1.0, 0.0, 100.0);
  w.controller.powered = r.boolean("robot.powered", true);
  w.controller.working_mode = static_cast<std::uint16_t>(r.integer("robot.working_mode", 4, 0, 4));

  w.modbus.address = r.string("ports.address", "127.0.0.1");
  w.modbus.port = r.integer("ports.modbus", 5020, 0, 65535);
  w.scpi_port = r.integer("ports.scpi", 5025, 0, 65535);

  w.pulser_table = r.string("pulser.table", "pulser_5077pr.toml");
  if (!w.pulser_table.empty() && std::filesystem::path(w.pulser_table).is_relative())
    w.pulser_table = (origin.parent_path() / w.pulser_table).string();
  w.pulser_link = r.string("pulser.link", "");
  w.initial_gain_db = r.number("pulser.initial_gain_db", 20.0, -40.0, 100.0);

  auto& mf = w.modbus.faults;
  if (auto v = r.opt_number("faults.modbus.drop_after_requests", 1, 1e9))
    mf.drop_after_requests = static_cast<int>(*v);
  mf.drop_at_s = r.opt_number("faults.modbus.drop_at_s", 0, 1e6);
  if (auto v = r.opt_number("faults.modbus.stall_after_requests", 0, 1e9))
    mf.stall_after_requests = static_cast<int>(*v);
  mf.stall_for = std::chrono::milliseconds(r.integer("faults.modbus.stall_ms", 2000, 0, 600000));
  auto& cf = w.controller.faults;
  cf.refuse_moves = r.int_set("faults.robot.refuse_moves");
  cf.estop_during_move = r.int_set("faults.robot.estop_during_move");
  cf.freeze_heartbeat_after_s = r.opt_number("faults.robot.freeze_heartbeat_after_s", 0, 1e6);
  auto& df = w.digitizer_faults;
  df.drop_echo_at = r.int_set("faults.digitizer.drop_echo_at");
  df.spurious_echo_at = r.int_set("faults.digitizer.spurious_echo_at");
  df.spurious_echo_ratio = r.number("faults.digitizer.spurious_echo_ratio", 0.1, 0.0, 10.0);
  df.stall = r.boolean("faults.digitizer.stall", false);
  w.pulser_faults.garble = r.boolean("faults.pulser.garble", false);
  w.pulser_faults.drop = r.boolean("faults.pulser.drop", false);
  w.pulser_faults.error = r.boolean("faults.pulser.error", false);

  r.check_unused();
  return w;
}

WorldConfig load_world_config(const std::filesystem::path& file) {
  std::ifstream in(file);
  if (!in) throw WorldConfigError(file.string() + ": cannot open the world file");
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_world_config(ss.str(), file);
}

}  // namespace tfcal::sim
