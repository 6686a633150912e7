#pragma once
// The calibration record and its CSV form (docs/record-format.md), shared by the offline tool and
// the daemon's store. Pure text encode/decode: no files, no I/O.
#include <array>
#include <cstddef>
#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tfcal/proto/pose.hpp"

namespace tfcal::proto {

/// What a record observes (docs/record-format.md): a TOF on the plane (the seed paper's record),
/// one sample of a peak-up grid, or one sample of an edge scan. Peak-up and edge samples are raw:
/// their fits (core/fused_records.hpp) are derived from the samples of one `group`.
enum class RecordKind { tof, peakup, edge };

/// "tof", "peakup", "edge".
std::string_view to_string(RecordKind k);
/// The inverse of to_string (exact, lower case); nullopt for anything else.
std::optional<RecordKind> parse_record_kind(std::string_view s);

/// One measurement: the flange pose in the base frame as the controller reports it (Stäubli
/// x,y,z [mm], rx,ry,rz [deg]), the round-trip TOF of the reflector echo [µs] and its amplitude.
struct Record {
  StaubliPose flange;  ///< base_T_flange; CSV columns x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg
  double tof_us = 0;
  double amplitude = 0;
  std::optional<std::array<double, 6>> joints_deg;  ///< j1_deg … j6_deg, all or none
  std::optional<long long> point;                   ///< incidence-point index
  std::optional<std::string> time;                  ///< acquisition time, ISO 8601 text
  RecordKind kind = RecordKind::tof;  ///< CSV `kind` (optional column; empty or absent = tof)
  std::optional<long long> group;     ///< CSV `group`: peak-up / crossing number (peakup, edge)
  std::optional<long long> edge;      ///< CSV `edge`: board edge index ≥ 0 (edge only)
};

/// A parse failure: 1-based line (0 for the whole file), the column name where known, and why.
struct ParseError {
  std::size_t line = 0;
  std::string column;
  std::string message;
  std::string to_string() const;  ///< "line 7, column tof_us: not a number: 'abc'"
};

/// A generic header-named numeric CSV table (comments '#', blank lines skipped, CRLF tolerated).
struct CsvTable {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;  ///< fields as text
  std::vector<std::size_t> lines;              ///< 1-based source line of each row
};

/// Splits into header and rows; every row must have as many fields as the header.
std::expected<CsvTable, ParseError> parse_csv(std::string_view text);

/// Parses one field as a finite double; `what` names the column for the error.
std::expected<double, ParseError> parse_number(std::string_view field, std::size_t line,
                                               std::string_view column);

/// Required columns: x_mm,y_mm,z_mm,rx_deg,ry_deg,rz_deg,tof_us,amplitude (any order);
/// optional: j1_deg…j6_deg (all six), point, time, kind, group, edge (an empty kind/group/edge
/// field is absent). A peakup or edge row needs a group; an edge row needs an edge, any other row
/// must not have one. Unknown or repeated columns are errors.
std::expected<std::vector<Record>, ParseError> parse_records_csv(std::string_view text);

/// Writes the header and one line per record; numbers with enough digits to round-trip.
/// Optional columns appear when any record has them (joints: every record must have them; kind:
/// when any record is not tof), so TOF-only records are written exactly as before.
std::string format_records_csv(const std::vector<Record>& records);

/// Reads a table whose required columns are `columns` (in any order, extra columns are errors)
/// and returns the numbers row by row in the order of `columns`.
std::expected<std::vector<std::vector<double>>, ParseError> parse_numeric_columns(
    std::string_view text, const std::vector<std::string>& columns);

}  // namespace tfcal::proto
