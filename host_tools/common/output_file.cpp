#include "output_file.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <mutex>
#include <set>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "standard_streams.hpp"

namespace rlg::host {

namespace {

/// The output a temporary file was to become: NAME of ".NAME.tmp-XXXXXX"
/// (mkstemp's 6 characters, Python's tempfile's 8), or "" for another file.
std::string output_of_temporary(const std::string& file) {
  const auto at = file.rfind(".tmp-");
  if (file.empty() || file[0] != '.' || at == std::string::npos || at < 2) return "";
  const std::string tail = file.substr(at + 5);
  if (tail.size() < 6 || tail.size() > 8) return "";
  for (const char c : tail) {
    if (std::isalnum(static_cast<unsigned char>(c)) == 0 && c != '_') return "";
  }
  return file.substr(1, at - 1);
}

/// Name the leftovers of `dir` on stderr, the first time this process writes there.
void report_leftovers_once(const std::filesystem::path& dir) {
  struct stat sb {};
  if (::stat(dir.c_str(), &sb) != 0) return;
  static std::mutex mutex;
  static std::set<std::pair<dev_t, ino_t>> reported;
  {
    const std::lock_guard<std::mutex> lock(mutex);
    if (!reported.insert({sb.st_dev, sb.st_ino}).second) return;
  }
  for (const std::string& line : leftover_temporary_files(dir)) {
    message(stderr, "{}: warning: {}\n", program_invocation_short_name, line);
  }
}

}  // namespace

std::vector<std::string> leftover_temporary_files(const std::filesystem::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string output = output_of_temporary(entry.path().filename().string());
    if (output.empty()) continue;
    const int fd = ::open(entry.path().c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) continue;
    struct stat sb {};
    // A writer that is alive holds its temporary file locked.
    const bool abandoned = ::fstat(fd, &sb) == 0 && S_ISREG(sb.st_mode) && ::flock(fd, LOCK_SH | LOCK_NB) == 0;
    ::close(fd);
    if (!abandoned) continue;
    std::tm tm {};
    char when[32] = "?";
    if (::localtime_r(&sb.st_mtime, &tm) != nullptr) std::strftime(when, sizeof when, "%Y-%m-%d %H:%M:%S", &tm);
    found.push_back(fmt::format("{}: {} bytes, last written {}, the unfinished {} of a run that was killed (not an "
                                "output: rename it to keep what it holds, or delete it)",
                                entry.path().string(), sb.st_size, when, output));
  }
  std::sort(found.begin(), found.end());
  return found;
}

OutputFile::OutputFile(std::filesystem::path target, Placement placement) : target_(std::move(target)) {
  if (target_.empty()) throw OutputError("an output file needs a name");
  struct stat sb {};
  const bool exists = ::stat(target_.c_str(), &sb) == 0;
  if (exists && S_ISDIR(sb.st_mode)) throw OutputError(fmt::format("{}: is a folder, not a file", target_.string()));
  if ((exists && !S_ISREG(sb.st_mode)) || placement == Placement::InPlace) {
    // A device or a FIFO: written in place.
    f_ = std::fopen(target_.c_str(), "wb");
    if (f_ == nullptr) fail("cannot open for writing", errno);
    return;
  }
  const std::filesystem::path dir = target_.has_parent_path() ? target_.parent_path() : std::filesystem::path(".");
  report_leftovers_once(dir);
  // (fmt, not operator+: GCC 12 warns falsely about the string concatenation.)
  const std::string pattern = (dir / fmt::format(".{}.tmp-XXXXXX", target_.filename().string())).string();
  std::vector<char> name(pattern.begin(), pattern.end());
  name.push_back('\0');
  const int fd = ::mkostemp(name.data(), O_CLOEXEC);  // not inherited by a child (rlg-paper's plot script)
  if (fd < 0) {
    const int e = errno;
    throw OutputError(fmt::format("{}: cannot create a temporary file in {}: {}", target_.string(), dir.string(),
                                  std::strerror(e)));
  }
  temp_ = name.data();
  // Held until the file is renamed or removed (closing it drops the lock):
  // what tells a later run that this one is alive.
  (void)::flock(fd, LOCK_EX);
  // mkstemp makes it 0600; an output gets the usual mode (0666 less the umask).
  const mode_t mask = ::umask(0);
  ::umask(mask);
  (void)::fchmod(fd, 0666 & ~mask);
  f_ = ::fdopen(fd, "wb");
  if (f_ == nullptr) {
    const int e = errno;
    ::close(fd);
    ::unlink(temp_.c_str());
    fail("cannot open the temporary file", e);
  }
}

