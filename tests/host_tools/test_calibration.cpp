#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>

#include <fmt/format.h>

#include "../firmware/fw_sim_harness.hpp"
#include "calibration.hpp"
#include "rlg/fw/status.hpp"
#include "fw_record.hpp"
#include "output_file.hpp"
#include "pipeline_setup.hpp"
#include "rlg/fw/pipeline.hpp"
#include "records.hpp"
#include "rlg/sim/scenario.hpp"

using namespace rlg::host;
namespace fs = std::filesystem;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// a, b (counts per sample unit) of a gyro with lock-in W_L (rad/s of beat) and offset angle beta.
void paper_ab(double wl, double beta_deg, double fs_hz, double& a, double& b) {
  const double beta = beta_deg * kPi / 180.0;
  a = wl * std::sin(beta + kPi / 4) * 4 / (2 * kPi) / fs_hz;
  b = wl * std::cos(beta + kPi / 4) * 4 / (2 * kPi) / fs_hz;
}

std::vector<Record> synthetic(double a, double b, double noise, std::size_t n, std::uint32_t seed) {
  std::mt19937 g(seed);
  std::normal_distribution<double> N(0, 1);
  std::vector<Record> r;
  for (std::size_t i = 0; i < n; ++i) {
    const double y = 2000 * N(g), z = 2000 * N(g);
    const double x = 11.8 + a * y + b * z + noise * N(g);
    r.push_back({static_cast<std::uint32_t>(i), 1.0 + i, x, y, z, x, 0, 718});
  }
  return r;
}

std::string error_of(const std::string& text) {
  const fs::path p = fs::temp_directory_path() / "rlg_records_test.csv";
  std::ofstream(p) << text;
  try {
    (void)read_records(p);
  } catch (const RecordsError& e) {
    return e.what();
  }
  return {};
}

}  // namespace

TEST(Calibration, RecoversAAndBWithHonestStandardErrors) {
  double a = 0, b = 0;
  paper_ab(282.742, 30.0, 2e6, a, b);
  CalibrationOptions opt;
  opt.sample_rate_hz = 2e6;
  opt.arcsec_per_count = 2.42219 / 4;
  int within = 0;
  for (std::uint32_t seed = 1; seed <= 40; ++seed) {
    const Calibration c = calibrate(synthetic(a, b, 0.005, 1800, seed), opt);
    within += std::fabs(c.a - a) < 2 * c.a_se && std::fabs(c.b - b) < 2 * c.b_se;
    if (seed == 1) {
      EXPECT_NEAR(*c.lockin_deg_per_h, 109.0, 0.5);
      EXPECT_NEAR(c.offset_angle_deg, 30.0, 0.3);
      EXPECT_NEAR(c.a_se, 0.005 / (2000 * std::sqrt(1800.0)), 5e-8);  // sigma / (sigma_Y sqrt(n))
      EXPECT_GT(c.explained_fraction, 0.99);
      EXPECT_EQ(c.records_used, 1800u);
    }
  }
  EXPECT_GE(within, 30);  // ~2-sigma coverage of both: about 36 of 40
}

// The lock-in and the offset angle with their standard errors (from a, b's
// covariance): over 200 calibrations their errors scatter as the standard
// errors say (the normalised errors' rms within 15 % of 1).
TEST(Calibration, TheLockInAndOffsetAngleComeWithHonestStandardErrors) {
  double a = 0, b = 0;
  paper_ab(282.742, 30.0, 2e6, a, b);
  CalibrationOptions opt;
  opt.sample_rate_hz = 2e6;
  opt.arcsec_per_count = 2.42219 / 4;
  const Calibration first = calibrate(synthetic(a, b, 0.005, 1800, 1), opt);
  double zl = 0, zb = 0;
  const int n = 200;
  for (std::uint32_t seed = 1; seed <= n; ++seed) {
    const Calibration c = calibrate(synthetic(a, b, 0.005, 1800, seed), opt);
    ASSERT_GT(*c.lockin_se_deg_per_h, 0.0);
    ASSERT_GT(c.offset_angle_se_deg, 0.0);
    zl += std::pow((*c.lockin_deg_per_h - 109.0) / *c.lockin_se_deg_per_h, 2);
    zb += std::pow((c.offset_angle_deg - 30.0) / c.offset_angle_se_deg, 2);
  }
  std::printf("lock-in %.4f +- %.4f deg/h, offset angle %.4f +- %.4f deg; normalised error rms over %d: %.3f, %.3f\n",
              *first.lockin_deg_per_h, *first.lockin_se_deg_per_h, first.offset_angle_deg, first.offset_angle_se_deg, n,
              std::sqrt(zl / n), std::sqrt(zb / n));
  EXPECT_NEAR(std::sqrt(zl / n), 1.0, 0.15);
  EXPECT_NEAR(std::sqrt(zb / n), 1.0, 0.15);
}

