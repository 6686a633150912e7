#pragma once
// `tfcal` client verbs for a running tfcald (docs/protocol.md): status, start, abort, result,
// watch. A small blocking Asio TCP client with a deadline on every exchange.
#include <CLI/CLI.hpp>
#include <iosfwd>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>

namespace tfcal::cli {

struct ClientCommands;

/// The human view of a RESULT object (`tfcal result`): a combined fused + TOF-only object through
/// print_combined_result (result_view.hpp), an older TOF-only object as before.
void print_result(const nlohmann::json& result, std::ostream& out);

/// Adds the client subcommands (and their --host/--port/--timeout options) to `app`.
std::shared_ptr<ClientCommands> add_client_commands(CLI::App& app);

/// Runs the client subcommand that was parsed, if any (std::nullopt: none of them).
/// Exit codes: 0 ok; 1 the daemon refused (ERR) or the run did not end done; 2 bad input;
/// 4 the daemon is unreachable or did not answer in time.
std::optional<int> run_client_command(const ClientCommands& commands, std::ostream& out,
                                      std::ostream& err);

}  // namespace tfcal::cli
