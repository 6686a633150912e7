// `tfcal solve` on records with peak-up and edge samples (the fused solve beside the TOF-only
// baseline) and the shared human view of the combined result (`tfcal result` uses it too). The
// records come from the independent sample generator of tests/unit/core/fused_samples_synth.hpp.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "../core/fused_samples_synth.hpp"
#include "cli_test_support.hpp"
#include "client.hpp"
#include "result_view.hpp"
#include "tfcal/proto/problem.hpp"
#include "tfcal/proto/record.hpp"

namespace tfcal::cli {
namespace {

using nlohmann::json;
using testing::CliRun;
using testing::run_cli;

std::string temp_path(const std::string& name) {
  return testing::temp_path("cli_fused", name);
}

std::vector<std::string>& written() {
  static std::vector<std::string> paths;
  return paths;
}

void write(const std::string& path, const std::string& text) {
  std::ofstream f(path);
  f << text;
  written().push_back(path);
}

// Every file a test writes is removed when the test ends.
class CliFused : public ::testing::Test {
 protected:
  void TearDown() override {
    for (const auto& p : written()) std::filesystem::remove(p);
    written().clear();
  }
};

std::string fixed(double v, int decimals) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(decimals) << v;
  return o.str();
}

struct Files {
  synth::SampleData data;
  std::string csv;
  std::vector<std::string> args;  // solve --records … (no --json)
};

Files fused_csv(std::uint64_t seed) {
  Files f{synth::make_sample_data(synth::SampleDesign{.seed = seed}), temp_path("fused.csv"), {}};
  write(f.csv, proto::format_records_csv(f.data.file.records));
  const auto& p = f.data.file.plane;
  std::ostringstream plane, c;
  plane << std::setprecision(17) << p[0] << "," << p[1] << "," << p[2] << "," << p[3];
  c << std::setprecision(17) << f.data.file.sound_speed_mm_per_us;
  f.args = {"solve", "--records",    f.csv, "--plane",       plane.str(), "--sound-speed",
            c.str(), "--tof-offset", "0",   "--nominal-tcp", "0,0,180"};
  return f;
}

std::vector<std::string> with(std::vector<std::string> a, std::initializer_list<std::string> more) {
  a.insert(a.end(), more);
  return a;
}

TEST_F(CliFused, SolvesFusedBesideTheTofOnlyBaseline) {
  const Files f = fused_csv(41);
  const CliRun r = run_cli(with(f.args, {"--json"}));
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["estimator"], "fused");
  const Eigen::Vector3d truth = f.data.truth.tcp_mm;
  const Eigen::Vector3d a = f.data.truth.axis;
  Eigen::Vector3d tcp, axis;
  for (int i = 0; i < 3; ++i) {
    tcp(i) = j["tcp_mm"][static_cast<std::size_t>(i)].get<double>();
    axis(i) = j["axis"][static_cast<std::size_t>(i)].get<double>();
  }
  // One seed: the fused tool well inside the targets (0.05 mm, 0.01°) times three.
  const Eigen::Vector3d e = tcp - truth;
  EXPECT_LT((e - a * a.dot(e)).norm(), 0.15);
  EXPECT_LT(std::atan2(axis.cross(a).norm(), axis.dot(a)) / synth::kDeg, 0.03);
  EXPECT_EQ(j["fused"]["records"]["tof"], 100);
  EXPECT_EQ(j["fused"]["records"]["peakup"], 8);
  EXPECT_EQ(j["fused"]["records"]["edge"], 16);
  ASSERT_TRUE(j["baseline_tof_only"].is_object());
  EXPECT_EQ(j["baseline_tof_only"]["points_used"], 100);
  EXPECT_GT(j["baseline_tof_only"]["tcp_lateral_sigma_mm"][0].get<double>(),
            10 * j["tcp_lateral_sigma_mm"][0].get<double>());

  // The human view: every number below is read back from the JSON of the same solve.
  const CliRun h = run_cli(f.args);
  ASSERT_EQ(h.code, 0) << h.err;
  EXPECT_NE(h.out.find("estimator: fused"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("records: 100 tof, 8 peak-ups (392 samples), 16 edge crossings (656 "
                       "samples) on board edges 0 (8), 2 (8)"),
            std::string::npos)
      << h.out;
  const json& b = j["baseline_tof_only"];
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NE(h.out.find(fixed(j["tcp_mm"][i], 4) + " +/- " + fixed(j["tcp_sigma_mm"][i], 4)),
              std::string::npos)
        << i << "\n"
        << h.out;
    EXPECT_NE(h.out.find(fixed(b["tcp_mm"][i], 4) + " +/- " + fixed(b["tcp_sigma_mm"][i], 4)),
              std::string::npos)
        << i << "\n"
        << h.out;
  }
  EXPECT_NE(h.out.find(fixed(j["tcp_lateral_sigma_mm"][0], 4) + ", " +
                       fixed(j["tcp_lateral_sigma_mm"][1], 4)),
            std::string::npos);
  EXPECT_NE(h.out.find(fixed(b["tcp_axial_sigma_mm"], 4)), std::string::npos);
  EXPECT_NE(h.out.find(fixed(j["axis_sigma_deg"], 5)), std::string::npos);
  EXPECT_NE(h.out.find(fixed(b["axis_sigma_deg"], 5)), std::string::npos);
  EXPECT_NE(h.out.find("rejected groups: none"), std::string::npos);

  // `tfcal result` shows the same view for the same object (the daemon's RESULT adds run_id).
  json daemon = j;
  daemon["run_id"] = "cell-1-x";
  std::ostringstream res;
  print_result(daemon, res);
  EXPECT_EQ(res.str(), "run cell-1-x\n" + h.out);
}

