// Peak-up and edge groups of raw samples → fused records (core/fused_records.hpp), and the
// problem file's fused conversion (core::to_fused_problem), against the independent sample
// generator of fused_samples_synth.hpp (an Airy lobe and a logistic edge; the core fits a
// log-quartic lobe and an erf step).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <map>

#include "fused_samples_synth.hpp"
#include "tfcal/core/errors.hpp"
#include "tfcal/core/fused_records.hpp"
#include "tfcal/core/problem.hpp"
#include "tfcal/core/records.hpp"

namespace tfcal::core {
namespace {

using synth::kDeg;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}

struct Groups {
  std::map<long long, std::vector<Transform>> poses;
  std::map<long long, std::vector<double>> amplitude;
};

Groups groups_of(const proto::ProblemFile& f, proto::RecordKind kind) {
  Groups g;
  for (const auto& r : f.records)
    if (r.kind == kind) {
      g.poses[*r.group].push_back(record_pose(r));
      g.amplitude[*r.group].push_back(r.amplitude);
    }
  return g;
}

synth::SampleDesign quiet(std::uint64_t seed) {
  synth::SampleDesign d;
  d.seed = seed;
  d.robot_position_sigma_mm = 0;
  d.robot_orientation_sigma_rad = 0;
  d.tof_sigma_us = 0;
  d.amplitude_noise = 0;
  return d;
}

// The peak of each group: R*·a_true = −n (noise-free: the model error of the fit alone; at 1 %
// amplitude noise the "a few thousandths of a degree" per peak-up).
TEST(FusedRecords, PeakupGroupFindsTheOrientationWhereTheBeamIsNormal) {
  for (double noise : {0.0, 0.01}) {
    synth::SampleDesign d = quiet(11);
    d.amplitude_noise = noise;
    d.robot_orientation_sigma_rad = noise > 0 ? 25e-6 : 0;  // the arm's error is in the truth
    const auto data = synth::make_sample_data(d);
    const Groups g = groups_of(data.file, proto::RecordKind::peakup);
    ASSERT_EQ(g.poses.size(), 8u);
    double worst = 0;
    for (const auto& [id, poses] : g.poses) {
      auto fit = fit_peakup_group(poses, g.amplitude.at(id), data.normal);
      ASSERT_TRUE(fit) << "group " << id << ": " << fit.error().message();
      EXPECT_EQ(fit->samples, 49u);
      const Eigen::Vector3d a = data.truth.axis;
      const double e = angle_deg(fit->record.base_T_flange.linear() * a,
                                 data.true_peak_rotation[static_cast<std::size_t>(id)] * a);
      worst = std::max(worst, e);
      // The reported rotation covariance is in the plane's tangent (rank 2, nothing about n).
      EXPECT_LT((fit->record.rotation_covariance_rad2 * data.normal).norm(), 1e-15);
    }
    std::cout << "peak-up, amplitude noise " << noise << ": worst " << worst << " deg\n";
    EXPECT_LT(worst, noise > 0 ? 0.005 : 0.002);
  }
}

// The crossing of each scan: where the actual beam axis crosses the edge (a second derivation:
// the generator's ray geometry), within a few µm noise-free and tens of µm at 1 % noise.
TEST(FusedRecords, EdgeGroupFindsTheCrossing) {
  for (double noise : {0.0, 0.01}) {
    synth::SampleDesign d = quiet(12);
    d.amplitude_noise = noise;
    const auto data = synth::make_sample_data(d);
    const Groups g = groups_of(data.file, proto::RecordKind::edge);
    ASSERT_EQ(g.poses.size(), 16u);
    double worst = 0;
    for (const auto& [id, poses] : g.poses) {
      auto fit = fit_edge_group(poses, g.amplitude.at(id), 7);
      ASSERT_TRUE(fit) << "group " << id << ": " << fit.error().message();
      EXPECT_EQ(fit->edge, 7u);
      EXPECT_EQ(fit->record.edge, 7u);
      EXPECT_EQ(fit->samples, 41u);
      EXPECT_TRUE(fit->fit.falling);  // on the board → off it
      // The scan direction points from the first sample to the last.
      const Eigen::Vector3d dir =
          (poses.back().translation() - poses.front().translation()).normalized();
      EXPECT_GT(fit->record.scan_direction.dot(dir), 1 - 1e-12);
      EXPECT_TRUE(fit->record.base_T_flange.linear().isApprox(poses.front().linear(), 1e-15));
      worst = std::max(worst, (fit->record.base_T_flange.translation() -
                               data.true_crossing_mm[static_cast<std::size_t>(id)])
                                  .norm());
    }
    std::cout << "edge, amplitude noise " << noise << ": worst " << worst << " mm\n";
    EXPECT_LT(worst, noise > 0 ? 0.03 : 0.005);
  }
}

TEST(FusedRecords, GroupErrors) {
  const auto data = synth::make_sample_data(quiet(13));
  const Groups p = groups_of(data.file, proto::RecordKind::peakup);
  const Groups e = groups_of(data.file, proto::RecordKind::edge);
  const auto& pp = p.poses.at(0);
  std::vector<double> pa = p.amplitude.at(0);
  EXPECT_EQ(fit_peakup_group(pp, std::span(pa).first(3), data.normal).error(),
            make_error_code(errc::bad_argument));
  EXPECT_EQ(fit_peakup_group(pp, pa, Eigen::Vector3d::Zero()).error(),
            make_error_code(errc::bad_argument));
  std::vector<double> flat(pa.size(), 1.0);
  EXPECT_FALSE(fit_peakup_group(pp, flat, data.normal));
  pa[4] = std::nan("");
  EXPECT_EQ(fit_peakup_group(pp, pa, data.normal).error(), make_error_code(errc::non_finite_input));

  const auto& ep = e.poses.at(0);
  const auto& ea = e.amplitude.at(0);
  EXPECT_EQ(fit_edge_group(std::span(ep).first(5), std::span(ea).first(5), 0).error(),
            make_error_code(errc::too_few_points));
  const std::vector<Transform> same(ep.size(), ep.front());
  EXPECT_EQ(fit_edge_group(same, ea, 0).error(), make_error_code(errc::degenerate_geometry));
  EXPECT_EQ(fit_edge_group(ep, std::span(ea).first(9), 0).error(),
            make_error_code(errc::bad_argument));
}

TEST(FusedRecords, ConversionGroupsRejectsAndCompacts) {
  auto data = synth::make_sample_data(quiet(14));
  proto::ProblemFile f = data.file;
  f.robot_position_sigma_mm = 0.02;
  f.robot_orientation_sigma_urad = 30;
  f.tof_sigma_us = 0.001;
  EXPECT_TRUE(has_fused_records(f));
  // Peak-up group 2 made flat (no peak); edge group 3 names two edges; edge group 15 moved to
  // board edge 3 on its own (one crossing cannot place a line).
  bool first_of_3 = true;
  for (auto& r : f.records) {
    if (r.kind == proto::RecordKind::peakup && r.group == 2) r.amplitude = 1.0;
    if (r.kind == proto::RecordKind::edge && r.group == 3) {
      if (first_of_3) r.edge = 1;
      first_of_3 = false;
    }
    if (r.kind == proto::RecordKind::edge && r.group == 15) r.edge = 3;
  }
  auto c = to_fused_problem(f);
  ASSERT_TRUE(c) << c.error().message();
  EXPECT_EQ(c->problem.tof.size(), 100u);
  EXPECT_EQ(c->problem.peakups.size(), 7u);
  EXPECT_EQ(c->peakups.size(), 7u);
  EXPECT_EQ(c->problem.edges.size(), 14u);
  EXPECT_EQ(c->edges.size(), 14u);
  ASSERT_EQ(c->rejected.size(), 3u);
  EXPECT_EQ(c->rejected[0].rfind("peakup group 2: ", 0), 0u) << c->rejected[0];
  EXPECT_EQ(c->rejected[1].rfind("edge group 3: ", 0), 0u) << c->rejected[1];
  EXPECT_EQ(c->rejected[2].rfind("edge group 15: ", 0), 0u) << c->rejected[2];
  ASSERT_EQ(c->edge_ids, (std::vector<std::size_t>{0, 2}));
  for (const auto& e : c->edges) {
    EXPECT_EQ(e.edge, e.group < 8 ? 0u : 2u);
    EXPECT_EQ(e.record.edge, e.group < 8 ? 0u : 1u);
  }
  for (std::size_t k = 0; k < c->edges.size(); ++k)
    EXPECT_EQ(c->problem.edges[k].edge, c->edges[k].record.edge);
  EXPECT_EQ(c->peakups[2].group, 3);  // group 2 was left out
  EXPECT_EQ(c->problem.noise.robot_position_sigma_mm, 0.02);
  EXPECT_DOUBLE_EQ(c->problem.noise.robot_orientation_sigma_rad, 30e-6);
  EXPECT_EQ(c->problem.noise.tof_sigma_us, 0.001);
  EXPECT_EQ(c->problem.plane.d, f.plane[3]);
  EXPECT_FALSE(c->problem.estimate_plane_offset);
  // Defaults where the file is silent; the TOF-only problem sees the tof records only.
  f.robot_position_sigma_mm.reset();
  f.robot_orientation_sigma_urad.reset();
  f.tof_sigma_us.reset();
  c = to_fused_problem(f);
  ASSERT_TRUE(c);
  EXPECT_EQ(c->problem.noise.robot_position_sigma_mm, FusedNoiseModel{}.robot_position_sigma_mm);
  EXPECT_EQ(c->problem.noise.tof_sigma_us, FusedNoiseModel{}.tof_sigma_us);
  EXPECT_EQ(to_calibration_problem(f).records.size(), 100u);
  f.plane = {0, 0, 0, 1};
  EXPECT_EQ(to_fused_problem(f).error(), make_error_code(errc::bad_argument));
}

// Issue 10's targets from raw samples through the file conversion, over 6 seeds with realistic
// noise; the TOF-only solve of the same file's TOF records misses them (so this fails if the
// peak-up or edge samples were dropped on the way).
TEST(FusedRecords, FileSolveMeetsTheTargetsWhereTofAloneCannot) {
  const int runs = 6;
  double f_lat2 = 0, f_axis2 = 0, f_ax2 = 0, t_lat2 = 0, t_axis2 = 0;
  for (int k = 0; k < runs; ++k) {
    synth::SampleDesign d;
    d.seed = 900 + static_cast<std::uint64_t>(k);
    const auto data = synth::make_sample_data(d);
    auto c = to_fused_problem(data.file);
    ASSERT_TRUE(c) << c.error().message();
    EXPECT_TRUE(c->rejected.empty()) << c->rejected.front();
    ASSERT_EQ(c->problem.peakups.size(), 8u);
    ASSERT_EQ(c->problem.edges.size(), 16u);
    auto f = solve_fused(c->problem);
    ASSERT_TRUE(f) << f.error().message();
    ASSERT_TRUE(f->converged);
    auto t = solve_calibration(to_calibration_problem(data.file),
                               SolveOptions{.run_slsqp = false, .slsqp = {}});
    ASSERT_TRUE(t);
    const Eigen::Vector3d a = data.truth.axis;
    const auto lateral = [&](const Eigen::Vector3d& e) { return (e - a * a.dot(e)).squaredNorm(); };
    const Eigen::Vector3d ef = f->state.tool.tcp_mm - data.truth.tcp_mm;
    f_lat2 += lateral(ef) / 2;
    f_ax2 += a.dot(ef) * a.dot(ef);
    f_axis2 += std::pow(angle_deg(f->state.tool.axis, a), 2);
    t_lat2 += lateral(t->tool.tcp_mm - data.truth.tcp_mm) / 2;
    t_axis2 += std::pow(angle_deg(t->tool.axis, a), 2);
    // The reported σ say the same.
    EXPECT_LT(f->sigma.tcp_lateral_sigma_mm(0), 0.05);
    EXPECT_LT(f->sigma.axis_sigma_deg, 0.01);
    EXPECT_GT(t->uncertainty.tcp_sigma_mm.head<2>().norm(), 0.1);
  }
  const double f_lat = std::sqrt(f_lat2 / runs), f_ax = std::sqrt(f_ax2 / runs),
               f_axis = std::sqrt(f_axis2 / runs), t_lat = std::sqrt(t_lat2 / runs),
               t_axis = std::sqrt(t_axis2 / runs);
  SCOPED_TRACE(::testing::Message()
               << "fused lateral " << f_lat << " mm, axial " << f_ax << " mm, axis " << f_axis
               << " deg; TOF-only lateral " << t_lat << " mm, axis " << t_axis << " deg");
  EXPECT_LT(f_axis, 0.01);
  EXPECT_LT(f_lat, 0.05);
  EXPECT_LT(f_ax, 0.02);
  EXPECT_GT(t_lat, 0.1);
  EXPECT_GT(t_axis, 0.05);
  std::cout << "fused lateral " << f_lat << " mm, axial " << f_ax << " mm, axis " << f_axis
            << " deg; TOF-only lateral " << t_lat << " mm, axis " << t_axis << " deg\n";
}

}  // namespace
}  // namespace tfcal::core

