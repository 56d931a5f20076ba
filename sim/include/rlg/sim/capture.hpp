// Capture files: raw little-endian interleaved int16 (ch1, ch2, ch1, ch2, ...)
// plus a JSON sidecar that names every parameter needed to replay them, and
// the truth files the simulator writes next to them. Reading and checking a
// capture is the replay binding's job (hal/replay/capture_format.hpp).
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <stdexcept>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "rlg/sim/simulator.hpp"

namespace rlg::host {
class OutputFile;
}  // namespace rlg::host

namespace rlg::sim {

class CaptureWriteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The reader of a sample stream went away (EPIPE: SIGPIPE must be ignored).
class StreamClosedError : public CaptureWriteError {
 public:
  using CaptureWriteError::CaptureWriteError;
};

/// Samples to an open descriptor (a pipe on stdout) instead of capture.bin.
struct SampleStream {
  int fd = 1;
  std::string name = "stdout";
};

/// Writes capture.bin + capture.json and the truth CSVs into a folder, each
/// whole or not at all (host_tools' OutputFile: a temporary file beside the
/// target, every write checked, renamed by finish()). A writer destroyed
/// without finish() (an error, a refusal) leaves the folder as it was.
///
/// The truth files never run ahead of the samples: a truth row is written
/// once the samples up to its time are (the simulator reports a block's
/// truth while it makes the block, before write_samples), so a capture cut
/// short, by a signal between blocks or by a stream's reader in the middle
/// of one, keeps the truth of exactly the pairs written.
class CaptureWriter final : public TruthSink {
 public:
  /// Refuses (CaptureWriteError, before anything is created) a capture that
  /// does not fit on the folder's file system: capture_bytes_needed(sim)
  /// against its free space, with both numbers in the message.
  CaptureWriter(const std::filesystem::path& dir, const Simulator& sim);
  /// The samples go to `stream` (every write checked; a closed reader is a
  /// StreamClosedError, after which pairs_written() counts the whole pairs
  /// the stream took and finish() may still be called), the sidecar and the
  /// truth files to `dir`; the sidecar then names the stream (data_stream)
  /// instead of a data_file, and its sample_pairs is what was written.
  CaptureWriter(const std::filesystem::path& dir, const Simulator& sim, SampleStream stream);
  ~CaptureWriter() override;
  CaptureWriter(const CaptureWriter&) = delete;
  CaptureWriter& operator=(const CaptureWriter&) = delete;
  void write_samples(std::span<const std::int16_t> interleaved);
  void on_crossing(const CrossingTruth& c) override;
  void on_period(const PeriodTruth& p) override;
  /// Write the sidecar with the pairs written so far as its sample_pairs (a
  /// run stopped early is a whole, shorter capture) and put every file in
  /// place: capture.bin and the truth files first, the sidecar last (an old
  /// capture.json is removed first, so a failure leaves no sidecar that
  /// describes other data). `extra` goes into the sidecar as "run".
  void finish(const nlohmann::json& extra = {});
  std::int64_t pairs_written() const { return pairs_; }

 private:
  std::filesystem::path dir_;
  const Simulator& sim_;
  std::unique_ptr<host::OutputFile> bin_;
  std::unique_ptr<host::OutputFile> crossings_;
  std::unique_ptr<host::OutputFile> periods_;
  std::int64_t pairs_ = 0;
  std::optional<SampleStream> stream_;
  /// Truth rows whose samples are not written yet, in the order they came.
  struct PendingRow {
    double time_s;
    host::OutputFile* file;
    std::string line;
  };
  std::vector<PendingRow> pending_;
  void open_files(bool with_bin);
  void write_stream(std::span<const std::int16_t> interleaved);
  /// Write the pending rows up to the end of the pairs written.
  void write_truth_so_far();
};

/// The bytes a whole capture of `sim` takes on disk: the samples (4 per
/// pair), and a generous bound on the truth files, the sidecar and the report.
std::uint64_t capture_bytes_needed(const Simulator& sim, bool with_samples = true);

/// The sidecar document for a simulator's capture of `pairs` sample pairs.
nlohmann::json make_sidecar(const Simulator& sim, std::int64_t pairs, const std::string& data_file);

}  // namespace rlg::sim
