#include "tfcal/core/edge.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <vector>

#include "tfcal/core/errors.hpp"

namespace tfcal::core {
namespace {

double phi(double z) {
  return 0.5 * std::erfc(-z / std::numbers::sqrt2);
}
double phi_density(double z) {
  return std::exp(-0.5 * z * z) / std::sqrt(2 * std::numbers::pi);
}

}  // namespace

std::expected<EdgeFit, std::error_code> fit_edge(std::span<const EdgeSample> samples,
                                                 const EdgeFitOptions& options) {
  if (samples.size() < 6) return std::unexpected(make_error_code(errc::too_few_points));
  std::vector<EdgeSample> s(samples.begin(), samples.end());
  for (const auto& e : s)
    if (!std::isfinite(e.position_mm) || !std::isfinite(e.amplitude))
      return std::unexpected(make_error_code(errc::non_finite_input));
  std::sort(s.begin(), s.end(),
            [](const EdgeSample& a, const EdgeSample& b) { return a.position_mm < b.position_mm; });
  const auto m = static_cast<Eigen::Index>(s.size());
  const double s_min = s.front().position_mm, s_max = s.back().position_mm;
  if (!(s_max > s_min)) return std::unexpected(make_error_code(errc::degenerate_geometry));

  // Start: levels from the two ends (a quarter of the samples each), the crossing where the
  // samples first pass the half level, the width a tenth of the span.
  const std::size_t q = std::max<std::size_t>(1, s.size() / 4);
  double first = 0, last = 0;
  for (std::size_t i = 0; i < q; ++i) {
    first += s[i].amplitude;
    last += s[s.size() - 1 - i].amplitude;
  }
  first /= static_cast<double>(q);
  last /= static_cast<double>(q);
  const bool falling = first > last;
  double lo = std::min(first, last), hi = std::max(first, last);
  if (!(hi - lo > 0)) return std::unexpected(make_error_code(errc::degenerate_geometry));
  const double half = 0.5 * (lo + hi);
  double s0 = 0.5 * (s_min + s_max);
  for (std::size_t i = 1; i < s.size(); ++i) {
    const double a0 = s[i - 1].amplitude - half, a1 = s[i].amplitude - half;
    if ((a0 <= 0) != (a1 <= 0)) {
      s0 = s[i - 1].position_mm +
           (s[i].position_mm - s[i - 1].position_mm) * (a0 / (a0 - a1 == 0 ? 1 : a0 - a1));
      break;
    }
  }
  double w = (falling ? -1 : 1) * 0.1 * (s_max - s_min);

  using Vec = Eigen::Vector4d;  // s0, w, low, high
  Vec th(s0, w, lo, hi);
  Eigen::VectorXd r(m), sig(m);
  Eigen::MatrixXd j(m, 4);
  const auto weights = [&](const Vec& t) {
    for (Eigen::Index i = 0; i < m; ++i) {
      const double z = (s[static_cast<std::size_t>(i)].position_mm - t(0)) / t(1);
      const double a = t(2) + (t(3) - t(2)) * phi(z);
      sig(i) = options.relative_noise * std::abs(a) + options.floor_noise * std::abs(t(3) - t(2));
      sig(i) = std::max(sig(i), 1e-300);
    }
  };
  const auto eval = [&](const Vec& t, Eigen::VectorXd* res, Eigen::MatrixXd* jac) {
    for (Eigen::Index i = 0; i < m; ++i) {
      const double x = s[static_cast<std::size_t>(i)].position_mm;
      const double z = (x - t(0)) / t(1);
      const double model = t(2) + (t(3) - t(2)) * phi(z);
      (*res)(i) = (s[static_cast<std::size_t>(i)].amplitude - model) / sig(i);
      if (jac) {
        const double dz = (t(3) - t(2)) * phi_density(z);
        // ∂r/∂θ = −∂model/∂θ / σ
        jac->row(i) << dz / t(1) / sig(i), dz * z / t(1) / sig(i), -(1 - phi(z)) / sig(i),
            -phi(z) / sig(i);
      }
    }
  };
  weights(th);
  eval(th, &r, &j);
  double cost = r.squaredNorm();
  double lambda = 1e-3;
  EdgeFit f;
  for (f.iterations = 0; f.iterations < options.max_iterations; ++f.iterations) {
    const Eigen::Matrix4d h = j.transpose() * j;
    const Vec g = j.transpose() * r;
    bool accepted = false;
    Vec step = Vec::Zero();
    double dc = 0;
    for (int tries = 0; tries < 30 && !accepted; ++tries) {
      Eigen::Matrix4d a = h;
      a.diagonal() += lambda * h.diagonal().cwiseMax(1e-12);
      step = -a.ldlt().solve(g);
      const Vec trial = th + step;
      if (!(std::abs(trial(1)) > 1e-9 * (s_max - s_min)) || (trial(1) > 0) != (th(1) > 0)) {
        lambda *= 10;
        continue;
      }
      Eigen::VectorXd rt(m);
      eval(trial, &rt, nullptr);
      if (rt.squaredNorm() <= cost) {
        dc = cost - rt.squaredNorm();
        th = trial;
        lambda = std::max(1e-12, lambda / 10);
        accepted = true;
      } else {
        lambda *= 10;
      }
    }
    if (!accepted) break;
    // Reweight at the new model (iteratively reweighted least squares), then relinearise.
    weights(th);
    eval(th, &r, &j);
    const double new_cost = r.squaredNorm();
    cost = new_cost;
    if (std::abs(step(0)) < 1e-12 * (s_max - s_min) && dc <= 1e-12 * std::max(cost, 1e-300)) break;
  }
  f.converged = true;
  const double dof = static_cast<double>(m - 4);
  f.chi2_per_dof = dof > 0 ? cost / dof : 0;
  const Eigen::Matrix4d cov = f.chi2_per_dof * (j.transpose() * j).inverse();
  f.crossing_mm = th(0);
  f.crossing_sigma_mm = std::sqrt(std::max(0.0, cov(0, 0)));
  f.width_mm = std::abs(th(1));
  f.falling = th(1) < 0;
  f.low = th(2);
  f.high = th(3);
  f.points_used = static_cast<std::size_t>(m);
  if (!std::isfinite(f.crossing_sigma_mm) || f.crossing_mm < s_min || f.crossing_mm > s_max)
    return std::unexpected(make_error_code(errc::degenerate_geometry));
  // A step the samples do not resolve is no crossing: at least two samples on each side of it,
  // a width the sampling can see, a real contrast, and a σ that is neither zero (an exact fit of
  // too few samples in the transition) nor as wide as the scan.
  const auto before =
      std::count_if(s.begin(), s.end(), [&](const EdgeSample& e) { return e.position_mm < th(0); });
  const auto after = static_cast<std::ptrdiff_t>(s.size()) - before;
  const double spacing = (s_max - s_min) / static_cast<double>(s.size() - 1);
  const double contrast = std::abs(f.high - f.low) / std::max(std::abs(f.high), std::abs(f.low));
  if (before < 2 || after < 2 || f.width_mm < kEdgeMinWidthOverSpacing * spacing ||
      !(contrast >= kEdgeMinContrast) || !(f.crossing_sigma_mm > 0) ||
      f.crossing_sigma_mm > 0.5 * (s_max - s_min))
    return std::unexpected(make_error_code(errc::degenerate_geometry));
  return f;
}

Transform edge_scan_pose(const Transform& base_T_flange0, const Eigen::Vector3d& direction,
                         double s_mm) {
  Transform t = base_T_flange0;
  t.translation() += s_mm * direction.normalized();
  return t;
}

EdgeRecord make_edge_record(const Transform& base_T_flange0, const Eigen::Vector3d& direction,
                            const EdgeFit& fit, std::size_t edge) {
  EdgeRecord rec;
  rec.scan_direction = direction.normalized();
  rec.base_T_flange = edge_scan_pose(base_T_flange0, rec.scan_direction, fit.crossing_mm);
  rec.crossing_sigma_mm = fit.crossing_sigma_mm;
  rec.edge = edge;
  return rec;
}

}  // namespace tfcal::core
