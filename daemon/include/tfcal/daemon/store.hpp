#pragma once
// The run store: SQLite in WAL mode with synchronous=FULL, one transaction per write, so a record
// is on disk (fsync'd WAL frame) before the run moves on. A crash or power loss loses nothing
// already committed; on open, runs left in an active state are marked 'interrupted'.
//
// Thread-safety: every method may be called from any thread (one connection behind a mutex;
// each call holds it only for its own statement/transaction, never across hardware waits).
#include <array>
#include <expected>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

#include <nlohmann/json.hpp>

#include "tfcal/core/pose.hpp"

struct sqlite3;

namespace tfcal::daemon {

enum class store_errc { open_failed = 1, sql_error, not_found, duplicate };
const std::error_category& store_category() noexcept;
inline std::error_code make_error_code(store_errc e) noexcept {
  return {static_cast<int>(e), store_category()};
}

struct RunRow {
  std::string id;
  std::string cell;
  std::string origin;   ///< "protocol", "pendant", …
  std::string state;    ///< to_string(RunState)
  std::string created;  ///< ISO 8601 UTC
  std::string updated;
  int points_total = 0;
  nlohmann::json config;  ///< the full daemon config the run started with
  nlohmann::json setup;   ///< plane (+ fit RMS), sound speed, TOF offset, nominal tool, probe
  nlohmann::json plan;    ///< planned points (flange poses, joints, water path, tilt)
  std::string error;      ///< reason of the last failure / pause
};

/// One acquisition point, exactly one row per (run, point).
struct StoredRecord {
  std::string run_id;
  int point = 0;
  std::string kind = "tof";  ///< "tof", "peakup", "edge" (proto::RecordKind)
  int group = -1;            ///< peak-up site / edge crossing number; −1 for TOF records
  int edge = -1;             ///< board edge index of an edge record; −1 otherwise
  core::StaubliPose flange;  ///< as the controller reported it after the move
  std::array<double, 6> joints_deg{};
  double tof_us = 0, amplitude_v = 0, snr_db = 0;
  std::string status;  ///< "ok", "no_echo", "unreachable"
  int attempts = 1;    ///< acquisitions made (retries after a missing echo)
  std::string time;    ///< ISO 8601 UTC
};

struct VerificationRow {
  std::string run_id;
  int point = 0;
  double nominal_amplitude_v = 0, calibrated_amplitude_v = 0;
  double nominal_tof_us = 0, calibrated_tof_us = 0;
  std::string time;
};

class Store {
 public:
  /// Opens or creates the database (and its folder). Marks active runs interrupted.
  static std::expected<std::unique_ptr<Store>, std::error_code> open(
      const std::filesystem::path& path, std::string* error = nullptr);
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  /// Runs found active at open and marked interrupted.
  const std::vector<std::string>& interrupted_at_open() const { return interrupted_; }
  const std::filesystem::path& path() const { return path_; }

  std::expected<void, std::error_code> create_run(const RunRow& run);
  std::expected<void, std::error_code> set_state(const std::string& run_id,
                                                 const std::string& state,
                                                 const std::string& error);
  std::expected<void, std::error_code> set_plan(const std::string& run_id,
                                                const nlohmann::json& setup,
                                                const nlohmann::json& plan, int points_total);
  std::expected<RunRow, std::error_code> run(const std::string& run_id) const;
  /// Newest first.
  std::expected<std::vector<RunRow>, std::error_code> runs(int limit) const;

  /// Fails with duplicate if (run, point) is already stored.
  std::expected<void, std::error_code> insert_record(const StoredRecord& r);
  std::expected<std::vector<StoredRecord>, std::error_code> records(
      const std::string& run_id) const;  ///< by point index

  std::expected<void, std::error_code> put_result(const std::string& run_id,
                                                  const nlohmann::json& result);
  std::expected<std::optional<nlohmann::json>, std::error_code> result(
      const std::string& run_id) const;

  std::expected<void, std::error_code> put_verification(const VerificationRow& v);
  std::expected<std::vector<VerificationRow>, std::error_code> verification(
      const std::string& run_id) const;

  /// The last SQLite message, naming the database file.
  std::string last_error() const;

 private:
  Store() = default;
  std::error_code fail(store_errc e, const std::string& what) const;
  std::expected<void, std::error_code> exec(const char* sql);

  mutable std::mutex mutex_;
  sqlite3* db_ = nullptr;
  std::filesystem::path path_;
  std::vector<std::string> interrupted_;
  mutable std::string last_error_;
};

/// ISO 8601 UTC with milliseconds: "2026-12-15T03:15:00.123Z".
std::string utc_now_iso();

}  // namespace tfcal::daemon

template <>
struct std::is_error_code_enum<tfcal::daemon::store_errc> : std::true_type {};
