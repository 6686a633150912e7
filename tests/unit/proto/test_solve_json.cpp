// The combined result object (proto::combined_result_json) from hand-made summaries.
#include <gtest/gtest.h>

#include "tfcal/proto/solve_json.hpp"

namespace tfcal::proto {
namespace {

TEST(CombinedResult, FusedWithAndWithoutBaseline) {
  FusedSummary f;
  f.tcp_mm = {1, 2, 3};
  f.tool.z_mm = 3;
  f.tof_records = 5;
  f.edges.push_back({2, 7, 0.01, 0.002});
  f.rejected = {"peakup group 4: x"};
  f.baseline_split = true;
  f.baseline_tcp_axial_sigma_mm = 0.001;
  f.baseline_tcp_lateral_sigma_mm = {0.6, 0.4};
  SolveSummary b;
  b.tcp_mm = {1.5, 2, 3};
  auto j = combined_result_json(Estimator::fused, &f, &b);
  EXPECT_EQ(j["estimator"], "fused");
  EXPECT_EQ(j["tcp_mm"][0], 1.0);
  EXPECT_EQ(j["tool"]["z_mm"], 3.0);
  EXPECT_EQ(j["fused"]["records"]["tof"], 5);
  EXPECT_EQ(j["fused"]["edges"][0]["edge"], 2);
  EXPECT_EQ(j["fused"]["edges"][0]["crossings"], 7);
  EXPECT_EQ(j["fused"]["rejected"][0], "peakup group 4: x");
  EXPECT_EQ(j["baseline_tof_only"]["tcp_mm"][0], 1.5);
  EXPECT_EQ(j["baseline_tof_only"]["tcp_lateral_sigma_mm"][1], 0.4);
  nlohmann::json plain = j["baseline_tof_only"];
  plain.erase("tcp_lateral_sigma_mm");
  plain.erase("tcp_axial_sigma_mm");
  EXPECT_EQ(plain, to_json(b));
  j = combined_result_json(Estimator::fused, &f, nullptr, "why");
  EXPECT_TRUE(j["baseline_tof_only"].is_null());
  EXPECT_EQ(j["baseline_error"], "why");
  EXPECT_TRUE(combined_result_json(Estimator::fused, nullptr, &b).contains("error"));
}

TEST(CombinedResult, TofOnlyIsTodaysObjectPlusTheEstimator) {
  SolveSummary b;
  b.tcp_mm = {1.5, 2, 3};
  nlohmann::json j = combined_result_json(Estimator::tof_only, nullptr, &b);
  EXPECT_EQ(j["estimator"], "tof_only");
  j.erase("estimator");
  EXPECT_EQ(j, to_json(b));
  FusedSummary f;
  f.tcp_mm = {1, 2, 3};
  j = combined_result_json(Estimator::tof_only, &f, &b);
  EXPECT_EQ(j["fused"]["tcp_mm"][0], 1.0);
  EXPECT_EQ(j["fused"]["records"]["peakup"], 0);
  EXPECT_FALSE(j["fused"].contains("fused"));
  EXPECT_TRUE(combined_result_json(Estimator::tof_only, &f, nullptr).contains("error"));
}

}  // namespace
}  // namespace tfcal::proto
