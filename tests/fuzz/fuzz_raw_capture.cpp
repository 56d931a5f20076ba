// libFuzzer target: a small random capture through the whole pipeline, the
// way rlg-run replays a raw capture: the input becomes a raw int16 file
// (hal/replay: describe_raw_capture, ReplayAdcSource), the firmware's
// configuration comes from rlg::host::pipeline_config, and the blocks go
// through the shared run loop (rlg::hal::run_blocks). Twice, with two block
// sizes: the records must be identical (the firmware's block-size
// independence: X, Y, Z, G, crossings and the status bits raised at a
// sample), numbered 0, 1, 2, ... with increasing end samples within the
// capture; a code outside the declared bits must be refused with the
// pair it is in, by both runs, and nothing else may be thrown.
//
// Input: 8 header bytes (bits, sample rate, dither frequency, records per
// second, mode, block sizes, length: 512 to 4096 pairs), then the payload: with mode bit 0 a
// synthetic dithered quadrature signal (dither amplitude, rate, offsets and
// noise from the payload), else the payload's own int16 pairs, repeated;
// mode bit 1 keeps the codes inside the bits (clipped), else they are not.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <unistd.h>

#include "rlg/hal/replay/capture_format.hpp"
#include "fuzz_frames.hpp"
#include "pipeline_setup.hpp"
#include "rlg/hal/replay/adc_source.hpp"
#include "rlg/fw/pipeline.hpp"
#include "rlg/fw/status.hpp"
#include "rlg/hal/run_loop.hpp"

namespace {


struct Run {
  std::vector<rlg::fw::OutputRecord> records;
  std::string error;  ///< the CaptureError, if the source refused a code
};

void collect(void* ctx, const rlg::fw::OutputRecord& r) { static_cast<Run*>(ctx)->records.push_back(r); }

Run replay(const rlg::hal::CaptureInfo& info, const rlg::fw::PipelineConfig& cfg, std::size_t block) {
  static auto st = std::make_unique<rlg::fw::PipelineState>();
  Run out;
  RLG_FUZZ_CHECK(rlg::fw::pipeline_init(*st, cfg, rlg::fw::RecordSink{collect, &out}) == rlg::fw::Status::Ok);
  std::vector<std::int16_t> buf(2 * block);
  rlg::hal::ReplayAdcSource src(info);
  try {
    const rlg::hal::RunEnd end = rlg::hal::run_blocks(src, *st, buf, [](const rlg::hal::AdcRead&) { return true; });
    RLG_FUZZ_CHECK(end.status == rlg::fw::Status::Ok);
    RLG_FUZZ_CHECK(end.pairs == static_cast<std::uint64_t>(info.sample_pairs));
  } catch (const rlg::hal::CaptureError& e) {
    out.error = e.what();
  }
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 8) return 0;
  const int bits = 8 + data[0] % 9;
  const double rates[] = {1e5, 2e5, 5e5, 1e6, 2e6};
  const double fs = rates[data[1] % 5];
  // The dither frequency: mostly one the firmware takes at this rate (200 to 800 samples per half
  // cycle, so 16 turnarounds and a front-end fit come within the capture), else anything in
  // [50, 2000] Hz (refusals included).
  const unsigned u = static_cast<unsigned>(data[2] | (data[3] << 8));
  const double fd = (u & 0x8000U) != 0 ? 50.0 + static_cast<double>(u % 1951)
                                       : std::min(2000.0, fs / 400.0 * (0.25 + 0.75 * static_cast<double>(u & 0x7FFFU) / 32767.0));
  const double out_rates[] = {1000, 100, 10, 250, 7, 0.5};
  const double out_rate = out_rates[data[4] % 6];
  const bool synthetic = (data[5] & 1) != 0, clip = (data[5] & 2) != 0;
  const std::size_t sizes[] = {1, 7, 64, 333, 512, 1024};
  const std::size_t block_a = sizes[data[6] % 6], block_b = sizes[(data[6] >> 3) % 6];
  const std::size_t pairs = 512 * (1 + data[7] % 8);  // up to 4096 pairs
  const std::uint8_t* payload = data + 8;
  const std::size_t plen = size - 8;

  rlg::host::FirmwareSettings s = rlg::host::settings_for(fs, bits, fd);
  s.output_rate_hz = out_rate;
  rlg::fw::PipelineConfig cfg;
  try {
    cfg = rlg::host::pipeline_config(s);
  } catch (const rlg::host::SettingsError&) {
    return 0;  // refused with its reason (a dither too fast for the rate, a period not whole): rlg-run's exit 2
  }