namespace tfcal::core {
namespace {

// The result object of a fused file: the fused tool at the top, the baseline exactly today's TOF
// JSON of the tof records (made here the old way) plus its σ split, the counts of the design.
TEST(FusedRecords, ResultJsonHasBothSides) {
  const auto data = synth::make_sample_data(synth::SampleDesign{.seed = 31});
  const FileSolution s = solve_problem_file(data.file, std::nullopt, SolveOptions{});
  ASSERT_EQ(s.estimator, proto::Estimator::fused);
  ASSERT_TRUE(s.baseline && s.conversion && s.fused);
  const nlohmann::json j = result_json(s, true);
  EXPECT_EQ(j["estimator"], "fused");
  const auto tof = to_calibration_problem(data.file);
  const auto t = solve_calibration(tof);
  ASSERT_TRUE(t);
  nlohmann::json want = proto::to_json(summarize(tof, *t, true));
  nlohmann::json base = j["baseline_tof_only"];
  EXPECT_GT(base["tcp_lateral_sigma_mm"][0].get<double>(), 0.1);
  EXPECT_GT(base["tcp_axial_sigma_mm"].get<double>(), 0);
  base.erase("tcp_lateral_sigma_mm");
  base.erase("tcp_axial_sigma_mm");
  EXPECT_EQ(base, want);
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_EQ(j["tcp_mm"][i].get<double>(),
              s.fused->state.tool.tcp_mm(static_cast<Eigen::Index>(i)));
  EXPECT_EQ(j["tool"]["z_mm"].get<double>(), s.fused->tool_staubli.z_mm);
  const auto& f = j["fused"];
  EXPECT_EQ(f["records"]["tof"], 100);
  EXPECT_EQ(f["records"]["peakup"], 8);
  EXPECT_EQ(f["records"]["edge"], 16);
  EXPECT_EQ(f["samples"]["peakup"], 8 * 49);
  EXPECT_EQ(f["samples"]["edge"], 16 * 41);
  ASSERT_EQ(f["edges"].size(), 2u);
  EXPECT_EQ(f["edges"][0]["edge"], 0);
  EXPECT_EQ(f["edges"][1]["edge"], 2);
  EXPECT_EQ(f["edges"][1]["crossings"], 8);
  EXPECT_EQ(f["peakup_fits"].size(), 8u);
  EXPECT_EQ(f["edge_fits"].size(), 16u);
  EXPECT_TRUE(f["rejected"].empty());
  EXPECT_EQ(f["converged"], true);
  EXPECT_NEAR(f["noise"]["robot_orientation_sigma_urad"].get<double>(), 25, 1e-12);
  EXPECT_LT(j["axis_sigma_deg"].get<double>(), 0.01);
  EXPECT_LE(j["axis_sigma_principal_deg"][0].get<double>(),
            j["axis_sigma_principal_deg"][1].get<double>());

  // TOF-only chosen: today's JSON at the top, the fused side flattened under "fused".
  const FileSolution o = solve_problem_file(data.file, proto::Estimator::tof_only);
  const nlohmann::json k = result_json(o, true);
  EXPECT_EQ(k["estimator"], "tof_only");
  EXPECT_EQ(k["tcp_mm"], want["tcp_mm"]);
  EXPECT_EQ(k["fused"]["tcp_mm"], j["tcp_mm"]);
  EXPECT_EQ(k["fused"]["records"], f["records"]);
  EXPECT_FALSE(k["fused"].contains("fused"));

  // Too few TOF records for the baseline: the fused result stands, the baseline says why.
  proto::ProblemFile few = data.file;
  std::erase_if(few.records, [&, n = 0](const proto::Record& r) mutable {
    return r.kind == proto::RecordKind::tof && n++ >= 3;
  });
  const nlohmann::json m = result_json(solve_problem_file(few), true);
  EXPECT_EQ(m["estimator"], "fused");
  EXPECT_TRUE(m["baseline_tof_only"].is_null());
  EXPECT_NE(m["baseline_error"].get<std::string>().find("3 tof records"), std::string::npos);
}

}  // namespace
}  // namespace tfcal::core
