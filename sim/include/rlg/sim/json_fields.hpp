// Field-by-field reading of a JSON object with errors that name the field's
// full path: scenario files (sim/), rlg-gyrod's configuration, capture
// sidecars (hal/replay) and calibration files (host_tools) share it, and
// read_file() below, which names the file when it cannot be read or parsed.
// Every read marks its key as known; finish() refuses the keys nobody asked
// for. How an error is reported (its exception type, and for example the
// command-line option a value came from) is the Fail policy's: a callable
// `[[noreturn]] void(const std::string& where, const std::string& what)`.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <sstream>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <utility>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

namespace rlg::json_fields {

inline const char* type_name(const nlohmann::json& v) {
  using t = nlohmann::json::value_t;
  switch (v.type()) {
    case t::null: return "null";
    case t::boolean: return "boolean";
    case t::number_integer:
    case t::number_unsigned: return "integer";
    case t::number_float: return "number";
    case t::string: return "string";
    case t::array: return "array";
    case t::object: return "object";
    default: return "value";
  }
}

/// " (14.5)" for a number that is not what was asked, so the message shows it.
inline std::string shown_value(const nlohmann::json& v) {
  return v.is_number() ? fmt::format(" ({})", v.dump()) : std::string();
}

/// nlohmann's exception text without its "[json.exception.parse_error.101] " tag.
inline std::string library_text(const std::exception& e) {
  std::string_view t = e.what();
  if (t.rfind("[json.exception.", 0) == 0) {
    const auto close = t.find("] ");
    if (close != std::string_view::npos) t.remove_prefix(close + 2);
  }
  return std::string(t);
}

/// The whole of a text file into `out`; false with the reason in `why` for a
/// file that is missing, a folder, or cannot be read.
inline bool read_text_file(const std::filesystem::path& file, std::string& out, std::string& why) {
  std::error_code ec;
  const auto st = std::filesystem::status(file, ec);
  if (ec || !std::filesystem::exists(st)) {
    why = "no such file";
    return false;
  }
  if (std::filesystem::is_directory(st)) {
    why = "is a folder, not a file";
    return false;
  }
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    why = "permission denied or unreadable";
    return false;
  }
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) {
    why = "read error";
    return false;
  }
  out = ss.str();
  return true;
}

/// The JSON document of `file`, read whole. A file that is missing, a folder,
/// unreadable or not JSON is `fail(file, reason)` ("is a folder, not a JSON
/// file", "not valid JSON: parse error at line 3, column 1: ..."), never the
/// library's or the stream's own exception. `comments` allows // and /* */.
template <typename Fail>
nlohmann::json read_file(const std::filesystem::path& file, Fail fail, bool comments = false) {
  std::string text, why;
  if (!read_text_file(file, text, why)) {
    fail(file.string(), why == "is a folder, not a file" ? "is a folder, not a JSON file" : "cannot open: " + why);
  }
  try {
    return nlohmann::json::parse(text, nullptr, true, comments);
  } catch (const nlohmann::json::exception& e) {
    fail(file.string(), fmt::format("not valid JSON: {}", library_text(e)));
  }
  return {};  // not reached: fail does not return
}

template <typename Fail>
class FieldReader {
 public:
  using json = nlohmann::json;

  /// `path` is the object's own path ("" at the top, which errors call `root`).
  FieldReader(const json& obj, std::string path, Fail fail, std::string_view root = "configuration")
      : obj_(obj), path_(std::move(path)), fail_(std::move(fail)) {
    if (!obj_.is_object()) {
      fail_(path_.empty() ? std::string(root) : path_, fmt::format("expected an object, got {}", type_name(obj_)));
    }
  }