  const int lo = -(1 << (bits - 1)), hi = (1 << (bits - 1)) - 1;
  std::vector<std::int16_t> codes(2 * pairs);
  auto byte = [&](std::size_t i) -> int { return plen == 0 ? 0 : payload[i % plen]; };
  if (synthetic) {
    // A dithered gyro as the photodiodes see it: psi = A sin(2 pi fd t) + W t.
    const double kTwoPi = 6.283185307179586;
    const double amp_max = 0.3 * fs / (kTwoPi * fd);  // peak beat 0.3 fs: below Nyquist
    const double A = amp_max * (0.05 + 0.95 * byte(0) / 255.0);
    const double W = (byte(1) - 128) * fs / 2e4;
    const double scale = hi * (0.3 + 0.7 * byte(2) / 255.0);
    const double off1 = (byte(3) - 128) * hi / 512.0, off2 = (byte(4) - 128) * hi / 512.0;
    for (std::size_t k = 0; k < pairs; ++k) {
      const double t = static_cast<double>(k) / fs;
      const double psi = A * std::sin(kTwoPi * fd * t) + W * t;
      const double n1 = (byte(5 + 2 * k) - 128) * 0.02 * scale / 128, n2 = (byte(6 + 2 * k) - 128) * 0.02 * scale / 128;
      double c1 = std::round(scale * std::sin(psi) + off1 + n1), c2 = std::round(scale * std::cos(psi) + off2 + n2);
      if (!clip) {
        c1 *= 1.0 + (byte(7 + k) & 0x80 ? 0.6 : 0.0);  // some codes beyond the bits
      }
      codes[2 * k] = static_cast<std::int16_t>(std::clamp(c1, -32768.0, 32767.0));
      codes[2 * k + 1] = static_cast<std::int16_t>(std::clamp(c2, -32768.0, 32767.0));
    }
  } else {
    for (std::size_t i = 0; i < codes.size(); ++i) {
      codes[i] = static_cast<std::int16_t>(byte(2 * i) | (byte(2 * i + 1) << 8));
    }
  }
  if (clip) {
    for (auto& c : codes) c = static_cast<std::int16_t>(std::clamp<int>(c, lo, hi));
  }
  std::size_t first_bad = codes.size();
  for (std::size_t i = 0; i < codes.size(); ++i) {
    if (codes[i] < lo || codes[i] > hi) {
      first_bad = i;
      break;
    }
  }

  static const std::filesystem::path file =
      std::filesystem::temp_directory_path() / ("rlg_fuzz_raw_" + std::to_string(::getpid()) + ".bin");
  {
    std::ofstream f(file, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(codes.data()), static_cast<std::streamsize>(codes.size() * 2));
    RLG_FUZZ_CHECK(f.good());
  }
  const rlg::hal::CaptureInfo info = rlg::hal::describe_raw_capture(file, fs, bits, 1.0);
  RLG_FUZZ_CHECK(info.sample_pairs == static_cast<std::int64_t>(pairs));
  const Run a = replay(info, cfg, block_a);
  const Run b = replay(info, cfg, block_b);
  if (first_bad < codes.size()) {
    const std::string pair = "sample pair " + std::to_string(first_bad / 2) + " holds code " + std::to_string(codes[first_bad]);
    RLG_FUZZ_CHECK(a.error.find(pair) != std::string::npos && b.error.find(pair) != std::string::npos);
  } else {
    RLG_FUZZ_CHECK(a.error.empty() && b.error.empty());
  }
  // Records made before the refusal (or all of them): the same, in order, within the capture.
  const std::size_t n = std::min(a.records.size(), b.records.size());
  if (a.error.empty()) RLG_FUZZ_CHECK(a.records.size() == b.records.size());
  if (std::getenv("RLG_FUZZ_VERBOSE") != nullptr) {
    std::fprintf(stderr, "bits %d fs %g fd %g rate %g pairs %zu blocks %zu/%zu: %zu/%zu records\n", bits, fs, fd, out_rate, pairs,
                 block_a, block_b, a.records.size(), b.records.size());
  }
  std::uint64_t last_end = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto& x = a.records[i];
    const auto& y = b.records[i];
    RLG_FUZZ_CHECK(x.sequence == i);
    RLG_FUZZ_CHECK(x.end_sample > last_end && x.end_sample <= pairs);
    last_end = x.end_sample;
    const bool same_status = x.status == y.status;  // every bit: the firmware charges each at its samples
    if (std::getenv("RLG_FUZZ_VERBOSE") != nullptr && !(x.end_sample == y.end_sample && x.x_q24 == y.x_q24 && x.y_q16 == y.y_q16 &&
                                                        x.z_q16 == y.z_q16 && same_status && x.crossings == y.crossings)) {
      std::fprintf(stderr, "record %zu (blocks %zu / %zu): end %llu/%llu x %lld/%lld y %lld/%lld z %lld/%lld status %x/%x crossings %u/%u\n",
                   i, block_a, block_b, (unsigned long long)x.end_sample, (unsigned long long)y.end_sample, (long long)x.x_q24,
                   (long long)y.x_q24, (long long)x.y_q16, (long long)y.y_q16, (long long)x.z_q16, (long long)y.z_q16, x.status,
                   y.status, x.crossings, y.crossings);
    }
    if (std::getenv("RLG_FUZZ_VERBOSE") != nullptr) continue;  // every difference printed, none judged
    RLG_FUZZ_CHECK(x.sequence == y.sequence && x.end_sample == y.end_sample && x.x_q24 == y.x_q24 && x.y_q16 == y.y_q16 &&
                   x.z_q16 == y.z_q16 && x.g_q24 == y.g_q24 && same_status && x.crossings == y.crossings);
  }
  return 0;
}
