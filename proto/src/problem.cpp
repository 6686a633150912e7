#include "tfcal/proto/problem.hpp"

#include <charconv>
#include <map>
#include <optional>

namespace tfcal::proto {
namespace {

std::string num(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  return ec == std::errc{} ? std::string(buf, end) : std::string("nan");
}

template <std::size_t N>
std::string list(const std::array<double, N>& v) {
  std::string s;
  for (std::size_t i = 0; i < N; ++i) s += (i ? "," : "") + num(v[i]);
  return s;
}

std::string_view trim(std::string_view s) {
  const auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!s.empty() && ws(s.front())) s.remove_prefix(1);
  while (!s.empty() && ws(s.back())) s.remove_suffix(1);
  return s;
}

template <std::size_t N>
std::expected<std::array<double, N>, ParseError> parse_list(std::string_view v, std::size_t line,
                                                            const std::string& key) {
  std::array<double, N> out{};
  std::size_t i = 0, start = 0;
  for (;;) {
    const std::size_t comma = v.find(',', start);
    const std::string_view field = trim(v.substr(start, comma - start));
    if (i >= N)
      return std::unexpected(ParseError{line, key, "expected " + std::to_string(N) + " numbers"});
    auto x = parse_number(field, line, key);
    if (!x) return std::unexpected(x.error());
    out[i++] = *x;
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  if (i != N)
    return std::unexpected(ParseError{line, key, "expected " + std::to_string(N) + " numbers"});
  return out;
}

}  // namespace

std::string_view to_string(Estimator e) {
  return e == Estimator::fused ? "fused" : "tof_only";
}

std::optional<Estimator> parse_estimator(std::string_view s) {
  if (s == "fused") return Estimator::fused;
  if (s == "tof_only") return Estimator::tof_only;
  return std::nullopt;
}

std::string format_problem(const ProblemFile& p) {
  std::string s;
  s += "# tfcal calibration problem (docs/problem-format.md); replay: tfcal solve --problem FILE\n";
  s += "format = tfcal-problem " + std::to_string(kProblemFormatVersion) + "\n";
  if (!p.run_id.empty()) s += "run_id = " + p.run_id + "\n";
  s += "plane = " + list(p.plane) + "\n";
  s += "sound_speed_mm_per_us = " + num(p.sound_speed_mm_per_us) + "\n";
  s += "tof_offset_us = " + num(p.tof_offset_us) + "\n";
  s += "nominal_tcp_mm = " + list(p.nominal_tcp_mm) + "\n";
  s += "nominal_axis = " + list(p.nominal_axis) + "\n";
  if (p.robot_position_sigma_mm)
    s += "robot_position_sigma_mm = " + num(*p.robot_position_sigma_mm) + "\n";
  if (p.robot_orientation_sigma_urad)
    s += "robot_orientation_sigma_urad = " + num(*p.robot_orientation_sigma_urad) + "\n";
  if (p.tof_sigma_us) s += "tof_sigma_us = " + num(*p.tof_sigma_us) + "\n";
  if (p.estimator) s += "estimator = " + std::string(to_string(*p.estimator)) + "\n";
  s += "[records]\n";
  s += format_records_csv(p.records);
  return s;
}

std::expected<ProblemFile, ParseError> parse_problem(std::string_view text) {
  ProblemFile p;
  std::map<std::string, bool> seen;
  std::size_t pos = 0, line_no = 0;
  bool records = false;
  while (pos < text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    ++line_no;
    pos = nl == std::string_view::npos ? text.size() : nl + 1;
    const std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') continue;
    if (line == "[records]") {
      records = true;
      break;
    }
    const std::size_t eq = line.find('=');
    if (eq == std::string_view::npos)
      return std::unexpected(ParseError{line_no, "", "expected 'key = value' or [records]"});
    const std::string key(trim(line.substr(0, eq)));
    const std::string_view value = trim(line.substr(eq + 1));
    if (seen[key]) return std::unexpected(ParseError{line_no, key, "key given twice"});
    seen[key] = true;
    const auto scalar = [&](double& out) -> std::optional<ParseError> {
      auto v = parse_number(value, line_no, key);
      if (!v) return v.error();
      out = *v;
      return std::nullopt;
    };
    // A non-negative σ (0 allowed: a noise-free model).
    const auto sigma = [&](std::optional<double>& out) -> std::optional<ParseError> {
      double v = 0;
      if (auto e = scalar(v)) return e;
      if (v < 0) return ParseError{line_no, key, "a sigma must be >= 0"};
      out = v;
      return std::nullopt;
    };
    std::optional<ParseError> err;
    if (key == "format") {
      bool known = false;
      for (int v = kProblemFormatOldestVersion; v <= kProblemFormatVersion; ++v)
        known = known || value == "tfcal-problem " + std::to_string(v);
      if (!known)
        err = ParseError{
            line_no, key,
            "expected 'tfcal-problem N' with N = " + std::to_string(kProblemFormatOldestVersion) +
                ".." + std::to_string(kProblemFormatVersion) + ", found '" + std::string(value) +
                "'"};
    } else if (key == "run_id") {
      p.run_id = value;
    } else if (key == "plane") {
      auto v = parse_list<4>(value, line_no, key);
      if (!v) return std::unexpected(v.error());
      p.plane = *v;
    } else if (key == "sound_speed_mm_per_us") {
      err = scalar(p.sound_speed_mm_per_us);
    } else if (key == "tof_offset_us") {
      err = scalar(p.tof_offset_us);
    } else if (key == "nominal_tcp_mm") {
      auto v = parse_list<3>(value, line_no, key);
      if (!v) return std::unexpected(v.error());
      p.nominal_tcp_mm = *v;
    } else if (key == "nominal_axis") {
      auto v = parse_list<3>(value, line_no, key);
      if (!v) return std::unexpected(v.error());
      p.nominal_axis = *v;
    } else if (key == "robot_position_sigma_mm") {
      err = sigma(p.robot_position_sigma_mm);
    } else if (key == "robot_orientation_sigma_urad") {
      err = sigma(p.robot_orientation_sigma_urad);
    } else if (key == "tof_sigma_us") {
      err = sigma(p.tof_sigma_us);
    } else if (key == "estimator") {
      p.estimator = parse_estimator(value);
      if (!p.estimator)
        err = ParseError{line_no, key,
                         "expected 'fused' or 'tof_only', found '" + std::string(value) + "'"};
    } else {
      err = ParseError{line_no, key, "unknown key"};
    }
    if (err) return std::unexpected(*err);
  }
  for (const char* k :
       {"format", "plane", "sound_speed_mm_per_us", "nominal_tcp_mm", "nominal_axis"})
    if (!seen[k]) return std::unexpected(ParseError{0, k, "missing"});
  if (!records) return std::unexpected(ParseError{0, "", "missing the [records] section"});
  // The CSV's own line numbers restart after [records]; shift them to the file's.
  auto recs = parse_records_csv(text.substr(pos));
  if (!recs) {
    ParseError e = recs.error();
    if (e.line > 0) e.line += line_no;
    return std::unexpected(e);
  }
  p.records = std::move(*recs);
  return p;
}

}  // namespace tfcal::proto
