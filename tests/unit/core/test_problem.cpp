// The calibration-problem codec: exact round trip of every double, and errors that say where.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <limits>
#include <random>

#include "tfcal/core/problem.hpp"
#include "tfcal/proto/problem.hpp"

namespace tfcal::proto {
namespace {

ProblemFile awkward() {
  ProblemFile p;
  p.run_id = "cell-1-20261215T031500-0a1b2c3d";
  p.plane = {-0.0119, -0.1319, 0.9912, 868.9};
  p.sound_speed_mm_per_us = 1.4823755413895;
  p.tof_offset_us = 0.1 + 0.2;  // 0.30000000000000004
  p.nominal_tcp_mm = {0, 1.0 / 3.0, 180};
  p.nominal_axis = {0, 0, 1};
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1000, 1000);
  for (int i = 0; i < 50; ++i) {
    Record r;
    r.flange.x_mm = u(rng);
    r.flange.y_mm = u(rng);
    r.flange.z_mm = u(rng);
    r.flange.rx_deg = u(rng) / 5;
    r.flange.ry_deg = u(rng) / 50;
    r.flange.rz_deg = u(rng) / 5;
    r.tof_us = 100 + u(rng) / 100;
    r.amplitude = std::ldexp(1.0, -1070) * (i + 1);  // subnormal: still exact
    r.joints_deg = std::array<double, 6>{u(rng), u(rng), u(rng), u(rng), u(rng), u(rng)};
    r.point = i;
    p.records.push_back(r);
  }
  return p;
}

bool same(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

TEST(ProblemFile, RoundTripsEveryDoubleBitForBit) {
  const ProblemFile p = awkward();
  const std::string text = format_problem(p);
  const auto q = parse_problem(text);
  ASSERT_TRUE(q) << q.error().to_string();
  EXPECT_EQ(q->run_id, p.run_id);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_TRUE(same(q->plane[i], p.plane[i]));
  EXPECT_TRUE(same(q->sound_speed_mm_per_us, p.sound_speed_mm_per_us));
  EXPECT_TRUE(same(q->tof_offset_us, p.tof_offset_us));
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(same(q->nominal_tcp_mm[i], p.nominal_tcp_mm[i]));
    EXPECT_TRUE(same(q->nominal_axis[i], p.nominal_axis[i]));
  }
  ASSERT_EQ(q->records.size(), p.records.size());
  for (std::size_t i = 0; i < p.records.size(); ++i) {
    const Record &a = p.records[i], &b = q->records[i];
    for (auto [x, y] : {std::pair{a.flange.x_mm, b.flange.x_mm},
                        {a.flange.y_mm, b.flange.y_mm},
                        {a.flange.z_mm, b.flange.z_mm},
                        {a.flange.rx_deg, b.flange.rx_deg},
                        {a.flange.ry_deg, b.flange.ry_deg},
                        {a.flange.rz_deg, b.flange.rz_deg},
                        {a.tof_us, b.tof_us},
                        {a.amplitude, b.amplitude}})
      EXPECT_TRUE(same(x, y)) << "record " << i;
    ASSERT_TRUE(b.joints_deg);
    for (std::size_t k = 0; k < 6; ++k) EXPECT_TRUE(same((*a.joints_deg)[k], (*b.joints_deg)[k]));
  }
  // Formatting is a fixed point: the text of the parsed problem is the same text.
  EXPECT_EQ(format_problem(*q), text);
}

TEST(ProblemFile, ConvertsToTheSolversProblem) {
  const ProblemFile p = awkward();
  const core::CalibrationProblem pb = core::to_calibration_problem(p);
  ASSERT_EQ(pb.records.size(), p.records.size());
  EXPECT_EQ(pb.plane.d, 868.9);
  EXPECT_EQ(pb.plane.normal.y(), -0.1319);  // not normalised: the solver takes it as given
  EXPECT_EQ(pb.nominal.tcp_mm.y(), 1.0 / 3.0);
  EXPECT_EQ(pb.records[3].tof_us, p.records[3].tof_us);
}

TEST(ProblemFile, ErrorsNameTheLineAndKey) {
  const std::string good = format_problem(awkward());
  auto e = parse_problem("format = tfcal-problem 3\n");  // newer than this reader
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().column, "format");
  e = parse_problem("format = tfcal-problem 1\nplane = 0,0,1\n");
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().line, 2u);
  EXPECT_EQ(e.error().column, "plane");
  e = parse_problem("format = tfcal-problem 1\nbogus = 3\n");
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().column, "bogus");
  std::string no_records = good.substr(0, good.find("[records]"));
  e = parse_problem(no_records);
  ASSERT_FALSE(e);
  // A bad number inside the records names the file's line, not the CSV's.
  std::string bad = good;
  const std::size_t at = bad.find('\n', bad.find("[records]") + 10) + 1;  // first data line
  bad.insert(at, "x");
  e = parse_problem(bad);
  ASSERT_FALSE(e);
  EXPECT_EQ(e.error().line, 11u);  // comment, 7 keys, [records], header → data on line 11
}

}  // namespace
}  // namespace tfcal::proto
