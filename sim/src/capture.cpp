#include "rlg/sim/capture.hpp"

#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>

#include <fmt/format.h>

#include "output_file.hpp"

#include "rlg/sim/units.hpp"

namespace rlg::sim {

namespace {
constexpr const char* kFormat = "int16le-interleaved";  // hal/replay/capture_format.hpp reads it
}  // namespace

nlohmann::json make_sidecar(const Simulator& sim, std::int64_t pairs, const std::string& data_file) {
  const auto& sc = sim.scenario();
  const auto& d = sim.derived();
  return {
      {"format", kFormat},
      {"channels", 2},
      {"channel_names", {"ch1", "ch2"}},
      {"justification", "right"},
      {"data_file", data_file},
      {"sample_rate_hz", sc.sample_rate_hz},
      {"bits", sc.adc_bits},
      {"full_scale_v", sc.adc_full_scale_v},
      {"sample_pairs", pairs},
      {"seed", sc.seed},
      {"source", "rlg-sim"},
      {"derived",
       {{"scale_factor_fringes_per_rad", d.scale_factor_fringes_per_rad},
        {"fringe_arcsec", d.fringe_arcsec},
        {"lockin_beat_rad_per_s", d.lockin_beat_rad_per_s},
        {"dither_amplitude_arcsec", d.dither_amplitude_rad / kRadPerArcsec},
        {"dither_peak_beat_hz", d.dither_peak_beat_hz},
        {"input_rate_deg_per_h", rad_per_s_to_deg_per_h(d.input_rate_rad_per_s)}}},
      {"scenario", to_json(sc)},
  };
}

std::uint64_t capture_bytes_needed(const Simulator& sim, bool with_samples) {
  const auto& sc = sim.scenario();
  const auto pairs = static_cast<std::uint64_t>(std::max<std::int64_t>(sim.total_samples(), 0));
  // Truth rows: at most ~200 characters per crossing (2 f_d T of them, plus
  // noise-injection slack), ~120 per period; the sidecar and report ~64 kB.
  const double crossings = 2.2 * sc.dither_frequency_hz * sc.duration_s + 16;
  const double periods = sc.duration_s / sc.truth_period_s + 2;
  const double text = 200.0 * crossings + 120.0 * periods + 65536.0;
  return (with_samples ? 4 * pairs : 0) + static_cast<std::uint64_t>(text);
}

CaptureWriter::CaptureWriter(const std::filesystem::path& dir, const Simulator& sim) : dir_(dir), sim_(sim) {
  open_files(true);
}

CaptureWriter::CaptureWriter(const std::filesystem::path& dir, const Simulator& sim, SampleStream stream)
    : dir_(dir), sim_(sim), stream_(std::move(stream)) {
  open_files(false);
}

void CaptureWriter::open_files(bool with_bin) {
  try {
    host::require_free_space(dir_, capture_bytes_needed(sim_, with_bin),
                             with_bin ? "the capture (capture.bin and the truth files)" : "the truth files");
  } catch (const host::OutputError& e) {
    throw CaptureWriteError(e.what());
  }
  std::error_code ec;
  std::filesystem::create_directories(dir_, ec);
  if (ec) throw CaptureWriteError(fmt::format("{}: cannot create the output folder: {}", dir_.string(), ec.message()));
  try {
    if (with_bin) bin_ = std::make_unique<host::OutputFile>(dir_ / "capture.bin");
    crossings_ = std::make_unique<host::OutputFile>(dir_ / "truth_crossings.csv");
    periods_ = std::make_unique<host::OutputFile>(dir_ / "truth_periods.csv");
    crossings_->write("index,time_s,direction,psi_lock_rad,psi_dd_rad_per_s2,psi_h1_rad,psi_h2_rad,lockin_rad_per_s,"
                      "error_rad\n");
    periods_->write("index,t_end_s,raw_fringes,dither_free_fringes,input_fringes,dither_angle_end_arcsec,intrinsic_fringes\n");
  } catch (const host::OutputError& e) {
    throw CaptureWriteError(e.what());
  }
}

CaptureWriter::~CaptureWriter() = default;  // files not finished are removed by OutputFile

void CaptureWriter::write_samples(std::span<const std::int16_t> interleaved) {
  static_assert(std::endian::native == std::endian::little, "capture writer assumes a little-endian host");
  if (stream_) {
    write_stream(interleaved);
  } else {
    try {
      bin_->write_bytes(interleaved.data(), interleaved.size() * sizeof(std::int16_t));
    } catch (const host::OutputError& e) {
      throw CaptureWriteError(e.what());
    }
    pairs_ += static_cast<std::int64_t>(interleaved.size() / 2);
  }
  write_truth_so_far();
}

void CaptureWriter::write_stream(std::span<const std::int16_t> interleaved) {
  const auto* p = reinterpret_cast<const unsigned char*>(interleaved.data());
  const std::size_t n = interleaved.size() * sizeof(std::int16_t);
  for (std::size_t done = 0; done < n;) {
    const ssize_t w = ::write(stream_->fd, p + done, n - done);
    if (w > 0) {
      done += static_cast<std::size_t>(w);
      continue;
    }
    if (w < 0 && errno == EINTR) continue;
    const int err = w < 0 ? errno : 0;
    pairs_ += static_cast<std::int64_t>(done / 4);  // the whole pairs the stream took
    if (err == EPIPE) {
      write_truth_so_far();
      throw StreamClosedError(fmt::format("{}: the reader closed the stream (broken pipe) after {} sample pairs",
                                          stream_->name, pairs_));
    }
    throw CaptureWriteError(fmt::format("{}: write failed after {} sample pairs: {}", stream_->name, pairs_,
                                        err != 0 ? std::strerror(err) : "nothing written"));
  }
  pairs_ += static_cast<std::int64_t>(interleaved.size() / 2);
}

void CaptureWriter::write_truth_so_far() {
  const double written_s = static_cast<double>(pairs_) / sim_.scenario().sample_rate_hz;
  try {
    for (const PendingRow& row : pending_) {
      if (row.time_s <= written_s) row.file->write(row.line);
    }
  } catch (const host::OutputError& e) {
    throw CaptureWriteError(e.what());
  }
  std::erase_if(pending_, [written_s](const PendingRow& row) { return row.time_s <= written_s; });
}

void CaptureWriter::on_crossing(const CrossingTruth& c) {
  pending_.push_back({c.time_s, crossings_.get(),
                      fmt::format("{},{:.12f},{},{:.12f},{:.9e},{:.12f},{:.12f},{:.9f},{:.12e}\n", c.index, c.time_s,
                                  c.direction, c.psi_lock_rad, c.psi_dd_rad_per_s2, c.psi_h1_rad, c.psi_h2_rad,
                                  c.lockin_rad_per_s, c.error_rad)});
}

void CaptureWriter::on_period(const PeriodTruth& p) {
  pending_.push_back({p.t_end_s, periods_.get(),
                      fmt::format("{},{:.9f},{:.12f},{:.12f},{:.12f},{:.9f},{:.12e}\n", p.index, p.t_end_s,
                                  p.raw_fringes, p.dither_free_fringes, p.input_fringes, p.dither_angle_end_arcsec,
                                  p.intrinsic_fringes)});
}

void CaptureWriter::finish(const nlohmann::json& extra) {
  write_truth_so_far();  // rows past the last pair written are not the capture's
  pending_.clear();
  nlohmann::json side = make_sidecar(sim_, pairs_, "capture.bin");
  if (stream_) {
    side.erase("data_file");  // nothing on disk to replay: the sidecar says where the samples went
    side["data_stream"] = stream_->name;
  }
  side["truth_files"] = {{"crossings", "truth_crossings.csv"}, {"periods", "truth_periods.csv"}};
  if (!extra.is_null()) side["run"] = extra;
  try {
    host::OutputFile js(dir_ / "capture.json");
    js.write(side.dump(2) + "\n");
    js.flush();  // a full disk shows here, before anything is renamed
    std::error_code ec;
    std::filesystem::remove(dir_ / "capture.json", ec);  // no old sidecar beside the new data, whatever happens next
    if (bin_) bin_->commit();
    crossings_->commit();
    periods_->commit();
    js.commit();
  } catch (const host::OutputError& e) {
    throw CaptureWriteError(e.what());
  }
}

}  // namespace rlg::sim
