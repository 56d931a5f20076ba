#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "rlg/sim/scenario.hpp"
#include "rlg/sim/units.hpp"

using namespace rlg::sim;
using nlohmann::json;

namespace {

json paper_doc() {
  std::filesystem::path base;
  return scenario_document("paper", &base);
}

/// The message of the error parse_scenario raises for `doc`, or "" if none.
std::string error_of(const json& doc) {
  try {
    (void)parse_scenario(doc);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  return {};
}

std::string error_with(const std::string& assignment) {
  json doc = paper_doc();
  apply_override(doc, assignment);
  return error_of(doc);
}

}  // namespace

TEST(Scenario, PaperGyroDerivedQuantities) {
  const Scenario s = load_scenario("paper");
  const Derived d = derive(s);
  // Triangle: K = 4A/(L lambda) = sqrt(3) L / (9 lambda).
  EXPECT_NEAR(d.scale_factor_fringes_per_rad, std::sqrt(3.0) * 0.28 / (9 * 632.8e-9), 1e-6);
  EXPECT_NEAR(d.fringe_arcsec, 2.4222, 1e-4);
  // 109 deg/h of lock-in is 45.0 Hz of beat.
  EXPECT_NEAR(d.lockin_beat_rad_per_s / kTwoPi, 45.0, 0.01);
  EXPECT_NEAR(d.dither_peak_beat_hz, 150e3, 1e-6);
  EXPECT_NEAR(d.dither_amplitude_rad / kRadPerArcsec, 161.08, 0.01);
  // Earth rate, vertical axis at 28.2 deg.
  EXPECT_NEAR(rad_per_s_to_deg_per_h(d.input_rate_rad_per_s), 15.0411 * std::sin(28.2 * kRadPerDeg), 1e-3);
  const Scenario n = load_scenario("paper-noisy");
  EXPECT_DOUBLE_EQ(n.intrinsic_arw_deg_per_rt_h, 3.0e-4);
  EXPECT_EQ(s.adc_bits, 14);
  EXPECT_DOUBLE_EQ(s.sample_rate_hz, 2e6);
}

TEST(Scenario, SquareGeometryAndAmplitudeInArcsec) {
  json doc = paper_doc();
  apply_override(doc, "gyro.geometry=square");
  doc["dither"].erase("peak_beat_hz");
  apply_override(doc, "dither.amplitude_arcsec=100");
  const Scenario s = parse_scenario(doc);
  const Derived d = derive(s);
  EXPECT_NEAR(d.scale_factor_fringes_per_rad, 0.28 / (4 * 632.8e-9), 1e-6);
  EXPECT_NEAR(d.dither_amplitude_rad, 100 * kRadPerArcsec, 1e-15);
}

TEST(Scenario, RoundTripsThroughItsResolvedJson) {
  const Scenario s = load_scenario("paper-noisy");
  const Scenario t = parse_scenario(to_json(s));
  EXPECT_EQ(to_json(s).dump(), to_json(t).dump());
}

TEST(Scenario, UnknownFieldIsNamedWithWhatIsAllowed) {
  const auto e = error_with("dither.noise_injection.modle=1");
  EXPECT_NE(e.find("dither.noise_injection.modle: unknown field (allowed here: model, sigma_percent)"),
            std::string::npos) << e;
  EXPECT_NE(error_with("colour=3").find("colour: unknown field"), std::string::npos);
}

TEST(Scenario, WrongTypeNamesFieldAndExpectation) {
  const auto e = error_with("adc.bits=\"fourteen\"");
  EXPECT_NE(e.find("adc.bits: expected an integer in [8, 16], got string"), std::string::npos) << e;
  const auto f = error_with("adc.bits=14.5");
  EXPECT_NE(f.find("adc.bits: expected an integer"), std::string::npos) << f;
  const auto g = error_with("lockin.rate_deg_per_h=true");
  EXPECT_NE(g.find("lockin.rate_deg_per_h: expected a number in [0, 100000] deg/h, got boolean"), std::string::npos) << g;
}

TEST(Scenario, OutOfRangeAndNonFinite) {
  const auto e = error_with("dither.noise_injection.sigma_percent=35");
  EXPECT_NE(e.find("dither.noise_injection.sigma_percent: 35 is out of range [0, 20] %"), std::string::npos) << e;
  // A number too large for a double, and infinity / NaN put into a document.
  try {
    json doc = paper_doc();
    apply_override(doc, "readout.ch1.noise_v_rms=1e999");
    FAIL() << "no error";
  } catch (const ScenarioError& err) {
    EXPECT_NE(std::string(err.what()).find("readout.ch1.noise_v_rms: value 1e999 is not finite"), std::string::npos)
        << err.what();
  }
  json doc = paper_doc();
  doc["readout"]["ch1"]["noise_v_rms"] = std::numeric_limits<double>::infinity();
  EXPECT_NE(error_of(doc).find("readout.ch1.noise_v_rms: value is not finite"), std::string::npos);
  doc["readout"]["ch1"]["noise_v_rms"] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(error_of(doc).find("readout.ch1.noise_v_rms: value is not finite"), std::string::npos);
  const auto g = error_with("adc.bits=20");
  EXPECT_NE(g.find("adc.bits: 20 is out of range [8, 16]"), std::string::npos) << g;
}

TEST(Scenario, GridTooCoarseForTheLockInIsRefused) {
  json doc = paper_doc();
  apply_override(doc, "dither.peak_beat_hz=1000");
  apply_override(doc, "adc.sample_rate_hz=5000");
  const auto e = error_of(doc);
  EXPECT_NE(e.find("integrator.substeps: 1 grid points per sample leave 0.057 rad of lock-in phase per grid step"),
            std::string::npos) << e;
  apply_override(doc, "integrator.substeps=3");
  EXPECT_EQ(error_of(doc), "");
}

TEST(Scenario, SampleRateThatWouldAliasTheBeatIsRefused) {
  const auto e = error_with("adc.sample_rate_hz=300000");
  EXPECT_NE(e.find("adc.sample_rate_hz: 300000 Hz would alias the beat signal"), std::string::npos) << e;
  EXPECT_EQ(error_with("adc.sample_rate_hz=1000000"), "");  // 1 MHz is fine for 150 kHz
}

TEST(Scenario, ConflictingDitherStrengthAndBadJson) {
  const auto e = error_with("dither.amplitude_arcsec=100");
  EXPECT_NE(e.find("dither: give either peak_beat_hz or amplitude_arcsec, not both"), std::string::npos) << e;
  try {
    (void)parse_scenario_text("{\n  \"seed\": 1,\n  \"adc\": {\"bits\": 14,,}\n}", "broken.json");
    FAIL() << "no error";
  } catch (const ScenarioError& err) {
    const std::string m = err.what();
    EXPECT_NE(m.find("broken.json: not valid JSON"), std::string::npos) << m;
    EXPECT_NE(m.find("line 3"), std::string::npos) << m;
  }
}

TEST(Scenario, DitherOutagesAreCheckedAndRoundTrip) {
  json doc = paper_doc();
  apply_override(doc, R"(dither.outages=[{"start_s": 1, "duration_s": 0.5}, {"start_s": 2, "duration_s": 1, "ring_time_s": 0.1}])");
  const Scenario s = parse_scenario(doc);
  ASSERT_EQ(s.dither_outages.size(), 2u);
  EXPECT_EQ(s.dither_outages[0].ring_time_s, 0.05);  // the default
  EXPECT_EQ(s.dither_outages[1].ring_time_s, 0.1);
  EXPECT_EQ(parse_scenario(to_json(s)).dither_outages.size(), 2u);
  EXPECT_NE(error_with(R"(dither.outages=[{"start_s": 1, "duration_s": 2}, {"start_s": 2.5, "duration_s": 1}])")
                .find("dither.outages[1].start_s: 2.5 s is before the end of the outage before it (3 s)"),
            std::string::npos);
  EXPECT_NE(error_with(R"(dither.outages=[{"start_s": 1, "duration_s": 2, "ring_time_s": 0.001}])")
                .find("dither.outages[0].ring_time_s"),
            std::string::npos);
  EXPECT_NE(error_with(R"(dither.outages={"start_s": 1})").find("dither.outages: expected an array"), std::string::npos);
  EXPECT_NE(error_with(R"(dither.outages=[{"start": 1}])").find("dither.outages[0].start: unknown field"), std::string::npos);
}

TEST(Scenario, RateProfileFileIsCheckedLineByLine) {
  const auto dir = std::filesystem::temp_directory_path() / "rlg_profile_test";
  std::filesystem::create_directories(dir);
  {
    std::ofstream(dir / "good.csv") << "time_s,rate_deg_per_h\n0,10\n5,20\n";
    std::ofstream(dir / "bad.csv") << "time_s,rate_deg_per_h\n0,10\n5,20\n4,30\n";
  }
  json doc = paper_doc();
  doc["input"] = {{"kind", "profile"}, {"file", "good.csv"}};
  const Scenario s = parse_scenario(doc, dir);
  ASSERT_EQ(s.profile.size(), 2u);
  doc["input"]["file"] = "bad.csv";
  try {
    (void)parse_scenario(doc, dir);
    FAIL() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("line 4: time 4 s is not after the previous 5 s"), std::string::npos)
        << e.what();
  }
  doc["input"]["file"] = "missing.csv";
  EXPECT_NE(error_of(doc).find("input.file: cannot open rate profile"), std::string::npos);
  // A device or a folder is refused, not read without end (found by fuzz_scenario's review: /dev/zero).
  doc["input"]["file"] = "/dev/zero";
  EXPECT_EQ(error_of(doc), "input.file: rate profile \"/dev/zero\" is not a regular file");
  doc["input"]["file"] = dir.string();
  EXPECT_NE(error_of(doc).find("is not a regular file"), std::string::npos);
}

TEST(Scenario, OverridesReachNestedFields) {
  json doc = paper_doc();
  apply_override(doc, "adc.bits=12");
  apply_override(doc, "dither.noise_injection.model=rate_envelope");
  const Scenario s = parse_scenario(doc);
  EXPECT_EQ(s.adc_bits, 12);
  EXPECT_EQ(s.noise_model, NoiseInjectionModel::RateEnvelope);
  EXPECT_THROW(apply_override(doc, "novalue"), ScenarioError);
}
