#pragma once
// The human view of a combined result object (proto::combined_result_json, docs/method.md): the
// fused and the TOF-only tool side by side. One function for `tfcal solve` and `tfcal result`.
#include <iosfwd>
#include <nlohmann/json.hpp>

namespace tfcal::cli {

/// True for an object with "estimator" (a combined result); false for a plain TOF result.
bool is_combined_result(const nlohmann::json& result);

/// Per quantity the fused value ± σ and the TOF-only value ± σ (the chosen estimator's column
/// marked "result"), axial and lateral σ, the records per kind, the fit summary and the rejected
/// groups. Every number is read from `result`; a missing one prints as "-".
void print_combined_result(const nlohmann::json& result, std::ostream& out);

}  // namespace tfcal::cli