// Records of a gyro in dynamic lock-in carry dynamic_lockin: calibration is
// refused, and the refusal says why.
TEST(Calibration, RecordsInDynamicLockInAreRefusedWithTheReason) {
  double a = 0, b = 0;
  paper_ab(282.742, 30.0, 2e6, a, b);
  std::vector<Record> r = synthetic(a, b, 0.005, 600, 3);
  for (auto& x : r) x.status = rlg::fw::status_bits::kDynamicLockin;
  CalibrationOptions opt;
  opt.sample_rate_hz = 2e6;
  try {
    (void)calibrate(r, opt);
    ADD_FAILURE() << "calibrated on records in dynamic lock-in";
  } catch (const CalibrationError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("only 0 usable records"), std::string::npos) << m;
    EXPECT_NE(m.find("600 flagged records left out: dynamic_lockin"), std::string::npos) << m;
    EXPECT_NE(m.find("calibrate with noise injection on"), std::string::npos) << m;
  }
}

TEST(Calibration, RefusesWhatCannotBeCalibrated) {
  CalibrationOptions opt;
  opt.sample_rate_hz = 2e6;
  auto msg = [&](const std::vector<Record>& r) {
    try {
      (void)calibrate(r, opt);
    } catch (const CalibrationError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(msg(synthetic(1e-4, 2e-5, 0.02, 30, 1)).find("too short"), std::string::npos);
  auto flat = synthetic(1e-4, 2e-5, 0.02, 600, 2);
  for (auto& r : flat) r.y_samples = r.z_samples = 0;
  EXPECT_NE(msg(flat).find("singular"), std::string::npos);
  auto flagged = synthetic(1e-4, 2e-5, 0.02, 600, 3);
  flagged[10].status = 0x0001;
  flagged[20].status = 0x0200;
  const Calibration c = calibrate(flagged, opt);
  EXPECT_EQ(c.records_excluded, 2u);
  EXPECT_EQ(c.records_used, 598u);
  opt.exclude_flagged = false;
  EXPECT_NE(msg(flagged).find("record 10 has status 0x0001"), std::string::npos);
  opt.sample_rate_hz = 0;
  EXPECT_NE(msg(flagged).find("sample rate"), std::string::npos);
}

TEST(Records, BadFilesAreRefusedWithTheLine) {
  const std::string head = "# rlg-lockin records\n# source: rlg-run\n# sample_rate_hz: 2000000\n# output_rate_hz: 1\n"
                           "# a comment line, and a column description:\n#   x_counts: counts\n"
                           "sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings\n";
  const std::string ok = head + "0,2.0,11.3,-4097.6,-1576.1,11.3,0x0000,718\n1,3.0,11.7,-646.5,1177.4,11.7,0x0000,718\n";
  const fs::path p = fs::temp_directory_path() / "rlg_records_ok.csv";
  std::ofstream(p) << ok;
  const RecordsFile rf = read_records(p);
  ASSERT_EQ(rf.records.size(), 2u);
  EXPECT_DOUBLE_EQ(*rf.sample_rate_hz, 2e6);
  EXPECT_DOUBLE_EQ(*rf.output_rate_hz, 1.0);
  EXPECT_NE(error_of(head + "0,2.0,11.3,-4097.6\n").find(":8: expected 8 fields, found 4 (truncated line?)"), std::string::npos);
  EXPECT_NE(error_of(head + "0,2.0,nan,-4097.6,-1576.1,1,0x0000,718\n").find(":8: field x_counts is not finite"), std::string::npos);
  EXPECT_NE(error_of(head + "0,2.0,abc,-4097.6,-1576.1,1,0x0000,718\n").find(":8: field x_counts is not a number: \"abc\""),
            std::string::npos);
  EXPECT_NE(error_of("seq,x\n0,1\n").find(":1: expected the header"), std::string::npos);
  EXPECT_NE(error_of(head + "0,2.0,1,1,1,1,0x0,1\n2,3.0,1,1,1,1,0x0,1\n").find(":9: sequence 2 does not follow 0"),
            std::string::npos);
  EXPECT_NE(error_of("").find("no header line"), std::string::npos);
}

TEST(Records, TheWriterHeaderIsReadBackByName) {
  RecordsMeta m;
  m.source = "rlg-run";
  m.input = "replaying capture.bin; 2 MHz, in 1 file";  // punctuation in a value does not confuse the reader
  m.sample_rate_hz = 1999999.5;
  m.adc_bits = 12;
  m.dither_frequency_hz = 359.125;
  m.output_rate_hz = 0.25;
  m.sync = "midway";
  m.interpolation = false;
  m.calibration = "cal.json";
  m.extra.emplace_back("operator", "bench 3");
  const fs::path p = fs::temp_directory_path() / "rlg_records_meta.csv";
  fs::remove(p);
  {
    RecordsWriter w(p, m);
    w.add(Record{0, 4.0, 1.5, -2.25, 3.0, 1.5, 0x0201, 718});
    w.add(Record{1, 8.0, 1.75, 2.0, -3.5, 1.75, 0, 719});
    EXPECT_FALSE(fs::exists(p));  // nothing under the name until the commit
    w.commit();
  }
  const RecordsFile rf = read_records(p);
  ASSERT_EQ(rf.records.size(), 2u);
  EXPECT_EQ(rf.meta.source, "rlg-run");
  EXPECT_EQ(rf.meta.input, m.input);
  EXPECT_EQ(*rf.meta.sample_rate_hz, 1999999.5);  // exactly: 17 significant digits
  EXPECT_EQ(*rf.meta.adc_bits, 12);
  EXPECT_EQ(*rf.meta.dither_frequency_hz, 359.125);
  EXPECT_EQ(*rf.output_rate_hz, 0.25);
  EXPECT_EQ(rf.meta.sync, "midway");
  EXPECT_FALSE(*rf.meta.interpolation);
  EXPECT_EQ(rf.meta.calibration, "cal.json");
  ASSERT_EQ(rf.meta.extra.size(), 1u);
  EXPECT_EQ(rf.meta.extra[0].second, "bench 3");
  EXPECT_EQ(rf.records[0].status, 0x0201u);
  EXPECT_EQ(rf.records[1].crossings, 719u);
  // A malformed value in a known field is refused with its line.
  std::ofstream(p) << "# rlg-lockin records\n# sample_rate_hz: 2 MHz\n" << kRecordsHeader << "\n";
  try {
    (void)read_records(p);
    ADD_FAILURE() << "a sample rate that is not a number must be refused";
  } catch (const RecordsError& e) {
    EXPECT_NE(std::string(e.what()).find(":2: header field sample_rate_hz: \"2 MHz\" is not a finite number"), std::string::npos)
        << e.what();
  }
}

TEST(Records, GapsAndRestartsAreCountedWhenAllowed) {
  // A CAN log with records lost and a reset of the gyro: the calibration
  // reads it (counting what is missing), the Allan analysis refuses it.
  const std::string text = "sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings\n"
                           "0,2.0,1,1,1,1,0x0,1\n1,3.0,1,1,1,1,0x0,1\n4,6.0,1,1,1,1,0x0,1\n9,11.0,1,1,1,1,0x0,1\n"
                           "0,2.0,1,1,1,1,0x0,1\n1,3.0,1,1,1,1,0x0,1\n";
  const fs::path p = fs::temp_directory_path() / "rlg_records_gaps.csv";
  std::ofstream(p) << text;
  const RecordsFile rf = read_records(p, Gaps::Allow);
  EXPECT_EQ(rf.records.size(), 6u);
  EXPECT_EQ(rf.gaps, 2u);
  EXPECT_EQ(rf.missing_records, 6u);
  EXPECT_EQ(rf.restarts, 1u);
  EXPECT_THROW((void)read_records(p), RecordsError);
  std::ofstream(p) << "sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings\n"
                      "0,2.0,1,1,1,1,0x0,1\n5,3.0,1,1,1,1,0x0,1\n3,6.0,1,1,1,1,0x0,1\n";
  try {
    (void)read_records(p, Gaps::Allow);
    ADD_FAILURE() << "a sequence going backwards (not to 0) must be refused";
  } catch (const RecordsError& e) {
    EXPECT_NE(std::string(e.what()).find(":4: sequence 3 does not follow 5 (out of order)"), std::string::npos) << e.what();
  }
}

TEST(Calibration, FirmwareRecordsOfTheSimulatedGyroGiveItsLockInAndOffsetAngle) {
  // Two minutes of the paper gyro through the firmware: the calibration must
  // find 109 deg/h and 30 deg (a wrong sign convention would not).
  rlg::sim::Scenario s = rlg::sim::load_scenario("paper");
  s.duration_s = 122;
  const auto h = rlg::test::run_firmware(s, rlg::test::config_for(s));
  std::vector<Record> recs;
  for (const auto& r : h.records) {
    recs.push_back(from_firmware(r, h.fs));
  }
  CalibrationOptions opt;
  opt.sample_rate_hz = h.fs;
  opt.arcsec_per_count = h.derived.fringe_arcsec / 4;
  const Calibration c = calibrate(recs, opt);
  std::printf("lock-in %.3f deg/h, offset angle %.3f deg, from %zu records\n", *c.lockin_deg_per_h, c.offset_angle_deg,
              c.records_used);
  EXPECT_NEAR(*c.lockin_deg_per_h / 109.0, 1.0, 0.02);
  EXPECT_NEAR(c.offset_angle_deg, 30.0, 1.0);

  // The firmware compensating with that calibration (eq. 6 in fixed point):
  // G is exactly X - a Y - b Z to a count's 2^-24, and far quieter than X.
  auto cfg = rlg::test::config_for(s);
  cfg.compensation.a_q40 = std::llround(c.a * 1099511627776.0);
  cfg.compensation.b_q40 = std::llround(c.b * 1099511627776.0);
  cfg.compensation.enabled = true;
  s.seed += 1;  // another run of the same gyro
  s.duration_s = 62;
  const auto hg = rlg::test::run_firmware(s, cfg);
  double sx = 0, sx2 = 0, sg = 0, sg2 = 0;
  int n = 0;
  for (const auto& r : hg.records) {
    if (r.status != 0) continue;
    const double x = r.x_q24 / 16777216.0, g = r.g_q24 / 16777216.0;
    EXPECT_NEAR(g, x - c.a * r.y_q16 / 65536.0 - c.b * r.z_q16 / 65536.0, 1e-5);
    sx += x; sx2 += x * x; sg += g; sg2 += g * g; ++n;
  }
  const double vx = sx2 / n - (sx / n) * (sx / n), vg = sg2 / n - (sg / n) * (sg / n);
  std::printf("per-second std: X %.4f counts, G %.4f counts\n", std::sqrt(vx), std::sqrt(vg));
  EXPECT_LT(std::sqrt(vg), std::sqrt(vx) / 10);
}

TEST(Calibration, OnDeviceEstimateAgreesWithRlgCalibOnTheSameRecords) {
  rlg::sim::Scenario s = rlg::sim::load_scenario("paper");
  s.duration_s = 200;
  auto cfg = rlg::test::config_for(s);
  cfg.estimator.enabled = true;
  cfg.estimator.sub_records = 20;
  cfg.estimator.sub_windows = 8;  // 160-record window, a solve every 20 records
  rlg::hal::SimAdcSource src(s);
  auto st = std::make_unique<rlg::fw::PipelineState>();
  std::vector<rlg::fw::OutputRecord> recs;
  ASSERT_EQ(rlg::fw::pipeline_init(*st, cfg, rlg::fw::RecordSink{[](void* c, const rlg::fw::OutputRecord& r) {
              static_cast<std::vector<rlg::fw::OutputRecord>*>(c)->push_back(r);
            }, &recs}), rlg::fw::Status::Ok);
  std::vector<std::int16_t> buf(2 * 1024);
  ASSERT_EQ(rlg::hal::run_blocks(src, *st, buf).status, rlg::fw::Status::Ok);
  ASSERT_TRUE(st->estimator.valid);
  // The records it was fed (clean but for its own "estimating" flag), and the last window.
  std::vector<Record> fed;
  for (const auto& r : recs) {
    if ((r.status & ~rlg::fw::status_bits::kEstimating) != 0) continue;
    Record h = from_firmware(r, s.sample_rate_hz);
    h.status = 0;
    fed.push_back(h);
  }
  const std::size_t last_solve = fed.size() / 20 * 20;
  ASSERT_GE(last_solve, 160u);
  const std::vector<Record> window(fed.begin() + static_cast<std::ptrdiff_t>(last_solve - 160),
                                   fed.begin() + static_cast<std::ptrdiff_t>(last_solve));
  CalibrationOptions opt;
  opt.sample_rate_hz = s.sample_rate_hz;
  const Calibration c = calibrate(window, opt);
  std::printf("on-device a %.6e b %.6e, rlg-calib a %.6e b %.6e (%u solves)\n", st->estimator.a, st->estimator.b, c.a, c.b,
              st->estimator.solves);
  EXPECT_NEAR(st->estimator.a / c.a, 1.0, 1e-3);
  EXPECT_NEAR(st->estimator.b / c.b, 1.0, 1e-3);
  // After the first solve the records are compensated: G much quieter than X
  // (G has its own mean: a Y + b Z need not average to zero).
  double sx = 0, sx2 = 0, sg = 0, sg2 = 0;
  int n = 0;
  for (const auto& r : recs) {
    if (r.status != 0) continue;
    const double x = r.x_q24 / 16777216.0, g = r.g_q24 / 16777216.0;
    sx += x; sx2 += x * x; sg += g; sg2 += g * g;
    ++n;
  }
  ASSERT_GT(n, 20);
  const double vx = sx2 / n - (sx / n) * (sx / n), vg = sg2 / n - (sg / n) * (sg / n);
  EXPECT_LT(vg, vx / 50);
}

namespace {

const std::string kColumns = "sequence,t_end_s,x_counts,y_samples,z_samples,g_counts,status,crossings\n";

std::string records_error(const std::string& text, Gaps gaps = Gaps::Refuse) {
  std::istringstream in(text);
  try {
    (void)read_records(in, "r.csv", gaps);
  } catch (const RecordsError& e) {
    return e.what();
  }
  return {};
}

std::string calibration_error(const std::string& text, std::optional<double> fs = 2e6) {
  try {
    (void)parse_calibration(text, "cal.json", fs);
  } catch (const CalibrationError& e) {
    return e.what();
  }
  return {};
}

}  // namespace

// Issue 12: a records file cut inside its last field (718 -> 7) was accepted.
TEST(Records, ALastLineWithoutItsNewlineIsRefusedEvenWhenItParses) {
  const std::string two = kColumns + "0,2.0,1,1,1,1,0x0,718\n1,3.0,1,1,1,1,0x0,718\n";
  EXPECT_EQ(records_error(two), "");
  EXPECT_EQ(records_error(two.substr(0, two.size() - 1)),
            "r.csv:3: the last record has no newline: the file was cut short (its last field may be incomplete: "
            "\"1,3.0,1,1,1,1,0x0,718\")");
  EXPECT_NE(records_error(two.substr(0, two.size() - 3)).find("r.csv:3: the last record has no newline"), std::string::npos);
  EXPECT_EQ(records_error(kColumns.substr(0, kColumns.size() - 1)), "") << "a header alone (no records) is not a cut record";
}

TEST(Records, CountsAreWholeNumbersWithin32BitsNeverNarrowed) {
  const auto with = [](const std::string& seq, const std::string& status, const std::string& crossings) {
    return kColumns + "0,2.0,1,1,1,1,0x0,1\n" + seq + ",3.0,1,1,1,1," + status + "," + crossings + "\n";
  };
  EXPECT_EQ(records_error(with("1", "0x8000", "4294967295")), "");
  EXPECT_EQ(records_error(with("1e20", "0x0", "1")), "r.csv:3: field sequence is not a whole number (decimal digits): \"1e20\"");
  EXPECT_EQ(records_error(with("30.5", "0x0", "1")), "r.csv:3: field sequence is not a whole number (decimal digits): \"30.5\"");
  EXPECT_EQ(records_error(with("-1", "0x0", "1")), "r.csv:3: field sequence is not a whole number (decimal digits): \"-1\"");
  EXPECT_EQ(records_error(with("4294967296", "0x0", "1")), "r.csv:3: field sequence = 4294967296 is beyond 32 bits");
  EXPECT_EQ(records_error(with("1", "0x100000000", "1")), "r.csv:3: field status = 0x100000000 is beyond 32 bits");
  EXPECT_EQ(records_error(with("1", "0x1G", "1")),
            "r.csv:3: field status is not a whole number (0x... or decimal digits): \"0x1G\"");
  EXPECT_EQ(records_error(with("1", "0x0", "7.5")), "r.csv:3: field crossings is not a whole number (decimal digits): \"7.5\"");
  EXPECT_EQ(records_error(with("1", "0x0", "99999999999999999999")), "r.csv:3: field crossings = 99999999999999999999 is beyond 32 bits");
}

TEST(Records, TimeMustIncreaseExceptAfterARestart) {
  EXPECT_EQ(records_error(kColumns + "0,2.0,1,1,1,1,0x0,1\n1,2.0,1,1,1,1,0x0,1\n"),
            "r.csv:3: t_end_s 2.0 does not increase (the previous record ends at 2)");
  EXPECT_EQ(records_error(kColumns + "0,2.0,1,1,1,1,0x0,1\n1,1.5,1,1,1,1,0x0,1\n"),
            "r.csv:3: t_end_s 1.5 does not increase (the previous record ends at 2)");
  // A reset of the gyro (sequence back to 0) restarts its time too.
  EXPECT_EQ(records_error(kColumns + "0,2.0,1,1,1,1,0x0,1\n1,3.0,1,1,1,1,0x0,1\n0,2.0,1,1,1,1,0x0,1\n", Gaps::Allow), "");
  EXPECT_NE(records_error(kColumns + "0,2.0,1,1,1,1,0x0,1\n1,3.0,1,1,1,1,0x0,1\n0,2.0,1,1,1,1,0x0,1\n1,1.0,1,1,1,1,0x0,1\n",
                          Gaps::Allow)
                .find("r.csv:5: t_end_s 1.0 does not increase"),
            std::string::npos);
}

// Issue 12: a_q40 = 2^64 - 95564146 was taken as -95564146; a NaN calibration was written.
TEST(CalibrationFile, Q40ValuesAreCheckedBeforeNarrowingAndAgreeWithAAndB) {
  const double a = 8.691508436524513e-05, b = 2.3487233723743935e-05;
  const auto q = [](double v) { return static_cast<long long>(std::llround(v * 1099511627776.0)); };
  const auto file = [&](const std::string& aq, const std::string& bq, const std::string& extra = "") {
    return fmt::format("{{\"a\": {:.17g}, \"b\": {:.17g}, \"a_q40\": {}, \"b_q40\": {}, \"sample_rate_hz\": 2000000.0{}}}", a, b,
                       aq, bq, extra);
  };
  const CalibrationFileValues v = parse_calibration(file(std::to_string(q(a)), std::to_string(q(b))), "cal.json", 2e6);
  EXPECT_EQ(v.a_q40, 95564146);
  EXPECT_EQ(v.b_q40, q(b));
  EXPECT_EQ(v.a, a);
  EXPECT_EQ(*v.sample_rate_hz, 2e6);
  EXPECT_TRUE(v.warning.empty());
  EXPECT_EQ(calibration_error(file(std::to_string(q(a) + 1), std::to_string(q(b) - 1))), "") << "+-1 allowed";
  EXPECT_EQ(calibration_error(file("18446744073613987470", std::to_string(q(b)))),
            "cal.json: a_q40: 18446744073613987470 is beyond +-2199023255 (+-0.002 counts per sample unit, the firmware's "
            "limit): not this gyro's calibration?");
  EXPECT_EQ(calibration_error(file("-95564146", std::to_string(q(b)))),
            fmt::format("cal.json: a_q40: -95564146 disagrees with a = {:.17g}: round(a x 2^40) = 95564146 (both must say "
                        "the same coefficient; was one of them edited?)", a));
  EXPECT_EQ(calibration_error(file(std::to_string(q(a)), "2199023256")).find("cal.json: b_q40: 2199023256 is beyond"), 0u);
  EXPECT_EQ(calibration_error(file("\"95564146\"", std::to_string(q(b)))),
            "cal.json: a_q40: expected an integer (round(coefficient x 2^40)), got string");
  EXPECT_EQ(calibration_error(file(std::to_string(q(a)), "null")),
            "cal.json: b_q40: expected an integer (round(coefficient x 2^40)), got null");
  EXPECT_EQ(calibration_error(file("95564146.0", std::to_string(q(b)))),
            "cal.json: a_q40: expected an integer (round(coefficient x 2^40)), got number (95564146.0)");
  EXPECT_EQ(calibration_error("{\"b_q40\": 1}"),
            "cal.json: a_q40: missing (an integer, round(a x 2^40); write the file with rlg-calib)");
  EXPECT_EQ(calibration_error("[1, 2]"), "cal.json: expected a JSON object (rlg-calib's calibration file), got array");
  EXPECT_EQ(calibration_error("{\"a_q40\": "), "cal.json: not JSON (parse error at line 1, column 11: syntax error while "
                                                "parsing value - unexpected end of input; expected '[', '{', or a literal)");
}

TEST(CalibrationFile, ItsSampleRateMustBeTheRunsAndAFileWithoutOneIsAWarning) {
  const std::string base = "{\"a_q40\": 95564146, \"b_q40\": 25824487";
  EXPECT_EQ(calibration_error(base + ", \"sample_rate_hz\": 1000000}"),
            "cal.json: sample_rate_hz: made at 1000000 Hz, this run samples at 2000000 Hz (a and b are per sample: "
            "calibrate on records of this rate)");
  EXPECT_EQ(calibration_error(base + ", \"sample_rate_hz\": 1000000}", 1e6), "");
  EXPECT_EQ(calibration_error(base + ", \"sample_rate_hz\": \"2e6\"}"),
            "cal.json: sample_rate_hz: expected a number in [1000, 100000000] Hz, got string");
  const CalibrationFileValues v = parse_calibration(base + "}", "cal.json", 2e6);
  EXPECT_EQ(v.warning, "cal.json: no sample_rate_hz: cannot check that it was made at this run's 2000000 Hz (a and b are "
                       "per sample; rlg-calib writes the rate)");
  EXPECT_EQ(v.a, 95564146 / 1099511627776.0) << "a from a_q40 when the file has no a";
  EXPECT_TRUE(parse_calibration(base + "}", "cal.json", std::nullopt).warning.empty()) << "no run rate to compare with";
  try {
    (void)read_calibration_file(fs::temp_directory_path().string());
    ADD_FAILURE() << "a folder was read as a calibration";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find(": is a folder, not a calibration file"), std::string::npos) << e.what();
  }
}

TEST(Calibration, ANonFiniteOrOutOfRangeResultIsRefusedNotWritten) {
  CalibrationOptions opt;
  opt.sample_rate_hz = 2e6;
  opt.min_span_s = 1;
  auto r = synthetic(1e-4, 2e-5, 0.02, 200, 7);
  r[50].x_counts = 1e308;
  try {
    (void)calibrate(r, opt);
    ADD_FAILURE() << "calibrated records with X = 1e308";
  } catch (const CalibrationError& e) {
    EXPECT_NE(std::string(e.what()).find("the regression gives a = "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("largest |X| 1e+308"), std::string::npos) << e.what();
  }
  EXPECT_EQ(coefficient_q40(8.691508436524513e-05, "a"), 95564146);
  EXPECT_EQ(coefficient_q40(-2199023255.0 / 1099511627776.0, "a"), -2199023255LL) << "the limit itself";
  EXPECT_THROW((void)coefficient_q40(-2e-3, "a"), CalibrationError) << "2e-3 x 2^40 rounds to one beyond the limit";
  EXPECT_THROW((void)coefficient_q40(std::nan(""), "a"), CalibrationError);
  EXPECT_THROW((void)coefficient_q40(1e308, "a"), CalibrationError);
  EXPECT_THROW((void)coefficient_q40(2.1e-3, "b"), CalibrationError);
}

TEST(OutputFile, FreeSpaceIsAskedOfTheFileSystemTheFolderWillBeOn) {
  const fs::path missing = fs::temp_directory_path() / "rlg_no_such_dir" / "deeper";
  const std::uint64_t free = free_bytes(missing);  // its nearest existing parent is asked
  EXPECT_GT(free, 0u);
  EXPECT_NO_THROW(require_free_space(missing, 1, "one byte"));
  try {
    require_free_space(missing, free + (1ULL << 40), "the capture");
    ADD_FAILURE() << "a terabyte more than is free was allowed";
  } catch (const OutputError& e) {
    EXPECT_NE(std::string(e.what()).find("not enough free disk space: the capture needs " + std::to_string(free + (1ULL << 40)) +
                                         " bytes"),
              std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(missing.parent_path()));
}

namespace {

/// Records of the firmware on a clean dithered quadrature signal (no lock-in,
/// no noise) at `fs`, fed in blocks of `block` pairs.
std::vector<rlg::fw::OutputRecord> dithered_records(const rlg::fw::PipelineConfig& cfg, double fs, double fd,
                                                    std::size_t pairs, std::size_t block) {
  std::vector<std::int16_t> codes(2 * pairs);
  const double A = 0.25 * fs / (2 * kPi * fd);  // 0.25 rad per sample at the rate peaks
  for (std::size_t k = 0; k < pairs; ++k) {
    const double psi = A * std::sin(2 * kPi * fd * static_cast<double>(k) / fs) + 0.003 * static_cast<double>(k);
    codes[2 * k] = static_cast<std::int16_t>(std::lround(6000 * std::sin(psi)));
    codes[2 * k + 1] = static_cast<std::int16_t>(std::lround(6000 * std::cos(psi)));
  }
  struct Sink {
    static void on(void* ctx, const rlg::fw::OutputRecord& r) { static_cast<std::vector<rlg::fw::OutputRecord>*>(ctx)->push_back(r); }
  };
  std::vector<rlg::fw::OutputRecord> out;
  auto st = std::make_unique<rlg::fw::PipelineState>();
  EXPECT_EQ(rlg::fw::pipeline_init(*st, cfg, rlg::fw::RecordSink{Sink::on, &out}), rlg::fw::Status::Ok);
  for (std::size_t k = 0; k < pairs; k += block) {
    const auto n = static_cast<std::uint32_t>(std::min(block, pairs - k));
    EXPECT_EQ(rlg::fw::pipeline_process(*st, codes.data() + 2 * k, n, k), rlg::fw::Status::Ok);
  }
  return out;
}

}  // namespace

// Found by fuzz_raw_capture: at 200 kHz and 1000 records/s an output instant
// waits longer for its turnarounds than the firmware's 16 raw-counter
// snapshots cover, so with 1024-pair blocks the start-up records (made from
// the raw counter) lose theirs: X = 0, the next record gets the rest, and the
// records depend on the block size. The firmware refuses such a rate
// (OutputRateTooFastForDither) and pipeline_config says why; the
// rates the project uses (up to 1000 records/s at 500 kHz, 1 MHz, 2 MHz) are
// taken and give the same records whatever the blocks.
TEST(PipelineSetup, AnOutputRateTheRawCounterFallbackCannotKeepUpWithIsRefused) {
  FirmwareSettings s = settings_for(2e5, 14, 345.168);
  s.output_rate_hz = 1000;
  try {
    (void)pipeline_config(s);
    ADD_FAILURE() << "1000 records/s at 200 kHz was accepted";
  } catch (const SettingsError& e) {
    EXPECT_EQ(std::string(e.what()),
              "output rate: 1000 records/s is too fast for 200000 Hz: an output instant waits 3960 samples (19.8 output "
              "periods) for its turnarounds, so 21 raw-counter snapshots would be needed and the firmware keeps 16; at most "
              "707.071 records/s at this sample rate and dither frequency");
  }
  s.output_rate_hz = 500;
  const rlg::fw::PipelineConfig ok = pipeline_config(s);
  // The firmware itself refuses it (validate(): the snapshots it keeps), so
  // no caller can run it and get records that depend on the blocks.
  rlg::fw::PipelineConfig fast = ok;
  fast.output_rate_millihz = 1'000'000;
  auto st = std::make_unique<rlg::fw::PipelineState>();
  EXPECT_EQ(rlg::fw::pipeline_init(*st, fast, rlg::fw::RecordSink{}), rlg::fw::Status::OutputRateTooFastForDither);
  rlg::fw::DerivedConfig d{};
  EXPECT_EQ(rlg::fw::validate(fast, d), rlg::fw::Status::OutputRateTooFastForDither);
  EXPECT_EQ(d.fallback_lag_samples + rlg::fw::kMaxBlockSamples, 3960u);  // the wait the message gives
  // Accepted rates: identical records at every block size.
  for (double fs : {5e5, 1e6, 2e6}) {
    FirmwareSettings t = settings_for(fs, 14, 359);
    t.output_rate_hz = 1000;
    const rlg::fw::PipelineConfig c = pipeline_config(t);
    const std::size_t pairs = static_cast<std::size_t>(fs / 10);  // 100 ms: start-up, raw-counter records
    const auto a = dithered_records(c, fs, 359, pairs, 1), b = dithered_records(c, fs, 359, pairs, 1024),
               m = dithered_records(c, fs, 359, pairs, 333);
    ASSERT_EQ(a.size(), b.size()) << fs;
    ASSERT_EQ(a.size(), m.size()) << fs;
    ASSERT_GT(a.size(), 70u) << fs;
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].x_q24, b[i].x_q24) << fs << " Hz, record " << i;
      EXPECT_EQ(a[i].x_q24, m[i].x_q24) << fs << " Hz, record " << i;
    }
  }
}
