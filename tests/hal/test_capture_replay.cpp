#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "rlg/hal/replay/capture_format.hpp"
#include "rlg/hal/replay/adc_source.hpp"
#include "rlg/sim/capture.hpp"
#include "rlg/sim/scenario.hpp"
#include "rlg/sim/units.hpp"
#include "rlg/sim/validation.hpp"

using namespace rlg::sim;
using rlg::hal::CaptureError;
using rlg::hal::CaptureInfo;
using rlg::hal::read_capture_info;
namespace fs = std::filesystem;

namespace {

fs::path write_run(const std::string& name, Scenario s) {
  const fs::path dir = fs::temp_directory_path() / ("rlg_capture_" + name);
  fs::remove_all(dir);
  Simulator sim(s);
  CaptureWriter w(dir, sim);
  sim.set_truth_sink(&w);
  std::vector<std::int16_t> buf(2 * 50000);
  for (std::int64_t done = 0; done < sim.total_samples(); done += 50000) {
    const auto n = std::min<std::int64_t>(50000, sim.total_samples() - done);
    std::span<std::int16_t> block(buf.data(), static_cast<std::size_t>(2 * n));
    sim.generate(block);
    w.write_samples(block);
  }
  w.finish();
  return dir;
}

std::vector<std::vector<double>> read_csv(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::getline(in, line);  // header
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    std::stringstream ss(line);
    std::string cell;
    std::vector<double> row;
    while (std::getline(ss, cell, ',')) row.push_back(std::stod(cell));
    rows.push_back(row);
  }
  return rows;
}

std::string error_of(const fs::path& sidecar) {
  try {
    (void)read_capture_info(sidecar);
  } catch (const CaptureError& e) {
    return e.what();
  }
  return {};
}

}  // namespace

TEST(Capture, TruthFilesSatisfyTheCountsIdentity) {
  // dither-free count = input integral + sum of crossing errors (+ ripple), per second.
  Scenario s = load_scenario("paper");
  s.duration_s = 12;
  for (auto model : {NoiseInjectionModel::AngleEnvelope, NoiseInjectionModel::RateEnvelope}) {
    s.noise_model = model;
    const fs::path dir = write_run("identity", s);
    const auto periods = read_csv(dir / "truth_periods.csv");
    const auto crossings = read_csv(dir / "truth_crossings.csv");
    ASSERT_EQ(periods.size(), 12u);
    ASSERT_NEAR(static_cast<double>(crossings.size()), 2 * 359 * 12, 2);
    std::size_t ci = 0;
    double worst = 0, dither_part = 0;
    for (const auto& p : periods) {
      const double t_end = p[1], raw = p[2], dither_free = p[3], input = p[4];
      double sum_err = 0;
      while (ci < crossings.size() && crossings[ci][1] <= t_end) sum_err += crossings[ci++][8];
      worst = std::max(worst, std::fabs(dither_free - input - sum_err / kTwoPi));
      dither_part = std::max(dither_part, std::fabs(raw - dither_free));
    }
    EXPECT_LT(worst, 1e-3) << "fringe";
    if (model == NoiseInjectionModel::RateEnvelope) {
      EXPECT_GT(dither_part, 0.01);  // the dither angle at the period ends is not zero: truth carries it
    }
  }
}

TEST(Capture, SidecarDescribesTheCaptureAndItReadsBack) {
  Scenario s = load_scenario("paper");
  s.duration_s = 0.1;
  const fs::path dir = write_run("sidecar", s);
  const CaptureInfo info = read_capture_info(dir / "capture.json");
  EXPECT_EQ(info.sample_pairs, 200000);
  EXPECT_EQ(info.bits, 14);
  EXPECT_DOUBLE_EQ(info.sample_rate_hz, 2e6);
  EXPECT_EQ(fs::file_size(info.data_file), 800000u);
  // The sidecar holds the whole scenario: it parses back to the same run.
  const Scenario back = parse_scenario(info.sidecar.at("scenario"));
  EXPECT_EQ(to_json(back).dump(), to_json(s).dump());
  // Codes are within the 14-bit range.
  std::ifstream in(info.data_file, std::ios::binary);
  std::vector<std::int16_t> codes(400000);
  in.read(reinterpret_cast<char*>(codes.data()), 800000);
  int lo = 0, hi = 0;
  for (auto c : codes) {
    lo = std::min<int>(lo, c);
    hi = std::max<int>(hi, c);
  }
  EXPECT_GE(lo, -8192);
  EXPECT_LE(hi, 8191);
  EXPECT_GT(hi, 6000);  // 0.8 V of 1 V full scale
}

