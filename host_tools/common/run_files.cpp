#include "run_files.hpp"

#include <sys/stat.h>

#include <optional>

#include <fmt/format.h>

#include "command_line.hpp"

namespace rlg::host {

namespace {

/// What a path is: the device and inode of the file, or of its nearest
/// existing folder with the rest of the path below it.
struct Identity {
  dev_t dev = 0;
  ino_t ino = 0;
  std::string below;  ///< "" when the file itself exists
  bool operator==(const Identity&) const = default;
};

/// std::nullopt for a character device (nothing there to replace).
std::optional<Identity> identity(const std::filesystem::path& path) {
  struct stat sb {};
  if (::stat(path.c_str(), &sb) == 0) {
    if (S_ISCHR(sb.st_mode)) return std::nullopt;
    return Identity{sb.st_dev, sb.st_ino, ""};
  }
  const std::filesystem::path full = std::filesystem::absolute(path).lexically_normal();
  std::filesystem::path folder = full;
  while (folder.has_relative_path()) {
    folder = folder.parent_path();
    if (::stat(folder.c_str(), &sb) == 0) break;
  }
  return Identity{sb.st_dev, sb.st_ino, full.lexically_relative(folder).string()};
}

/// "--raw c/capture.bin", or "c/capture.bin (the data of --capture c/capture.json)".
std::string named(const RunFile& f) {
  return f.role.rfind("--", 0) == 0 ? fmt::format("{} {}", f.role, f.path.string())
                                    : fmt::format("{} ({})", f.path.string(), f.role);
}

}  // namespace

void check_run_files(const std::vector<RunFile>& inputs, const std::vector<RunFile>& outputs) {
  for (const RunFile& o : outputs) {
    if (o.path == "-") {
      throw UsageError(fmt::format("{} -: an output is a file put in place whole when the run is done; give it a "
                                   "name (/dev/stdout writes it as it is made)", o.role));
    }
  }
  std::vector<std::optional<Identity>> in, out;
  for (const RunFile& f : inputs) in.push_back(identity(f.path));
  for (const RunFile& f : outputs) out.push_back(identity(f.path));
  for (std::size_t k = 0; k < outputs.size(); ++k) {
    if (!out[k]) continue;
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      if (in[i] && *in[i] == *out[k]) {
        throw UsageError(fmt::format("{} is the same file as {}: an output never replaces an input (nothing written)",
                                     named(outputs[k]), named(inputs[i])));
      }
    }
    for (std::size_t j = 0; j < k; ++j) {
      if (out[j] && *out[j] == *out[k]) {
        throw UsageError(fmt::format("{} and {} are the same file: each output needs its own (nothing written)",
                                     named(outputs[j]), named(outputs[k])));
      }
    }
  }
}

}  // namespace rlg::host
