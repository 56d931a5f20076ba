// The command line of the host programs, refused the same way everywhere:
// exit code 2 (kUsageExit) for any refusal, CLI11's own included (it would
// exit 104, 105, 106, 109 or 114 by itself), with a reason a person reads:
// the option, the value and the range as numbers ("--fs: 0 is not above 0",
// "--bits: 17 is outside [2, 16]"), not CLI11's 309-digit bound of a double.
#pragma once

#include <optional>
#include <stdexcept>

#include <CLI/CLI.hpp>

namespace rlg::host {

/// The exit code of a refused command line or configuration.
inline constexpr int kUsageExit = 2;

/// A refusal found after parsing (outputs that are the same file as an input,
/// a data stream on a closed descriptor, ...): what() names the options and
/// files; the program prints it and exits kUsageExit, nothing written.
class UsageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parse; std::nullopt to go on, or the exit code to return now: 0 after
/// --help (printed), kUsageExit after a refusal (printed with its reason).
std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv);

/// Validators whose refusals print the value and the bounds as they were
/// written ("1e-09", "100000000"); a value that is not a number says so.
CLI::Validator above(double bound);             ///< > bound
CLI::Validator at_least(double bound);          ///< >= bound
CLI::Validator within(double lo, double hi);    ///< in [lo, hi]

}  // namespace rlg::host