TEST(Capture, TruncatedOrMalformedCapturesAreRefusedWithTheReason) {
  Scenario s = load_scenario("paper");
  s.duration_s = 0.01;
  const fs::path dir = write_run("bad", s);
  const fs::path side = dir / "capture.json";
  EXPECT_EQ(error_of(side), "");
  // Truncated by 6 bytes: not a whole pair, and short.
  fs::resize_file(dir / "capture.bin", 80000 - 6);
  auto e = error_of(side);
  EXPECT_NE(e.find("holds 79994 bytes but its sidecar capture.json declares 20000 sample pairs = 80000 bytes"),
            std::string::npos) << e;
  EXPECT_NE(e.find("not a whole number of int16 pairs"), std::string::npos) << e;
  EXPECT_NE(e.find("truncated"), std::string::npos) << e;
  // A field missing or of the wrong kind.
  nlohmann::json j = nlohmann::json::parse(std::ifstream(side));
  j.erase("sample_rate_hz");
  std::ofstream(dir / "missing.json") << j.dump();
  EXPECT_NE(error_of(dir / "missing.json").find("sidecar field \"sample_rate_hz\" is missing"), std::string::npos);
  j = nlohmann::json::parse(std::ifstream(side));
  j["format"] = "int24be";
  std::ofstream(dir / "format.json") << j.dump();
  EXPECT_NE(error_of(dir / "format.json").find("format \"int24be\" is not supported"), std::string::npos);
  std::ofstream(dir / "garbage.json") << "{\"format\": ";
  EXPECT_NE(error_of(dir / "garbage.json").find("sidecar is not valid JSON"), std::string::npos);
}

TEST(Replay, ReplaysTheSimulatorsBytesAndRefusesBadRawCaptures) {
  Scenario s = load_scenario("paper");
  s.duration_s = 0.02;
  const fs::path dir = write_run("replay", s);
  rlg::hal::ReplayAdcSource src(read_capture_info(dir / "capture.json"));
  EXPECT_EQ(src.total_pairs(), 40000);
  EXPECT_EQ(src.info().dither_frequency_hz.value_or(0), 359.0);
  // Same bytes as a fresh simulation, in blocks of an odd size.
  Simulator again(s);
  std::vector<std::int16_t> ref(2 * 40000), got;
  again.generate(ref);
  std::vector<std::int16_t> buf(2 * 777);
  std::uint64_t expect_first = 0;
  for (;;) {
    const auto r = src.read(buf);
    EXPECT_EQ(r.first_sample, expect_first);
    got.insert(got.end(), buf.begin(), buf.begin() + 2 * r.pairs);
    expect_first += r.pairs;
    if (r.end) break;
  }
  EXPECT_EQ(got, ref);
  // A raw file described by hand: a partial pair is refused, so are codes out of range.
  std::ofstream(dir / "odd.bin", std::ios::binary).write("\x01\x00\x02\x00\x03", 5);
  try {
    (void)rlg::hal::describe_raw_capture(dir / "odd.bin", 2e6, 14, 1.0);
    FAIL() << "no error";
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("5 bytes is not a whole number of sample pairs"), std::string::npos) << e.what();
  }
  const std::int16_t big[2] = {12000, 0};
  std::ofstream(dir / "big.bin", std::ios::binary).write(reinterpret_cast<const char*>(big), 4);
  rlg::hal::ReplayAdcSource bad(rlg::hal::describe_raw_capture(dir / "big.bin", 2e6, 14, 1.0));
  try {
    (void)bad.read(buf);
    FAIL() << "no error";
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find("sample pair 0 holds code 12000 outside the 14-bit range"), std::string::npos)
        << e.what();
  }
}

