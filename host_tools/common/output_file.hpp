// An output file that appears whole or not at all: written to a temporary
// file in the target's folder, every write checked, and renamed over the
// target only by commit() (after flush, fsync and close succeeded). A file
// that is not committed (an error, a refusal, an exception) is removed, and an
// existing target is never touched until the commit.
//
// A target that exists and is not a regular file (a character device such as
// /dev/stdout or /dev/null, a FIFO) is written in place: there is nothing to
// rename over, and every write is still checked (writing to /dev/full fails
// with ENOSPC and says so).
//
// A long-running writer whose readers follow the file as it grows (the
// daemon's records log) asks for Placement::InPlace: the target itself is
// written, every write checked, flushed when asked.
//
// The temporary file is locked (flock) while its writer lives. One that a
// killed run left behind (SIGKILL, a power cut) holds no lock: the first
// OutputFile made in that folder by a later run names each such file on
// stderr (its size, when it was last written, the output it was to become),
// and leaves it alone: it holds what the killed run wrote, never an output.
// host_tools/python/output_file.py writes and finds them the same way.
//
// Every failure throws OutputError with the file's name and the system's
// reason (errno text).
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace rlg::host {

class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class Placement : std::uint8_t {
  Atomic,   ///< a temporary file renamed over the target by commit()
  InPlace,  ///< the target itself, as it grows
};

class OutputFile {
 public:
  /// Create the temporary file beside `target` (or open a non-regular
  /// target, or with Placement::InPlace the target, for writing). Throws
  /// OutputError (for example: the folder does not exist or is not writable).
  explicit OutputFile(std::filesystem::path target, Placement placement = Placement::Atomic);
  ~OutputFile();
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;

  /// Append text. Throws OutputError when the write fails.
  void write(std::string_view text);
  /// Append bytes (a binary capture). Throws OutputError when the write fails.
  void write_bytes(const void* data, std::size_t size) { write(std::string_view(static_cast<const char*>(data), size)); }
  /// Push buffered text to the file (what is written so far survives a
  /// crash in the temporary file, not yet under the target's name).
  void flush();
  /// Flush, fsync, close and rename over the target. Throws OutputError;
  /// after a failed commit the temporary file is removed and the target is
  /// as it was.
  void commit();
  /// Give up: close and remove the temporary file (idempotent; the
  /// destructor does it for a file not committed).
  void discard() noexcept;

  const std::filesystem::path& target() const { return target_; }
  bool committed() const { return committed_; }
  std::uint64_t bytes_written() const { return bytes_; }

 private:
  [[noreturn]] void fail(const char* what, int err);

  std::filesystem::path target_;
  std::filesystem::path temp_;  ///< empty when writing in place
  std::FILE* f_ = nullptr;
  std::uint64_t bytes_ = 0;
  bool committed_ = false;
};

/// The temporary files of killed runs in `dir` (".NAME.tmp-XXXXXX" that no
/// writer holds locked), as "DIR/.NAME.tmp-XXXXXX: N bytes, last written
/// YYYY-MM-DD HH:MM:SS, the unfinished NAME of a run that was killed".
std::vector<std::string> leftover_temporary_files(const std::filesystem::path& dir);

/// The bytes a user may still write on the file system that holds `dir`
/// (statvfs: f_bavail x f_frsize); `dir` need not exist yet (its nearest
/// existing parent is asked). Throws OutputError when it cannot be asked.
std::uint64_t free_bytes(const std::filesystem::path& dir);

/// Refuse, before anything is written, an output of `bytes` that does not
/// fit: throws OutputError "<dir>: not enough free disk space: <what> needs N
/// bytes (x GB), the file system has M bytes (y GB) free".
void require_free_space(const std::filesystem::path& dir, std::uint64_t bytes, std::string_view what);

}  // namespace rlg::host