TEST_F(CliFused, ProblemFileAndCsvGiveTheSameResult) {
  Files f = fused_csv(42);
  proto::ProblemFile p = f.data.file;  // noise keys cleared: the CSV run uses the defaults
  p.robot_position_sigma_mm.reset();
  p.robot_orientation_sigma_urad.reset();
  p.tof_sigma_us.reset();
  p.nominal_tcp_mm = {0, 0, 180};
  const std::string path = temp_path("fused.problem");
  write(path, proto::format_problem(p));
  const CliRun a = run_cli(with(f.args, {"--json", "--no-slsqp"}));
  const CliRun b = run_cli({"solve", "--problem", path, "--json", "--no-slsqp"});
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(b.code, 0) << b.err;
  json ja = json::parse(a.out), jb = json::parse(b.out);
  EXPECT_EQ(ja["tcp_mm"], jb["tcp_mm"]);
  EXPECT_EQ(ja["fused"], jb["fused"]);
  EXPECT_EQ(ja["baseline_tof_only"]["tcp_mm"], jb["baseline_tof_only"]["tcp_mm"]);

  // The noise options reach the fused weights: 5× the robot noise, larger σ.
  const CliRun c = run_cli(with(f.args, {"--json", "--no-slsqp", "--robot-position-sigma-mm",
                                         "0.055", "--robot-orientation-sigma-urad", "125"}));
  ASSERT_EQ(c.code, 0) << c.err;
  const json jc = json::parse(c.out);
  EXPECT_EQ(jc["fused"]["noise"]["robot_position_sigma_mm"], 0.055);
  EXPECT_GT(jc["tcp_lateral_sigma_mm"][0].get<double>(),
            2 * ja["tcp_lateral_sigma_mm"][0].get<double>());
}

TEST_F(CliFused, EstimatorTofOnlyPutsThePaperSolveFirst) {
  const Files f = fused_csv(43);
  const CliRun a = run_cli(with(f.args, {"--json"}));
  const CliRun t = run_cli(with(f.args, {"--json", "--estimator", "tof_only"}));
  ASSERT_EQ(a.code, 0) << a.err;
  ASSERT_EQ(t.code, 0) << t.err;
  const json ja = json::parse(a.out), jt = json::parse(t.out);
  EXPECT_EQ(jt["estimator"], "tof_only");
  EXPECT_EQ(jt["tcp_mm"], ja["baseline_tof_only"]["tcp_mm"]);
  EXPECT_EQ(jt["fused"]["tcp_mm"], ja["tcp_mm"]);
  const CliRun h = run_cli(with(f.args, {"--estimator", "tof_only"}));
  EXPECT_NE(h.out.find("TOF-only (result)"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find(fixed(jt["tcp_mm"][0], 4)), std::string::npos);
  EXPECT_NE(h.out.find(fixed(jt["fused"]["tcp_mm"][0], 4)), std::string::npos);
}

TEST_F(CliFused, TofOnlyRecordsKeepTodaysJson) {
  const std::string example = std::string(TFCAL_SOURCE_DIR) + "/config/examples/records.csv";
  const CliRun r = run_cli(
      {"solve", "--records", example, "--plane", "0,0,1,600", "--water-temp", "20", "--json"});
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(json::parse(r.out).contains("estimator"));
  const CliRun t = run_cli({"solve", "--records", example, "--plane", "0,0,1,600", "--water-temp",
                            "20", "--json", "--estimator", "tof_only"});
  EXPECT_EQ(t.out, r.out);
}

// --estimator fused on TOF records alone: the joint estimator over the same records must land on
// the paper's solution (its own weights differ slightly: to a small fraction of σ).
TEST_F(CliFused, FusedOnTofRecordsAloneAgreesWithTheTofSolve) {
  const std::string example = std::string(TFCAL_SOURCE_DIR) + "/config/examples/records.csv";
  const CliRun r = run_cli({"solve", "--records", example, "--plane", "0,0,1,600", "--water-temp",
                            "20", "--json", "--estimator", "fused"});
  ASSERT_EQ(r.code, 0) << r.err;
  const json j = json::parse(r.out);
  EXPECT_EQ(j["estimator"], "fused");
  EXPECT_EQ(j["fused"]["records"]["peakup"], 0);
  const json& b = j["baseline_tof_only"];
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_NEAR(j["tcp_mm"][i].get<double>(), b["tcp_mm"][i].get<double>(),
                0.01 * b["tcp_sigma_mm"][i].get<double>())
        << i;
}

TEST_F(CliFused, BadInputNamesWhat) {
  const Files f = fused_csv(44);
  CliRun r = run_cli(with(f.args, {"--estimator", "best"}));
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_NE(r.err.find("--estimator: unknown 'best'"), std::string::npos) << r.err;
  r = run_cli(with(f.args, {"--robot-position-sigma-mm", "-1"}));
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_NE(r.err.find("--robot-position-sigma-mm"), std::string::npos) << r.err;
  const std::string path = temp_path("noise.problem");
  write(path, proto::format_problem(f.data.file));
  r = run_cli({"solve", "--problem", path, "--tof-sigma-us", "0.001"});
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_NE(r.err.find("noise model"), std::string::npos) << r.err;
  // A peak-up row without its group names the line and the column.
  const std::string bad = temp_path("bad_kind.csv");
  write(bad,
        "x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude,kind,group\n"
        "1,2,3,4,5,6,7,8,peakup,1\n1,2,3,4,5,6,7,8,peakup,\n");
  r = run_cli({"solve", "--records", bad, "--plane", "0,0,1,600", "--water-temp", "20"});
  EXPECT_EQ(r.code, kExitBadInput);
  EXPECT_NE(r.err.find("line 3, column group"), std::string::npos) << r.err;
}

}  // namespace
}  // namespace tfcal::cli
