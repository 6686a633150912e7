// tfcald end to end: the real tfcald and tfcal-simcell processes on ephemeral ports, driven only
// through docs/protocol.md by a plain TCP client. A full run; SIGKILL mid-run loses no stored
// record and RESUME completes the run with exactly N records; SIGTERM mid-run stops cleanly.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>

#include <algorithm>
#include <cstring>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "line_client.hpp"
#include "process.hpp"

namespace {

using namespace std::chrono_literals;
using nlohmann::json;
using tfcal::test::LineClient;
using tfcal::test::Process;
namespace fs = std::filesystem;

const fs::path kSource = TFCAL_SOURCE_DIR;

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Replaces KEY's value inside [SECTION] of TOML text (the key must be there).
std::string set_key(const std::string& text, const std::string& section, const std::string& key,
                    const std::string& value) {
  std::istringstream in(text);
  std::ostringstream out;
  std::string line, current;
  bool done = false;
  while (std::getline(in, line)) {
    if (!line.empty() && line[0] == '[') current = line.substr(0, line.find(']') + 1);
    if (!done && current == "[" + section + "]" && line.rfind(key + " ", 0) == 0 &&
        line.find('=') != std::string::npos) {
      line = key + " = " + value;
      done = true;
    }
    out << line << '\n';
  }
  EXPECT_TRUE(done) << section << "." << key;
  return out.str();
}

std::string quoted(const fs::path& p) {
  return "\"" + p.string() + "\"";
}

json ok(const std::string& line) {
  EXPECT_EQ(line.rfind("OK ", 0), 0u) << line;
  if (line.rfind("OK ", 0) != 0) return json::object();
  return json::parse(line.substr(3));
}

class DaemonE2E : public ::testing::Test {
 protected:
  void SetUp() override {
    dir = fs::temp_directory_path() /
          ("tfcald-e2e-" + std::to_string(::getpid()) + "-" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir);
    fs::create_directories(dir);
    auto world = slurp(kSource / "config/simcell.toml");
    world = set_key(world, "pulser", "table", quoted(kSource / "config/pulser_5077pr.toml"));
    world = set_key(world, "pulser", "link", quoted(dir / "pulser"));
    world = set_key(world, "robot", "time_scale", "0.02");
    std::ofstream(dir / "world.toml") << world;
    sim = std::make_unique<Process>(
        std::vector<std::string>{TFCAL_SIMCELL_EXE, "--world", (dir / "world.toml").string(),
                                 "--modbus-port", "0", "--scpi-port", "0", "--truth",
                                 (dir / "truth.json").string()},
        (dir / "simcell.log").string());
    const auto ready = sim->wait_line("ready ", 90s);  // generous: sanitizer builds under load
    ASSERT_TRUE(ready) << slurp(dir / "simcell.log");
    const auto field = [&](const std::string& k) {
      const auto p = ready->find(k + "=");
      return ready->substr(p + k.size() + 1, ready->find(' ', p) - p - k.size() - 1);
    };
    auto cfg = slurp(kSource / "config/tfcald-sim.toml");
    cfg = set_key(cfg, "robot", "port", field("modbus"));
    cfg = set_key(cfg, "digitizer", "port", field("scpi"));
    cfg = set_key(cfg, "pulser", "config_file", quoted(kSource / "config/pulser_5077pr.toml"));
    cfg = set_key(cfg, "pulser", "device_override", quoted(dir / "pulser"));
    cfg = set_key(cfg, "store", "database", quoted(dir / "tfcal.db"));
    cfg = set_key(cfg, "server", "port", "0");
    cfg = set_key(cfg, "verify", "points", "5");
    // These tests are about the protocol, crashes and restarts, on the paper's TOF routine; the
    // fused routine's run is tested in-process (test_engine.cpp) and by scripts/run-example.sh.
    cfg = set_key(cfg, "acquisition", "routine", "\"tof\"");
    std::ofstream(dir / "tfcald.toml") << cfg;
    start_daemon();
  }

  void TearDown() override {
    daemon.reset();
    sim.reset();
    if (!HasFailure()) fs::remove_all(dir);
  }

  void start_daemon() {
    daemon = std::make_unique<Process>(
        std::vector<std::string>{TFCALD_EXE, "--config", (dir / "tfcald.toml").string()},
        (dir / "tfcald.log").string());
    const auto ready = daemon->wait_line("tfcald ready port=", 90s);
    ASSERT_TRUE(ready) << slurp(dir / "tfcald.log");
    port = static_cast<std::uint16_t>(std::stoi(ready->substr(18)));
  }

