#include "command_line.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <string>

#include <fmt/format.h>

#include "standard_streams.hpp"

namespace rlg::host {

std::optional<int> parse_command_line(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::ParseError& e) {
    std::ostringstream out, err;
    const int code = app.exit(e, out, err);
    write_message(stdout, out.str());
    write_message(stderr, err.str());
    return code == static_cast<int>(CLI::ExitCodes::Success) ? 0 : kUsageExit;
  }
}

namespace {

/// A validator of a number: `ok` says whether the value is allowed, `rule`
/// what is allowed ("above 0", "outside [2, 16]" for the refusal).
CLI::Validator number_validator(std::function<bool(double)> ok, std::string description, std::string refusal) {
  return CLI::Validator(
      [ok = std::move(ok), refusal = std::move(refusal)](std::string& text) -> std::string {
        errno = 0;
        char* end = nullptr;
        const double v = std::strtod(text.c_str(), &end);
        if (text.empty() || end == text.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(v)) {
          return fmt::format("\"{}\" is not a number", text);
        }
        return ok(v) ? std::string() : fmt::format("{} {}", text, refusal);
      },
      std::move(description));
}

}  // namespace

CLI::Validator above(double bound) {
  return number_validator([bound](double v) { return v > bound; }, fmt::format("> {}", bound),
                          fmt::format("is not above {}", bound));
}

CLI::Validator at_least(double bound) {
  return number_validator([bound](double v) { return v >= bound; }, fmt::format(">= {}", bound),
                          fmt::format("is below {}", bound));
}

CLI::Validator within(double lo, double hi) {
  return number_validator([lo, hi](double v) { return v >= lo && v <= hi; }, fmt::format("in [{}, {}]", lo, hi),
                          fmt::format("is outside [{}, {}]", lo, hi));
}

}  // namespace rlg::host