  std::string field(std::string_view key) const { return path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key); }

  /// Report a problem the reads cannot see (a check across fields).
  [[noreturn]] void fail(const std::string& where, const std::string& what) const { fail_(where, what); }

  /// The value, or nullptr when absent (the key counts as known either way).
  const json* get(std::string_view key) {
    known_.insert(std::string(key));
    return obj_.contains(key) ? &obj_.at(key) : nullptr;
  }
  bool has(std::string_view key) { return get(key) != nullptr; }

  /// A finite number in [lo, hi] (unit in the messages).
  void number(std::string_view key, double& out, double lo, double hi, std::string_view unit) {
    if (const json* v = get(key)) out = number_value(key, *v, lo, hi, unit);
  }
  void optional_number(std::string_view key, std::optional<double>& out, double lo, double hi, std::string_view unit) {
    if (const json* v = get(key)) out = number_value(key, *v, lo, hi, unit);
  }

  /// An integer in [lo, hi] (unit in the messages, if any).
  template <typename T>
  void integer(std::string_view key, T& out, long long lo, long long hi, std::string_view unit = "") {
    const json* v = get(key);
    if (!v) return;
    const std::string u = unit.empty() ? std::string() : fmt::format(" {}", unit);
    if (!v->is_number_integer() && !v->is_number_unsigned()) {
      fail_(field(key), fmt::format("expected an integer in [{}, {}]{}, got {}{}", lo, hi, u, type_name(*v), shown_value(*v)));
    }
    if (v->is_number_unsigned() && v->get<unsigned long long>() > 0x7FFFFFFFFFFFFFFFULL) {
      // Beyond int64: say the value itself, not what it would wrap to.
      fail_(field(key), fmt::format("{}{} is out of range [{}, {}]", v->get<unsigned long long>(), u, lo, hi));
    }
    const long long i = v->get<long long>();
    if (i < lo || i > hi) fail_(field(key), fmt::format("{}{} is out of range [{}, {}]", i, u, lo, hi));
    out = static_cast<T>(i);
  }

  void unsigned64(std::string_view key, std::uint64_t& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_number_unsigned() && !(v->is_number_integer() && v->get<long long>() >= 0)) {
      fail_(field(key), fmt::format("expected a non-negative integer, got {}{}", type_name(*v), shown_value(*v)));
    }
    out = v->get<std::uint64_t>();
  }

  /// Fail naming this field: "<path>.<key>: what".
  [[noreturn]] void fail_field(std::string_view key, const std::string& what) const { fail_(field(key), what); }

  void string(std::string_view key, std::string& out, bool allow_empty = true) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_string()) fail_(field(key), fmt::format("expected a string, got {}", type_name(*v)));
    out = v->get<std::string>();
    if (!allow_empty && out.empty()) fail_(field(key), "must not be empty");
  }

  void boolean(std::string_view key, bool& out) {
    const json* v = get(key);
    if (!v) return;
    if (!v->is_boolean()) fail_(field(key), fmt::format("expected true or false, got {}", type_name(*v)));
    out = v->get<bool>();
  }

  template <typename E>
  void choice(std::string_view key, E& out, std::initializer_list<std::pair<const char*, E>> options) {
    const json* v = get(key);
    if (!v) return;
    std::string allowed;
    for (const auto& [name, value] : options) allowed += fmt::format("{}\"{}\"", allowed.empty() ? "" : ", ", name);
    if (!v->is_string()) fail_(field(key), fmt::format("expected one of {}, got {}", allowed, type_name(*v)));
    const auto s = v->get<std::string>();
    for (const auto& [name, value] : options) {
      if (s == name) {
        out = value;
        return;
      }
    }
    fail_(field(key), fmt::format("\"{}\" is not one of {}", s, allowed));
  }

  /// A nested value (an object to read with its own FieldReader), or nullptr.
  const json* object(std::string_view key) { return get(key); }

  void finish() const {
    std::string allowed;
    for (const auto& k : known_) allowed += fmt::format("{}{}", allowed.empty() ? "" : ", ", k);
    for (const auto& [k, v] : obj_.items()) {
      if (!known_.count(k)) fail_(field(k), fmt::format("unknown field (allowed here: {})", allowed));
    }
  }

 private:
  double number_value(std::string_view key, const json& v, double lo, double hi, std::string_view unit) const {
    if (!v.is_number()) fail_(field(key), fmt::format("expected a number in [{}, {}] {}, got {}", lo, hi, unit, type_name(v)));
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail_(field(key), fmt::format("value is not finite (allowed [{}, {}] {})", lo, hi, unit));
    if (d < lo || d > hi) fail_(field(key), fmt::format("{} is out of range [{}, {}] {}", d, lo, hi, unit));
    return d;
  }

  const json& obj_;
  std::string path_;
  Fail fail_;
  std::set<std::string> known_;
};

}  // namespace rlg::json_fields