  /// Polls STATUS until `pred` holds (or the timeout); returns the last status.
  template <class Pred>
  json wait_status(LineClient& c, Pred pred, std::chrono::seconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    json s;
    while (std::chrono::steady_clock::now() < end) {
      s = ok(c.request("STATUS"));
      if (pred(s)) return s;
      std::this_thread::sleep_for(50ms);
    }
    ADD_FAILURE() << "timed out; last status " << s.dump() << "\n" << slurp(dir / "tfcald.log");
    return s;
  }

  static bool terminal(const json& s) {
    const auto st = s.value("state", "");
    return st == "done" || st == "failed" || st == "aborted" || st == "interrupted";
  }

  /// The run's stored records' point indexes (RECORDS holds the acquisition records only).
  std::vector<int> acquisition_points(LineClient& c, const std::string& run) {
    const auto r = ok(c.request("RECORDS " + run));
    std::vector<int> pts;
    for (const auto& rec : r.value("records", json::array())) {
      pts.push_back(rec.value("point", -1));
    }
    return pts;
  }

  fs::path dir;
  std::unique_ptr<Process> sim, daemon;
  std::uint16_t port = 0;
};

TEST_F(DaemonE2E, PlainClientRunsACalibrationByTheProtocolAlone) {
  LineClient c(port, "127.0.0.1", 10000ms);
  const auto hello = ok(c.request("HELLO"));
  EXPECT_EQ(hello["protocol"], 1);
  EXPECT_EQ(hello["control"], true);
  const auto started = ok(c.request("START points=20"));
  const std::string run = started.value("run_id", "");
  ASSERT_FALSE(run.empty());
  EXPECT_EQ(c.request("START").rfind("ERR busy", 0), 0u);  // one run at a time
  const auto s = wait_status(c, terminal, 120s);
  ASSERT_EQ(s["state"], "done") << s.dump() << slurp(dir / "tfcald.log");
  EXPECT_EQ(s["points_done"], 20);
  const auto pts = acquisition_points(c, run);
  EXPECT_EQ(pts.size(), 20u);
  const auto r = ok(c.request("RESULT " + run));
  EXPECT_EQ(r["run_id"], run);
  ASSERT_TRUE(r.contains("tcp_mm")) << r.dump();
  // Against the simulated cell's hidden truth (tfcal-simcell --truth). The bound allows the
  // reported σ and the arm's absolute-accuracy error (true D–H ≠ nominal, ~0.4 mm).
  const auto truth = json::parse(slurp(dir / "truth.json"));
  for (std::size_t i = 0; i < 3; ++i) {
    const double err = r["tcp_mm"][i].get<double>() - truth["tcp_mm"][i].get<double>();
    const double sigma = r["tcp_sigma_mm"][i].get<double>();
    EXPECT_LT(std::abs(err), 4 * sigma + 1.0)
        << "tcp " << i << " err " << err << " sigma " << sigma;
  }
  EXPECT_TRUE(r.contains("figure8"));
  EXPECT_TRUE(r.contains("verification"));
  const auto h = ok(c.request("HISTORY 5"));
  EXPECT_NE(h.dump().find(run), std::string::npos) << h.dump();
  EXPECT_EQ(ok(c.request("QUIT"))["bye"], true);
}

TEST_F(DaemonE2E, SigkillMidRunLosesNothingAndResumeCompletesExactlyN) {
  constexpr int kN = 30;
  std::string run;
  int done_before = 0;
  {
    LineClient c(port, "127.0.0.1", 10000ms);
    run = ok(c.request("START points=" + std::to_string(kN))).value("run_id", "");
    ASSERT_FALSE(run.empty());
    const auto s = wait_status(
        c, [](const json& j) { return j.value("points_done", 0) >= 8 || terminal(j); }, 120s);
    ASSERT_EQ(s["state"], "acquiring") << s.dump();
    done_before = s.value("points_done", 0);
    daemon->kill(SIGKILL);
    ASSERT_EQ(daemon->wait_exit(10s), 128 + SIGKILL);
  }
  start_daemon();
  LineClient c(port, "127.0.0.1", 10000ms);
  const auto h = ok(c.request("HISTORY 1"));
  EXPECT_NE(h.dump().find("interrupted"), std::string::npos) << h.dump();
  const auto kept = acquisition_points(c, run);
  EXPECT_GE(static_cast<int>(kept.size()), done_before);  // every record STATUS had counted
  ASSERT_EQ(ok(c.request("RESUME " + run))["run_id"], run);
  const auto s = wait_status(c, terminal, 120s);
  ASSERT_EQ(s["state"], "done") << s.dump();
  const auto pts = acquisition_points(c, run);
  EXPECT_EQ(pts.size(), static_cast<std::size_t>(kN));
  const std::set<int> unique(pts.begin(), pts.end());
  EXPECT_EQ(unique.size(), pts.size()) << "a point was measured twice";
  EXPECT_EQ(*unique.begin(), 0);
  EXPECT_EQ(*unique.rbegin(), kN - 1);
  EXPECT_TRUE(ok(c.request("RESULT " + run)).contains("tcp_mm"));
}

TEST_F(DaemonE2E, SigtermMidRunStopsCleanlyAndTheRunIsResumable) {
  std::string run;
  {
    LineClient c(port, "127.0.0.1", 10000ms);
    run = ok(c.request("START points=20")).value("run_id", "");
    const auto s = wait_status(
        c, [](const json& j) { return j.value("points_done", 0) >= 3 || terminal(j); }, 120s);
    ASSERT_EQ(s["state"], "acquiring");
    daemon->kill(SIGTERM);
    EXPECT_EQ(daemon->wait_exit(20s), 0) << slurp(dir / "tfcald.log");
  }
  EXPECT_NE(slurp(dir / "tfcald.log").find("SIGTERM: stopping"), std::string::npos);
  start_daemon();
  LineClient c(port, "127.0.0.1", 10000ms);
  const auto h = ok(c.request("HISTORY 1"));
  EXPECT_NE(h.dump().find("interrupted"), std::string::npos) << h.dump();
}

// Under systemd: READY=1 once serving, WATCHDOG=1 at half of WATCHDOG_USEC, STOPPING=1 on
// SIGTERM, all as datagrams to $NOTIFY_SOCKET; log lines carry sd-daemon "<N>" priorities when
// $JOURNAL_STREAM names our stderr.
TEST_F(DaemonE2E, SystemdNotifyAndJournalPriorities) {
  const auto sock_path = dir / "notify.sock";
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, sock_path.c_str(), sizeof(addr.sun_path) - 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  const auto receive = [fd] {
    char b[512];
    const auto n = ::recv(fd, b, sizeof b, 0);
    return n > 0 ? std::string(b, static_cast<std::size_t>(n)) : std::string("<timeout>");
  };
  auto cfg = set_key(slurp(dir / "tfcald.toml"), "store", "database", quoted(dir / "second.db"));
  std::ofstream(dir / "second.toml") << cfg;
  const auto log = dir / "journal.log";
  std::ofstream(log).close();
  struct stat st {};
  ASSERT_EQ(::stat(log.c_str(), &st), 0);
  ::setenv("NOTIFY_SOCKET", sock_path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "200000", 1);
  ::setenv("JOURNAL_STREAM", (std::to_string(st.st_dev) + ":" + std::to_string(st.st_ino)).c_str(),
           1);
  Process p({TFCALD_EXE, "--config", (dir / "second.toml").string()}, log.string());
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ::unsetenv("JOURNAL_STREAM");
  ASSERT_TRUE(p.wait_line("tfcald ready", 90s));
  std::vector<std::string> got;
  for (int i = 0; i < 4; ++i) got.push_back(receive());
  EXPECT_EQ(std::count(got.begin(), got.end(), "WATCHDOG=1"), 3) << got[0] << got[1];
  EXPECT_NE(std::find_if(got.begin(), got.end(),
                         [](const std::string& g) { return g.rfind("READY=1\n", 0) == 0; }),
            got.end());
  p.kill(SIGTERM);
  std::string stopping;
  for (int i = 0; i < 10 && stopping != "STOPPING=1"; ++i) stopping = receive();
  EXPECT_EQ(stopping, "STOPPING=1");
  EXPECT_EQ(p.wait_exit(20s), 0);
  ::close(fd);
  const auto text = slurp(log);
  EXPECT_NE(text.find("<6>main: tfcald "), std::string::npos) << text;
  EXPECT_NE(text.find("<6>protocol: listening on"), std::string::npos) << text;
}

TEST_F(DaemonE2E, BadConfigExitsTwoNamingFileAndKey) {
  std::ofstream(dir / "bad.toml") << slurp(dir / "tfcald.toml") << "\n[robot2]\nport = 1\n";
  Process p({TFCALD_EXE, "--config", (dir / "bad.toml").string()}, (dir / "bad.log").string());
  EXPECT_EQ(p.wait_exit(20s), 2);
  const auto log = slurp(dir / "bad.log");
  EXPECT_NE(log.find((dir / "bad.toml").string() + ": robot2: unknown key"), std::string::npos)
      << log;
  Process check({TFCALD_EXE, "--config", (dir / "tfcald.toml").string(), "--check"});
  EXPECT_EQ(check.wait_exit(20s), 0);
}

}  // namespace
