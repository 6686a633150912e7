// Edge-crossing fits on step profiles the erf model does not assume (a logistic, and the edge
// response of a two-Gaussian footprint), 1 % multiplicative + 0.5 % additive amplitude noise,
// fixed seeds. The expected precision is the generator's own Cramér–Rao bound, computed here from
// numeric derivatives of the generator.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "tfcal/core/edge.hpp"
#include "tfcal/core/errors.hpp"

namespace tfcal::core {
namespace {

// Profiles: fraction of the on-board level vs the signed distance x [mm] of the beam axis past the
// edge, with a shape parameter k (width). Both are 0.5 at x = 0 (symmetric footprints).
double logistic(double x, double k) {
  return 1.0 / (1.0 + std::exp(-x / k));
}
double two_gaussian(double x, double k) {
  const auto phi = [](double z) { return 0.5 * std::erfc(-z / std::numbers::sqrt2); };
  return 0.7 * phi(x / k) + 0.3 * phi(x / (2.7 * k));
}
using Profile = std::function<double(double, double)>;

struct Truth {
  double s0 = 0.213, k = 0.296, lo = 0.04, hi = 1.0;  // logistic 10–90 % = 4.39 k = 1.3 mm
  bool falling = false;
};

double model(const Profile& p, const Truth& t, double s, double s0, double k, double lo,
             double hi) {
  const double x = t.falling ? s0 - s : s - s0;
  return lo + (hi - lo) * p(x, k);
}

double noise_sigma(double a) {
  return 0.01 * a + 0.005;
}

std::vector<double> positions() {
  std::vector<double> s;
  for (int i = 0; i <= 30; ++i) s.push_back(-3.0 + 0.2 * i);
  return s;
}

// CRLB of s0 with k, lo, hi unknown (Gaussian noise of known σ(A)).
double crlb_s0(const Profile& p, const Truth& t) {
  Eigen::Matrix4d f = Eigen::Matrix4d::Zero();
  const double h = 1e-6;
  for (double s : positions()) {
    const double a = model(p, t, s, t.s0, t.k, t.lo, t.hi);
    Eigen::Vector4d g;
    g(0) = (model(p, t, s, t.s0 + h, t.k, t.lo, t.hi) - model(p, t, s, t.s0 - h, t.k, t.lo, t.hi)) /
           (2 * h);
    g(1) = (model(p, t, s, t.s0, t.k + h, t.lo, t.hi) - model(p, t, s, t.s0, t.k - h, t.lo, t.hi)) /
           (2 * h);
    g(2) = (model(p, t, s, t.s0, t.k, t.lo + h, t.hi) - model(p, t, s, t.s0, t.k, t.lo - h, t.hi)) /
           (2 * h);
    g(3) = (model(p, t, s, t.s0, t.k, t.lo, t.hi + h) - model(p, t, s, t.s0, t.k, t.lo, t.hi - h)) /
           (2 * h);
    f += g * g.transpose() / (noise_sigma(a) * noise_sigma(a));
  }
  return std::sqrt(f.inverse()(0, 0));
}

void check(const Profile& p, const Truth& t, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n01;
  const int runs = 300;
  double e2 = 0, sig = 0, bias = 0;
  for (int r = 0; r < runs; ++r) {
    std::vector<EdgeSample> samples;
    for (double s : positions()) {
      const double a = model(p, t, s, t.s0, t.k, t.lo, t.hi);
      samples.push_back({s, a + noise_sigma(a) * n01(rng)});
    }
    auto f = fit_edge(samples);
    ASSERT_TRUE(f) << f.error().message();
    EXPECT_EQ(f->falling, t.falling);
    e2 += (f->crossing_mm - t.s0) * (f->crossing_mm - t.s0);
    bias += f->crossing_mm - t.s0;
    sig += f->crossing_sigma_mm;
  }
  const double rms = std::sqrt(e2 / runs), mean_sigma = sig / runs, bound = crlb_s0(p, t);
  ::testing::Test::RecordProperty("rms_um", std::to_string(rms * 1e3));
  ::testing::Test::RecordProperty("crlb_um", std::to_string(bound * 1e3));
  ::testing::Test::RecordProperty("mean_sigma_um", std::to_string(mean_sigma * 1e3));
  SCOPED_TRACE(::testing::Message()
               << "rms " << rms * 1e3 << " µm, crlb " << bound * 1e3 << " µm, mean σ "
               << mean_sigma * 1e3 << " µm, bias " << bias / runs * 1e3 << " µm");
  EXPECT_GT(rms, 0.8 * bound);
  EXPECT_LT(rms, 1.5 * bound);
  EXPECT_GT(mean_sigma, 0.7 * rms);
  EXPECT_LT(mean_sigma, 1.5 * rms);
  EXPECT_LT(bound, 0.02);  // "a crossing locates to a few µm at 1 % noise" (issue 10)
}

TEST(Edge, LogisticRisingStep) {
  check(logistic, Truth{}, 41);
}

TEST(Edge, LogisticFallingStep) {
  Truth t;
  t.falling = true;
  t.s0 = -0.377;
  check(logistic, t, 42);
}

TEST(Edge, TwoGaussianFootprint) {
  Truth t;
  t.k = 0.25;
  check(two_gaussian, t, 43);
}

TEST(Edge, RecordIsTheFlangeAtTheCrossing) {
  Transform t0 = Transform::Identity();
  t0.translation() = Eigen::Vector3d(10, 20, 30);
  EdgeFit f;
  f.crossing_mm = 1.5;
  f.crossing_sigma_mm = 0.004;
  const EdgeRecord r = make_edge_record(t0, Eigen::Vector3d(0, 2, 0), f, 1);
  EXPECT_LT((r.base_T_flange.translation() - Eigen::Vector3d(10, 21.5, 30)).norm(), 1e-12);
  EXPECT_LT((r.scan_direction - Eigen::Vector3d(0, 1, 0)).norm(), 1e-15);
  EXPECT_EQ(r.edge, 1u);
  EXPECT_EQ(r.crossing_sigma_mm, 0.004);
}

TEST(Edge, Errors) {
  std::vector<EdgeSample> flat;
  for (double s : positions()) flat.push_back({s, 1.0});
  EXPECT_EQ(fit_edge(flat).error(), make_error_code(errc::degenerate_geometry));
  EXPECT_EQ(fit_edge(std::span(flat).first(5)).error(), make_error_code(errc::too_few_points));
  flat[2].amplitude = INFINITY;
  EXPECT_EQ(fit_edge(flat).error(), make_error_code(errc::non_finite_input));
}

// The scans of a run that missed the step (seen on the simulated cell with the arm's errors on):
// 7 samples over ±2 mm, all on the board; the step past the first sample; the step between the
// last two samples. None is a crossing, however well an erf fits the few samples.
TEST(Edge, ScansThatDoNotResolveTheStepAreRefused) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> g(0.0, 0.01);
  const auto scan = [&](double s0) {
    std::vector<EdgeSample> v;
    for (int k = 0; k < 7; ++k) {
      const double s = -2.0 + 4.0 * k / 6.0;
      const double a = 0.005 + 0.25 * logistic(s0 - s, 0.27);  // falling: on the board → off it
      v.push_back({s, a * (1 + g(rng))});
    }
    return v;
  };
  for (const double s0 : {6.0, -1.9, 1.7}) {  // beyond the scan; before its 2nd sample; at its end
    const auto r = fit_edge(scan(s0));
    if (r) {
      ADD_FAILURE() << "s0 " << s0 << ": crossing " << r->crossing_mm << " ± "
                    << r->crossing_sigma_mm << ", width " << r->width_mm;
    } else {
      EXPECT_EQ(r.error(), make_error_code(errc::degenerate_geometry));
    }
  }
  // The same 7-sample scan with the step inside it is a crossing, within a few σ of the truth.
  const auto ok = fit_edge(scan(0.3));
  ASSERT_TRUE(ok) << ok.error().message();
  EXPECT_NEAR(ok->crossing_mm, 0.3, 4 * ok->crossing_sigma_mm + 0.01);
}

}  // namespace
}  // namespace tfcal::core
