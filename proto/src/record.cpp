#include "tfcal/proto/record.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>

namespace tfcal::proto {
namespace {

std::string_view trim(std::string_view s) {
  const auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\r'; };
  while (!s.empty() && ws(s.front())) s.remove_prefix(1);
  while (!s.empty() && ws(s.back())) s.remove_suffix(1);
  return s;
}

std::vector<std::string> split_fields(std::string_view line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    out.emplace_back(trim(line.substr(start, comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

const std::vector<std::string>& required_columns() {
  static const std::vector<std::string> cols = {"x_mm",   "y_mm",   "z_mm",   "rx_deg",
                                                "ry_deg", "rz_deg", "tof_us", "amplitude"};
  return cols;
}

const std::array<std::string, 6> kJointColumns = {"j1_deg", "j2_deg", "j3_deg",
                                                  "j4_deg", "j5_deg", "j6_deg"};

std::string format_double(double v) {
  char buf[32];
  const auto [end, ec] = std::to_chars(buf, buf + sizeof buf, v);  // shortest round-trip form
  return ec == std::errc{} ? std::string(buf, end) : std::string("nan");
}

// An integer field; empty = absent when `allow_empty`.
std::expected<std::optional<long long>, ParseError> parse_integer(const std::string& f,
                                                                  std::size_t line,
                                                                  const std::string& column,
                                                                  bool allow_empty) {
  if (f.empty() && allow_empty) return std::optional<long long>{};
  long long p = 0;
  std::string_view s = f;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), p);
  if (s.empty() || ec != std::errc{} || end != s.data() + s.size())
    return std::unexpected(ParseError{line, column, "not an integer: '" + f + "'"});
  return std::optional<long long>{p};
}

}  // namespace

std::string_view to_string(RecordKind k) {
  switch (k) {
    case RecordKind::tof:
      return "tof";
    case RecordKind::peakup:
      return "peakup";
    case RecordKind::edge:
      return "edge";
  }
  return "tof";
}

std::optional<RecordKind> parse_record_kind(std::string_view s) {
  for (RecordKind k : {RecordKind::tof, RecordKind::peakup, RecordKind::edge})
    if (s == to_string(k)) return k;
  return std::nullopt;
}

std::string ParseError::to_string() const {
  std::string s;
  if (line > 0) s += "line " + std::to_string(line);
  if (!column.empty()) s += (s.empty() ? "" : ", ") + std::string("column ") + column;
  return s.empty() ? message : s + ": " + message;
}

std::expected<CsvTable, ParseError> parse_csv(std::string_view text) {
  CsvTable t;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  bool have_header = false;
  while (pos <= text.size()) {
    const std::size_t nl = text.find('\n', pos);
    const std::string_view raw =
        text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    ++line_no;
    pos = nl == std::string_view::npos ? text.size() + 1 : nl + 1;
    const std::string_view line = trim(raw);
    if (line.empty() || line.front() == '#') continue;
    auto fields = split_fields(line);
    if (!have_header) {
      for (const auto& f : fields)
        if (f.empty())
          return std::unexpected(ParseError{line_no, "", "empty column name in header"});
      t.header = std::move(fields);
      have_header = true;
      continue;
    }
    if (fields.size() != t.header.size())
      return std::unexpected(ParseError{line_no, "",
                                        "expected " + std::to_string(t.header.size()) +
                                            " fields as in the header, found " +
                                            std::to_string(fields.size())});
    t.rows.push_back(std::move(fields));
    t.lines.push_back(line_no);
  }
  if (!have_header) return std::unexpected(ParseError{0, "", "no header line (file is empty)"});
  return t;
}

std::expected<double, ParseError> parse_number(std::string_view field, std::size_t line,
                                               std::string_view column) {
  double v = 0;
  std::string_view s = field;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || ec != std::errc{} || end != s.data() + s.size())
    return std::unexpected(
        ParseError{line, std::string(column), "not a number: '" + std::string(field) + "'"});
  if (!std::isfinite(v))
    return std::unexpected(
        ParseError{line, std::string(column), "not a finite number: '" + std::string(field) + "'"});
  return v;
}

std::expected<std::vector<std::vector<double>>, ParseError> parse_numeric_columns(
    std::string_view text, const std::vector<std::string>& columns) {
  auto table = parse_csv(text);
  if (!table) return std::unexpected(table.error());
  std::vector<std::size_t> index;
  for (const auto& c : columns) {
    const auto it = std::find(table->header.begin(), table->header.end(), c);
    if (it == table->header.end())
      return std::unexpected(ParseError{0, c, "required column missing from the header"});
    index.push_back(static_cast<std::size_t>(it - table->header.begin()));
  }
  for (const auto& h : table->header)
    if (std::find(columns.begin(), columns.end(), h) == columns.end())
      return std::unexpected(ParseError{0, h, "unknown column"});
  std::vector<std::vector<double>> out;
  for (std::size_t r = 0; r < table->rows.size(); ++r) {
    std::vector<double> row;
    for (std::size_t k = 0; k < columns.size(); ++k) {
      auto v = parse_number(table->rows[r][index[k]], table->lines[r], columns[k]);
      if (!v) return std::unexpected(v.error());
      row.push_back(*v);
    }
    out.push_back(std::move(row));
  }
  return out;
}

std::expected<std::vector<Record>, ParseError> parse_records_csv(std::string_view text) {
  auto table = parse_csv(text);
  if (!table) return std::unexpected(table.error());
  std::map<std::string, std::size_t> col;
  for (std::size_t i = 0; i < table->header.size(); ++i) {
    const std::string& h = table->header[i];
    const bool known =
        std::find(required_columns().begin(), required_columns().end(), h) !=
            required_columns().end() ||
        std::find(kJointColumns.begin(), kJointColumns.end(), h) != kJointColumns.end() ||
        h == "point" || h == "time" || h == "kind" || h == "group" || h == "edge";
    if (!known) return std::unexpected(ParseError{0, h, "unknown column in the header"});
    if (!col.emplace(h, i).second)
      return std::unexpected(ParseError{0, h, "column appears twice in the header"});
  }
  for (const auto& c : required_columns())
    if (!col.contains(c))
      return std::unexpected(ParseError{0, c, "required column missing from the header"});
  const auto joints_present = std::count_if(kJointColumns.begin(), kJointColumns.end(),
                                            [&](const auto& j) { return col.contains(j); });
  if (joints_present != 0 && joints_present != 6)
    return std::unexpected(
        ParseError{0, "j1_deg..j6_deg", "joint columns must be all six or none"});

  std::vector<Record> out;
  out.reserve(table->rows.size());
  for (std::size_t r = 0; r < table->rows.size(); ++r) {
    const auto& row = table->rows[r];
    const std::size_t line = table->lines[r];
    Record rec;
    StaubliPose& pose = rec.flange;
    double* targets[] = {&pose.x_mm,   &pose.y_mm,   &pose.z_mm,  &pose.rx_deg,
                         &pose.ry_deg, &pose.rz_deg, &rec.tof_us, &rec.amplitude};
    for (std::size_t k = 0; k < required_columns().size(); ++k) {
      const std::string& name = required_columns()[k];
      auto v = parse_number(row[col.at(name)], line, name);
      if (!v) return std::unexpected(v.error());
      *targets[k] = *v;
    }
    if (joints_present == 6) {
      std::array<double, 6> j{};
      for (std::size_t k = 0; k < 6; ++k) {
        auto v = parse_number(row[col.at(kJointColumns[k])], line, kJointColumns[k]);
        if (!v) return std::unexpected(v.error());
        j[k] = *v;
      }
      rec.joints_deg = j;
    }
    if (col.contains("point")) {
      const std::string& f = row[col.at("point")];
      long long p = 0;
      const auto [end, ec] = std::from_chars(f.data(), f.data() + f.size(), p);
      if (f.empty() || ec != std::errc{} || end != f.data() + f.size())
        return std::unexpected(ParseError{line, "point", "not an integer: '" + f + "'"});
      rec.point = p;
    }
    if (col.contains("time")) rec.time = row[col.at("time")];
    if (col.contains("kind")) {
      const std::string& f = row[col.at("kind")];
      if (!f.empty()) {
        const auto k = parse_record_kind(f);
        if (!k)
          return std::unexpected(
              ParseError{line, "kind", "unknown record kind '" + f + "' (tof, peakup, edge)"});
        rec.kind = *k;
      }
    }
    for (const char* name : {"group", "edge"}) {
      if (!col.contains(name)) continue;
      auto v = parse_integer(row[col.at(name)], line, name, true);
      if (!v) return std::unexpected(v.error());
      (std::string_view(name) == "group" ? rec.group : rec.edge) = *v;
    }
    const std::string kind(to_string(rec.kind));
    if (rec.kind != RecordKind::tof && !rec.group)
      return std::unexpected(ParseError{line, "group", "a " + kind + " record needs a group"});
    if (rec.kind == RecordKind::edge && !rec.edge)
      return std::unexpected(ParseError{line, "edge", "an edge record needs the board edge index"});
    if (rec.kind != RecordKind::edge && rec.edge)
      return std::unexpected(
          ParseError{line, "edge", "only an edge record has an edge index (this is " + kind + ")"});
    if (rec.edge && *rec.edge < 0)
      return std::unexpected(ParseError{line, "edge", "the board edge index must be >= 0"});
    out.push_back(std::move(rec));
  }
  return out;
}

std::string format_records_csv(const std::vector<Record>& records) {
  const bool joints =
      !records.empty() && std::all_of(records.begin(), records.end(),
                                      [](const Record& r) { return r.joints_deg.has_value(); });
  const bool point = std::any_of(records.begin(), records.end(),
                                 [](const Record& r) { return r.point.has_value(); });
  const bool time = std::any_of(records.begin(), records.end(),
                                [](const Record& r) { return r.time.has_value(); });
  const bool kind = std::any_of(records.begin(), records.end(),
                                [](const Record& r) { return r.kind != RecordKind::tof; });
  const bool group = std::any_of(records.begin(), records.end(),
                                 [](const Record& r) { return r.group.has_value(); });
  const bool edge = std::any_of(records.begin(), records.end(),
                                [](const Record& r) { return r.edge.has_value(); });
  std::string out;
  if (point) out += "point,";
  out += "x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude";
  if (joints)
    for (const auto& j : kJointColumns) out += "," + j;
  if (time) out += ",time";
  if (kind) out += ",kind";
  if (group) out += ",group";
  if (edge) out += ",edge";
  out += '\n';
  for (const auto& r : records) {
    if (point) out += (r.point ? std::to_string(*r.point) : std::string()) + ",";
    const StaubliPose& f = r.flange;
    for (double v : {f.x_mm, f.y_mm, f.z_mm, f.rx_deg, f.ry_deg, f.rz_deg, r.tof_us, r.amplitude}) {
      out += format_double(v);
      out += ',';
    }
    out.pop_back();
    if (joints)
      for (double v : *r.joints_deg) out += "," + format_double(v);
    if (time) out += "," + r.time.value_or("");
    if (kind) out += "," + std::string(to_string(r.kind));
    if (group) out += "," + (r.group ? std::to_string(*r.group) : std::string());
    if (edge) out += "," + (r.edge ? std::to_string(*r.edge) : std::string());
    out += '\n';
  }
  return out;
}

}  // namespace tfcal::proto