OutputFile::~OutputFile() {
  if (!committed_) discard();
}

void OutputFile::fail(const char* what, int err) {
  const std::string msg = fmt::format("{}: {}: {}", target_.string(), what, std::strerror(err));
  discard();
  throw OutputError(msg);
}

void OutputFile::write(std::string_view text) {
  if (f_ == nullptr) throw OutputError(fmt::format("{}: write after the file was closed", target_.string()));
  if (text.empty()) return;
  errno = 0;
  if (std::fwrite(text.data(), 1, text.size(), f_) != text.size()) fail("write failed", errno != 0 ? errno : EIO);
  bytes_ += text.size();
}

void OutputFile::flush() {
  if (f_ == nullptr) return;
  errno = 0;
  if (std::fflush(f_) != 0) fail("write failed", errno != 0 ? errno : EIO);
}

void OutputFile::commit() {
  if (committed_) return;
  if (f_ == nullptr) throw OutputError(fmt::format("{}: commit after the file was discarded", target_.string()));
  flush();
  if (!temp_.empty() && ::fsync(::fileno(f_)) != 0) fail("fsync failed", errno);
  std::FILE* f = f_;
  f_ = nullptr;
  errno = 0;
  if (std::fclose(f) != 0) {
    const int e = errno != 0 ? errno : EIO;
    if (!temp_.empty()) ::unlink(temp_.c_str());
    temp_.clear();
    throw OutputError(fmt::format("{}: close failed: {}", target_.string(), std::strerror(e)));
  }
  if (!temp_.empty() && ::rename(temp_.c_str(), target_.c_str()) != 0) {
    const int e = errno;
    ::unlink(temp_.c_str());
    temp_.clear();
    throw OutputError(fmt::format("{}: cannot rename the finished file into place: {}", target_.string(), std::strerror(e)));
  }
  temp_.clear();
  committed_ = true;
}

void OutputFile::discard() noexcept {
  if (f_ != nullptr) {
    std::fclose(f_);
    f_ = nullptr;
  }
  if (!temp_.empty()) {
    ::unlink(temp_.c_str());
    temp_.clear();
  }
}

std::uint64_t free_bytes(const std::filesystem::path& dir) {
  std::filesystem::path p = dir.empty() ? std::filesystem::path(".") : dir;
  std::error_code ec;
  // The folder may not exist yet: ask the file system it will be made on.
  while (!std::filesystem::exists(p, ec) && p.has_parent_path() && p.parent_path() != p) p = p.parent_path();
  if (!std::filesystem::exists(p, ec)) p = ".";
  struct statvfs st {};
  if (::statvfs(p.c_str(), &st) != 0) {
    const int e = errno;
    throw OutputError(fmt::format("{}: cannot ask the file system for its free space: {}", p.string(), std::strerror(e)));
  }
  return static_cast<std::uint64_t>(st.f_bavail) * static_cast<std::uint64_t>(st.f_frsize);
}

void require_free_space(const std::filesystem::path& dir, std::uint64_t bytes, std::string_view what) {
  const std::uint64_t free = free_bytes(dir);
  if (bytes > free) {
    throw OutputError(fmt::format("{}: not enough free disk space: {} needs {} bytes ({:.3g} GB), the file system has {} "
                                  "bytes ({:.3g} GB) free", dir.string(), what, bytes, static_cast<double>(bytes) / 1e9,
                                  free, static_cast<double>(free) / 1e9));
  }
}

}  // namespace rlg::host
