#include "tfcal/core/fused_records.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "tfcal/core/errors.hpp"

namespace tfcal::core {
namespace {

bool finite(const Transform& t) {
  return t.matrix().allFinite();
}

}  // namespace

std::expected<PeakupGroupFit, std::error_code> fit_peakup_group(
    std::span<const Transform> base_T_flange, std::span<const double> amplitude,
    const Eigen::Vector3d& plane_normal, const PeakFitOptions& options) {
  if (base_T_flange.size() != amplitude.size())
    return std::unexpected(make_error_code(errc::bad_argument));
  if (!plane_normal.allFinite()) return std::unexpected(make_error_code(errc::non_finite_input));
  if (!(plane_normal.norm() > 0)) return std::unexpected(make_error_code(errc::bad_argument));
  if (base_T_flange.empty()) return std::unexpected(make_error_code(errc::too_few_points));
  std::size_t ref = 0;
  for (std::size_t k = 0; k < base_T_flange.size(); ++k) {
    if (!finite(base_T_flange[k]) || !std::isfinite(amplitude[k]))
      return std::unexpected(make_error_code(errc::non_finite_input));
    if (amplitude[k] > amplitude[ref]) ref = k;
  }
  const Eigen::Matrix<double, 3, 2> axes = tangent_basis(plane_normal);
  const Eigen::Matrix3d r_ref = base_T_flange[ref].linear();
  std::vector<PeakSample> samples;
  samples.reserve(base_T_flange.size());
  for (std::size_t k = 0; k < base_T_flange.size(); ++k) {
    const Eigen::AngleAxisd aa(Eigen::Matrix3d(base_T_flange[k].linear() * r_ref.transpose()));
    const Eigen::Vector3d w = aa.angle() * aa.axis();
    const Eigen::Vector2d uv = axes.transpose() * w;
    samples.push_back({uv(0), uv(1), amplitude[k]});
  }
  auto fit = fit_peak(samples, options);
  // A coarse search grid (±1° at the focus: its corners 24 dB down) may leave fewer samples above
  // the floor than the fit needs; then the floor drops to kPeakupFallbackFloor, which still
  // excludes the side lobes (−30 dB and below at these grids).
  if (!fit && fit.error() == make_error_code(errc::too_few_points) &&
      options.floor_fraction > kPeakupFallbackFloor) {
    PeakFitOptions lower = options;
    lower.floor_fraction = kPeakupFallbackFloor;
    fit = fit_peak(samples, lower);
  }
  if (!fit) return std::unexpected(fit.error());
  PeakupGroupFit out;
  out.fit = *fit;
  out.samples = samples.size();
  Transform t0 = Transform::Identity();
  t0.linear() = r_ref;
  t0.translation() = base_T_flange[ref].translation();
  out.record = make_peakup_record(t0, axes, out.fit);
  return out;
}

std::expected<EdgeGroupFit, std::error_code> fit_edge_group(
    std::span<const Transform> base_T_flange, std::span<const double> amplitude, std::size_t edge,
    const EdgeFitOptions& options) {
  if (base_T_flange.size() != amplitude.size())
    return std::unexpected(make_error_code(errc::bad_argument));
  if (base_T_flange.size() < 6) return std::unexpected(make_error_code(errc::too_few_points));
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (std::size_t k = 0; k < base_T_flange.size(); ++k) {
    if (!finite(base_T_flange[k]) || !std::isfinite(amplitude[k]))
      return std::unexpected(make_error_code(errc::non_finite_input));
    mean += base_T_flange[k].translation();
  }
  mean /= static_cast<double>(base_T_flange.size());
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const auto& t : base_T_flange) {
    const Eigen::Vector3d e = t.translation() - mean;
    scatter += e * e.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  if (!(eig.eigenvalues()(2) > 0))
    return std::unexpected(make_error_code(errc::degenerate_geometry));
  Eigen::Vector3d d = eig.eigenvectors().col(2).normalized();  // largest eigenvalue last
  if (d.dot(base_T_flange.back().translation() - mean) < 0) d = -d;
  std::vector<EdgeSample> samples;
  samples.reserve(base_T_flange.size());
  for (std::size_t k = 0; k < base_T_flange.size(); ++k)
    samples.push_back({(base_T_flange[k].translation() - mean).dot(d), amplitude[k]});
  auto fit = fit_edge(samples, options);
  if (!fit) return std::unexpected(fit.error());
  EdgeGroupFit out;
  out.edge = edge;
  out.fit = *fit;
  out.samples = samples.size();
  Transform t0 = Transform::Identity();
  t0.linear() = base_T_flange.front().linear();
  t0.translation() = mean;
  out.record = make_edge_record(t0, d, out.fit, edge);
  return out;
}

}  // namespace tfcal::core