namespace {

std::string text_of(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string sidecar_error(const nlohmann::json& j) {
  try {
    (void)rlg::hal::parse_capture_sidecar(j.dump(), "dir/capture.json");
  } catch (const CaptureError& e) {
    return e.what();
  }
  return {};
}

}  // namespace

// Issue 12: sample_pairs 2^62 + 1e7 wrapped the size check, 2^63 was called
// negative, bits 14.5 was accepted, "359" gave the library's type_error text.
TEST(Capture, SidecarFieldsAreRangeCheckedBeforeNarrowingAndNamed) {
  const nlohmann::json good = {{"format", "int16le-interleaved"}, {"channels", 2}, {"sample_rate_hz", 2e6}, {"bits", 14},
                               {"full_scale_v", 1.0}, {"sample_pairs", 1000}, {"data_file", "capture.bin"},
                               {"scenario", {{"dither", {{"frequency_hz", 359.0}}}}}};
  const CaptureInfo info = rlg::hal::parse_capture_sidecar(good.dump(), "dir/capture.json");
  EXPECT_EQ(info.sample_pairs, 1000);
  EXPECT_EQ(info.bits, 14);
  EXPECT_EQ(info.dither_frequency_hz.value_or(0), 359.0);
  EXPECT_EQ(info.data_file, fs::path("dir/capture.bin"));
  auto with = [&](const char* key, const nlohmann::json& v) {
    nlohmann::json j = good;
    j[key] = v;
    return sidecar_error(j);
  };
  const std::string f = "dir/capture.json: sidecar field ";
  EXPECT_EQ(with("sample_pairs", (1ULL << 62) + 10000000ULL),
            f + "\"sample_pairs\": 4611686018437387904 pairs is out of range [0, 2305843009213693952]");
  EXPECT_EQ(with("sample_pairs", 1ULL << 63), f + "\"sample_pairs\": 9223372036854775808 pairs is out of range [0, 2305843009213693952]");
  EXPECT_EQ(with("sample_pairs", -1), f + "\"sample_pairs\": -1 pairs is out of range [0, 2305843009213693952]");
  EXPECT_EQ(with("sample_pairs", 1000.5), f + "\"sample_pairs\": expected an integer in [0, 2305843009213693952] pairs, got number (1000.5)");
  EXPECT_EQ(with("bits", 14.5), f + "\"bits\": expected an integer in [2, 16] bits, got number (14.5)");
  EXPECT_EQ(with("bits", 17), f + "\"bits\": 17 bits is out of range [2, 16]");
  EXPECT_EQ(with("sample_rate_hz", "2000000"), f + "\"sample_rate_hz\": expected a number in [1000, 100000000] Hz, got string");
  EXPECT_EQ(with("sample_rate_hz", nullptr), f + "\"sample_rate_hz\": expected a number in [1000, 100000000] Hz, got null");
  EXPECT_EQ(with("data_file", ""), f + "\"data_file\": must not be empty");
  EXPECT_EQ(with("data_file", 3), f + "\"data_file\": expected a string, got integer");
  EXPECT_EQ(with("channels", 1), "dir/capture.json: \"channels\" must be 2 (ch1, ch2 interleaved), not 1");
  nlohmann::json j = good;
  j["scenario"]["dither"]["frequency_hz"] = "359";
  EXPECT_EQ(sidecar_error(j), f + "\"scenario.dither.frequency_hz\": expected a number in [0.001, 1000000] Hz, got string");
  j.erase("bits");
  EXPECT_EQ(sidecar_error(j), f + "\"bits\" is missing");
  EXPECT_EQ(sidecar_error(nlohmann::json::array()), "dir/capture.json: sidecar is not a JSON object (got array)");
  try {
    (void)read_capture_info(fs::temp_directory_path());
    ADD_FAILURE() << "a folder was read as a sidecar";
  } catch (const CaptureError& e) {
    EXPECT_NE(std::string(e.what()).find(": is a folder, not a capture sidecar"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("underflow"), std::string::npos) << e.what();
  }
}

// A capture writer that is not finished (an error, a refusal, an exception)
// leaves the folder as it was; a finished one is a whole capture even when
// it is shorter than the scenario (the sidecar says what was written).
TEST(Capture, AnUnfinishedWriterLeavesTheFolderAsItWas) {
  Scenario s = load_scenario("paper");
  s.duration_s = 0.02;
  const fs::path dir = write_run("unfinished", s);
  const auto before = fs::file_size(dir / "capture.bin");
  const std::string side_before = text_of(dir / "capture.json");
  {
    Scenario longer = s;
    longer.duration_s = 0.05;
    Simulator sim(longer);
    CaptureWriter w(dir, sim);
    sim.set_truth_sink(&w);
    std::vector<std::int16_t> buf(2 * 20000);
    sim.generate(buf);
    w.write_samples(buf);
  }  // destroyed without finish()
  EXPECT_EQ(fs::file_size(dir / "capture.bin"), before);
  EXPECT_EQ(text_of(dir / "capture.json"), side_before);
  for (const auto& e : fs::directory_iterator(dir)) {
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }
  // Finished early: a whole capture of the pairs written.
  {
    Scenario longer = s;
    longer.duration_s = 0.05;
    Simulator sim(longer);
    CaptureWriter w(dir, sim);
    sim.set_truth_sink(&w);
    std::vector<std::int16_t> buf(2 * 30000);
    sim.generate(buf);
    w.write_samples(buf);
    w.finish();
  }
  const CaptureInfo info = read_capture_info(dir / "capture.json");
  EXPECT_EQ(info.sample_pairs, 30000);
}

TEST(Capture, ACaptureThatDoesNotFitIsRefusedBeforeAnythingIsMade) {
  Scenario s = load_scenario("paper");
  s.duration_s = 1e6;  // 8e12 bytes of samples
  Simulator sim(s);
  EXPECT_GE(rlg::sim::capture_bytes_needed(sim), 8'000'000'000'000ULL);
  EXPECT_EQ(rlg::sim::capture_bytes_needed(sim) - rlg::sim::capture_bytes_needed(sim, false),
            4ULL * static_cast<std::uint64_t>(sim.total_samples()))
      << "the samples: 4 bytes a pair";
  // The truth files: 718 crossings/s of ~130 characters, 1 period/s of ~80: bounded at 200 and 120.
  EXPECT_GT(rlg::sim::capture_bytes_needed(sim, false), 718ULL * 130 * 1'000'000);
  EXPECT_LT(rlg::sim::capture_bytes_needed(sim, false), 2.2 * 359 * 200 * 1e6 + 130 * 1e6);
  const fs::path dir = fs::temp_directory_path() / "rlg_capture_no_room" / "out";
  fs::remove_all(dir.parent_path());
  try {
    CaptureWriter w(dir, sim);
    ADD_FAILURE() << "8 TB were allowed";
  } catch (const CaptureWriteError& e) {
    EXPECT_NE(std::string(e.what()).find("not enough free disk space: the capture (capture.bin and the truth files) needs"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(dir.parent_path()));
}
