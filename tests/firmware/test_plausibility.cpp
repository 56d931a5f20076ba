// Signal plausibility on the simulator's captures, genuine and broken:
//   - no_valid_signal: noise, a dead channel, a channel at a rail or
//     carrying noise raise it within its time, and the records then claim no
//     crossings; never on a genuine variant (the stopped dither included);
//   - dither_frequency_off: a wrong sample rate or nominal dither frequency
//     (more than 5 %) raises it; a genuine variant never;
//   - orientation_reversed: swapped or inverted channels, judged against
//     the calibration in force, raise it; the normal wiring and a rotation
//     of the channels never; and without a reference the mirrored capture is
//     exactly a genuine gyro turning the other way (why a reference is
//     needed at all).
// Each test prints what it measured (the margins).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "fw_sim_harness.hpp"
#include "rlg/hal/replay/memory_adc_source.hpp"
#include "plausibility_sources.hpp"
#include "rlg/sim/scenario.hpp"

using namespace rlg;
namespace sb = rlg::fw::status_bits;

namespace {

sim::Scenario paper(double d) {
  sim::Scenario s = sim::load_scenario("paper");
  s.duration_s = d;
  return s;
}

double rate_for_beat_deg_per_h(const sim::Scenario& s, double beat_hz) {
  return sim::rad_per_s_to_deg_per_h(beat_hz / sim::derive(s).scale_factor_fringes_per_rad);
}

/// The genuine signals: every variant the firmware is measured on
/// (test_pipeline_vs_truth.cpp), paper-noisy, a clipped ADC and a stopped
/// dither.
struct Variant {
  std::string name;
  void (*apply)(sim::Scenario&);
};
const std::vector<Variant>& genuine() {
  static const std::vector<Variant> v = {
      {"paper", [](sim::Scenario&) {}},
      {"paper_noisy", [](sim::Scenario& s) { s = sim::load_scenario("paper-noisy"); }},
      {"rate_envelope", [](sim::Scenario& s) { s.noise_model = sim::NoiseInjectionModel::RateEnvelope; }},
      {"adc12", [](sim::Scenario& s) { s.adc_bits = 12; }},
      {"quad2deg", [](sim::Scenario& s) { s.quadrature_error_deg = 2.0; }},
      {"bandwidth300k", [](sim::Scenario& s) { s.ch1.bandwidth_hz = s.ch2.bandwidth_hz = 300e3; }},
      {"bandwidth_mismatch", [](sim::Scenario& s) { s.ch1.bandwidth_hz = 300e3; s.ch2.bandwidth_hz = 250e3; }},
      {"fs1MHz", [](sim::Scenario& s) { s.sample_rate_hz = 1e6; }},
      {"half_bias", [](sim::Scenario& s) {
         s.input_kind = sim::InputKind::Constant;
         s.constant_rate_deg_per_h = rate_for_beat_deg_per_h(s, 0.5 * 150e3);
       }},
      {"adc_clip", [](sim::Scenario& s) { s.ch1.amplitude_v = 1.15; }},
      {"dither_stopped", [](sim::Scenario& s) {
         s.dither_peak_beat_hz = 0.0;
         s.noise_injection_percent = 0.0;
       }},
  };
  return v;
}

/// What a run showed: the records, every ellipse verdict of the front end,
/// and when each bit was first raised (stream sample at the end of the
/// block that raised it, or of the first record carrying it; -1 never).
struct Observed {
  std::vector<fw::OutputRecord> records;
  std::uint32_t verdicts = 0, no_ellipse = 0;   ///< ellipse verdicts; of them, conics that were no ellipse
  double residual_min = 1e9, residual_max = 0;  ///< rms(rho^2 - 1) over the fits that found an ellipse
  std::int64_t first_no_signal = -1;            ///< the block that first raised no_valid_signal (also in the base period)
  std::int64_t first_frequency_off = -1;        ///< the block whose watchdog first said so
  std::int64_t first_reversed = -1;             ///< the first record that carries it
  std::uint64_t analysed = 0;                   ///< crossings the pipeline analysed
  double measured_dither_hz = 0;                ///< the frequency check's last measurement
  fw::OrientationCheckState orientation;        ///< at the end
  double fs = 0;
  std::uint32_t status_of_all() const {
    std::uint32_t s = 0;
    for (const auto& r : records) s |= r.status;
    return s;
  }
  double ms(std::int64_t sample) const { return static_cast<double>(sample) / fs * 1e3; }
};

template <hal::AdcSource Src>
Observed observe(Src& src, const fw::PipelineConfig& cfg) {
  Observed o;
  o.fs = cfg.sample_rate_hz;
  auto st = std::make_unique<fw::PipelineState>();
  EXPECT_EQ(fw::pipeline_init(*st, cfg, fw::RecordSink{[](void* c, const fw::OutputRecord& r) {
              static_cast<Observed*>(c)->records.push_back(r);
            }, &o}), fw::Status::Ok);
  std::vector<std::int16_t> buf(2 * fw::kMaxBlockSamples);
  std::uint32_t attempts = 0;
  const hal::RunEnd e = hal::run_blocks(src, *st, buf, [&](const hal::AdcRead& r) {
    const fw::FrontEndState& fe = st->fe;
    if (fe.attempts != attempts) {
      attempts = fe.attempts;
      ++o.verdicts;
      if (fe.fit_residual >= 0) {
        o.residual_min = std::min(o.residual_min, fe.fit_residual);
        o.residual_max = std::max(o.residual_max, fe.fit_residual);
      } else {
        ++o.no_ellipse;
      }
    }
    const auto n = static_cast<std::int64_t>(r.first_sample + r.pairs);
    if ((fw::signal_monitor_loss(st->monitor, fw::frontend_status_bits(fe)) & sb::kNoValidSignal) &&
        o.first_no_signal < 0) {
      o.first_no_signal = n;
    }
    if ((fw::turnaround_watchdog(st->detect, st->n_next, st->counter.count_x4, fe.corr.valid) & sb::kDitherFrequencyOff) &&
        o.first_frequency_off < 0) {
      o.first_frequency_off = n;
    }
    return true;
  });
  EXPECT_EQ(e.status, fw::Status::Ok);
  o.analysed = st->acc.crossings;
  o.orientation = st->orientation;
  o.measured_dither_hz = static_cast<double>(fw::dither_measured_millihz(st->detect, cfg.sample_rate_hz)) / 1000.0;
  for (const auto& r : o.records) {
    if ((r.status & sb::kOrientationReversed) && o.first_reversed < 0) o.first_reversed = static_cast<std::int64_t>(r.end_sample);
  }
  return o;
}

std::string when(const Observed& o, std::int64_t sample) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f ms", o.ms(sample));
  return sample < 0 ? "never" : b;
}

/// A simulator capture held in memory (to run it through several wirings).
std::vector<std::int16_t> capture(const sim::Scenario& s) {
  hal::SimAdcSource src(s);
  std::vector<std::int16_t> v(2 * static_cast<std::size_t>(src.total_pairs()));
  for (std::size_t done = 0; done < v.size();) {
    const hal::AdcRead r = src.read(std::span<std::int16_t>(v).subspan(done, std::min<std::size_t>(v.size() - done, 1 << 20)));
    done += 2 * r.pairs;
  }
  return v;
}

}  // namespace

// ---- no_valid_signal ---------------------------------------------------------

// Every genuine variant, 4 s from the start: no_valid_signal never (not even
// in the base period before the first record), the ellipse fits at least
// 3.5x under the threshold, and dither_frequency_off never either.
TEST(Plausibility, GenuineSignalsAreNeverCalledInvalidNorOffFrequency) {
  const double limit = fw::FrontEndState::kMaxFitResidual;
  std::printf("genuine signals, 4 s each (threshold rms(rho^2 - 1) = %.2f):\n", limit);
  for (const auto& v : genuine()) {
    SCOPED_TRACE(v.name);
    sim::Scenario s = paper(4);
    v.apply(s);
    s.duration_s = 4;
    hal::SimAdcSource src(s);
    const Observed o = observe(src, test::config_for(s, 100.0));
    std::printf("  %-20s %2u fits, rms(rho^2 - 1) %.2g .. %.2g (%.0fx under), dither %.2f Hz, flags 0x%04x\n",
                v.name.c_str(), o.verdicts, o.verdicts > 0 ? o.residual_min : 0.0, o.residual_max,
                o.residual_max > 0 ? limit / o.residual_max : 0.0, o.measured_dither_hz, o.status_of_all());
    EXPECT_EQ(o.first_no_signal, -1);
    EXPECT_EQ(o.first_frequency_off, -1);
    EXPECT_EQ(o.status_of_all() & (sb::kNoValidSignal | sb::kDitherFrequencyOff | sb::kOrientationReversed), 0u);
    EXPECT_EQ(o.no_ellipse, 0u);
    if (v.name == "dither_stopped") {
      EXPECT_EQ(o.verdicts, 0u);  // no turnarounds, no windows, no fit: the loss bits and the watchdog speak
      EXPECT_EQ(o.status_of_all() & (sb::kSignalLossCh1 | sb::kSignalLossCh2 | sb::kDitherStopped),
                sb::kSignalLossCh1 | sb::kSignalLossCh2 | sb::kDitherStopped);
      continue;
    }
    EXPECT_GE(o.verdicts, 8u);  // the check did run
    EXPECT_LT(o.residual_max, limit / 3.5);
    EXPECT_NEAR(o.measured_dither_hz, s.dither_frequency_hz, 0.01 * s.dither_frequency_hz);
  }
}

// Noise over the ADC's range (uniform, and Gaussian from 1 % to 100 % of
// full scale, centred), and the simulator's beat with one channel replaced
// by noise, held at a rail, stuck at a code or without its photodiode.
// no_valid_signal within its time: the first ellipse fit (16384 window
// points; 32 ms on white noise, 60 ms with one channel noise at 2 MHz) or
// kOneLostSpans half periods of one channel lost (8 x 1.39 ms at 359 Hz,
// 12.3 ms with the block); from then on every record carries it, with no
// crossing and Y = Z = 0 -- and none was analysed at all.
TEST(Plausibility, NoiseAndBrokenChannelsAreNoValidSignalWithinItsTime) {
  const sim::Scenario s = paper(1.5);
  const fw::PipelineConfig cfg = test::config_for(s, 100.0);
  const double limit = fw::FrontEndState::kMaxFitResidual;
  const double half_period_ms = 1e3 / (2 * s.dither_frequency_hz);
  const double one_lost_ms = (fw::SignalMonitorState::kOneLostSpans + 1) * half_period_ms + 1024 / 2e3;
  struct Case {
    std::string name;
    double within_ms;
    Observed o;
  };
  std::vector<Case> cases;
  struct N {
    const char* name;
    double sigma;
  };
  for (const N n : {N{"uniform noise", 0}, N{"Gaussian noise 1 % fs", 82}, N{"Gaussian noise 3 % fs", 246},
                    N{"Gaussian noise 10 % fs", 819}, N{"Gaussian noise 30 % fs", 2458}, N{"Gaussian noise 100 % fs", 8192}}) {
    test::NoiseSource src(2e6, 14, 3'000'000, n.sigma, 11);
    cases.push_back({n.name, 40.0, observe(src, cfg)});
  }
  for (const auto& [name, w, within] :
       {std::tuple{"ch2 carries noise", test::Wiring::Ch2Noise, 80.0}, std::tuple{"ch1 at the rail", test::Wiring::Ch1AtRail, one_lost_ms},
        std::tuple{"ch2 stuck at 0", test::Wiring::Ch2Dead, one_lost_ms}}) {
    hal::SimAdcSource sim(s);
    test::RewiredSource src(sim, w);
    cases.push_back({name, within, observe(src, cfg)});
  }
  {
    sim::Scenario d = s;
    d.ch2.amplitude_v = 0;  // photodiode 2 dead: its offset and noise only
    hal::SimAdcSource src(d);
    cases.push_back({"ch2 photodiode dead", one_lost_ms, observe(src, cfg)});
  }
  std::printf("no interferometer signal (threshold rms(rho^2 - 1) = %.2f):\n", limit);
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const Observed& o = c.o;
    std::printf("  %-24s no_valid_signal at %-9s (bound %.1f ms); %2u fits, rms(rho^2 - 1) >= %.2f (%.1fx over), "
                "%u no ellipse; flags 0x%04x\n",
                c.name.c_str(), when(o, o.first_no_signal).c_str(), c.within_ms, o.verdicts,
                o.verdicts > o.no_ellipse ? o.residual_min : 0.0, o.verdicts > o.no_ellipse ? o.residual_min / limit : 0.0,
                o.no_ellipse, o.status_of_all());
    ASSERT_GE(o.first_no_signal, 0);
    EXPECT_LE(o.ms(o.first_no_signal), c.within_ms);
    if (o.verdicts > o.no_ellipse) {
      EXPECT_GT(o.residual_min, 1.5 * limit);
    }
    EXPECT_EQ(o.analysed, 0u);  // the front end never held a correction: nothing analysed
    ASSERT_GE(o.records.size(), 100u);
    for (const auto& r : o.records) {
      EXPECT_EQ(r.crossings, 0u) << r.sequence;
      if (static_cast<std::int64_t>(r.end_sample) - o.first_no_signal >= 20'000) {  // a whole period after the verdict
        EXPECT_TRUE(r.status & sb::kNoValidSignal) << r.sequence;
        EXPECT_EQ(r.y_q16, 0) << r.sequence;
        EXPECT_EQ(r.z_q16, 0) << r.sequence;
      }
    }
  }
}

// The signal goes bad in mid-run, 2 s into a good capture: the bit comes
// within the same times after the onset; before the onset the records are
// clean and claim their crossings; every record carrying the bit claims no
// crossing and Y = Z = 0, the one the verdict lands in included. (Between
// the onset and the verdict the records carry what the fault does to the
// counter and the analysis: counter_skip, crossing_rejected, adc_clip.)
TEST(Plausibility, ASignalLostInMidRunIsFlaggedAndItsRecordsClaimNothing) {
  const sim::Scenario s = paper(3);
  const fw::PipelineConfig cfg = test::config_for(s, 100.0);
  const std::uint64_t onset = 4'000'000;
  for (const auto& [name, w, within_ms] :
       {std::tuple{"ch2 noise", test::Wiring::Ch2Noise, 80.0}, std::tuple{"ch1 at the rail", test::Wiring::Ch1AtRail, 15.0}}) {
    SCOPED_TRACE(name);
    hal::SimAdcSource sim(s);
    test::RewiredSource src(sim, w, onset);
    const Observed o = observe(src, cfg);
    std::printf("  %s from 2 s on: no_valid_signal %.1f ms after the onset\n", name,
                o.ms(o.first_no_signal - static_cast<std::int64_t>(onset)));
    ASSERT_GT(o.first_no_signal, static_cast<std::int64_t>(onset));
    EXPECT_LE(o.ms(o.first_no_signal - static_cast<std::int64_t>(onset)), within_ms);
    std::uint32_t flagged = 0;
    for (const auto& r : o.records) {
      if (r.end_sample + 20'000 <= onset && r.end_sample > 1'000'000) {  // a period clear of the onset's block
        EXPECT_EQ(r.status, 0u) << r.sequence;
        EXPECT_GE(r.crossings, 7u) << r.sequence;
      }
      if (r.status & sb::kNoValidSignal) {
        ++flagged;
        EXPECT_GT(r.end_sample, onset);
        EXPECT_EQ(r.crossings, 0u) << r.sequence;
        EXPECT_EQ(r.y_q16, 0) << r.sequence;
        EXPECT_EQ(r.z_q16, 0) << r.sequence;
      }
    }
    EXPECT_GE(flagged, 90u);  // every record of the last second
  }
}

// ---- dither_frequency_off ----------------------------------------------------

// 2 MHz data run as 1 MHz (the dither then measures at half its frequency,
// its period twice the nominal one) and as 4 MHz (twice), and nominal
// frequencies 3 % and 7 % from the true 359 Hz: flagged beyond 5 % only,
// within 1 s of the stream as the firmware counts it (the front end's first
// fit, then 12 whole periods), and the measured frequency is the true one.
TEST(Plausibility, ADitherFrequencyMoreThanFivePercentOffIsFlagged) {
  const sim::Scenario s = paper(3);
  const std::vector<std::int16_t> codes = capture(s);
  struct Case {
    const char* name;
    std::uint32_t fs;
    double nominal_hz, measures_hz;
    bool off;
  };
  for (const Case c : {Case{"2 MHz data as 1 MHz", 1'000'000, 359, 179.5, true},
                       Case{"2 MHz data as 4 MHz", 4'000'000, 359, 718, true},
                       Case{"nominal 348 Hz (-3 %)", 2'000'000, 348, 359, false},
                       Case{"nominal 370 Hz (+3 %)", 2'000'000, 370, 359, false},
                       Case{"nominal 334 Hz (-7 %)", 2'000'000, 334, 359, true},
                       Case{"nominal 384 Hz (+7 %)", 2'000'000, 384, 359, true}}) {
    SCOPED_TRACE(c.name);
    sim::Scenario as = s;
    as.sample_rate_hz = c.fs;
    as.dither_frequency_hz = c.nominal_hz;
    hal::MemoryAdcSource src(codes, c.fs, 14);
    const Observed o = observe(src, test::config_for(as, 100.0));
    std::printf("  %-22s dither measures %.2f Hz (nominal %.0f): dither_frequency_off at %s\n", c.name,
                o.measured_dither_hz, c.nominal_hz, when(o, o.first_frequency_off).c_str());
    EXPECT_NEAR(o.measured_dither_hz, c.measures_hz, 0.002 * c.measures_hz);
    EXPECT_EQ(o.first_frequency_off >= 0, c.off);
    EXPECT_EQ((o.status_of_all() & sb::kDitherFrequencyOff) != 0, c.off);
    if (c.off) {
      EXPECT_LE(o.ms(o.first_frequency_off), 1000.0);
    }
    EXPECT_EQ(o.status_of_all() & sb::kNoValidSignal, 0u);
  }
}

// Noise makes turnarounds of no dither: it is no_valid_signal, and the
// frequency check (which waits for the front end's correction) stays quiet.
TEST(Plausibility, NoiseIsNotCalledAWrongDitherFrequency) {
  test::NoiseSource src(2e6, 14, 2'000'000, 0, 3);
  const Observed o = observe(src, test::config_for(paper(1), 100.0));
  EXPECT_GE(o.first_no_signal, 0);
  EXPECT_EQ(o.first_frequency_off, -1);
}

// ---- orientation_reversed ----------------------------------------------------

namespace {

using test::truth_calibration;

double correlation(const std::vector<double>& a, const std::vector<double>& b) {
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= static_cast<double>(a.size());
  mb /= static_cast<double>(b.size());
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

}  // namespace

// Why a reference is needed: without a calibration, the swapped and the
// ch2-inverted captures give the records of a genuine gyro turning the
// other way -- X' = -X, and (Y', Z') = (Y, -Z) swapped, (-Z, -Y) ch2
// inverted (up to the front end's quadrature model, which corrects the
// other channel) -- with no flag at all. Nothing in the signals tells.
TEST(Plausibility, AMirroredCaptureIsAGenuineGyroTurningTheOtherWay) {
  const sim::Scenario s = paper(4);
  const std::vector<std::int16_t> codes = capture(s);
  const fw::PipelineConfig cfg = test::config_for(s, 100.0);
  auto run = [&](test::Wiring w) {
    hal::MemoryAdcSource mem(codes, s.sample_rate_hz, 14);
    test::RewiredSource src(mem, w);
    return observe(src, cfg);
  };
  const Observed normal = run(test::Wiring::Normal);
  for (const auto& [name, w] : {std::pair{"swapped", test::Wiring::Swapped}, std::pair{"ch2 inverted", test::Wiring::Ch2Inverted}}) {
    SCOPED_TRACE(name);
    const Observed m = run(w);
    ASSERT_EQ(m.records.size(), normal.records.size());
    std::vector<double> x, xm, y, ym, z, zm;
    double worst_x = 0;  // counts
    for (std::size_t i = 0; i < m.records.size(); ++i) {
      const auto& a = normal.records[i];
      const auto& b = m.records[i];
      EXPECT_EQ(a.status, b.status) << i;
      EXPECT_EQ(a.crossings, b.crossings) << i;
      if (a.status != 0) continue;
      worst_x = std::max(worst_x, std::fabs((a.x_q24 + b.x_q24) / 16777216.0));
      x.push_back(a.x_q24);
      xm.push_back(-static_cast<double>(b.x_q24));
      y.push_back(a.y_q16);
      z.push_back(a.z_q16);
      ym.push_back(w == test::Wiring::Swapped ? b.y_q16 : -static_cast<double>(b.z_q16));
      zm.push_back(w == test::Wiring::Swapped ? -static_cast<double>(b.z_q16) : -static_cast<double>(b.y_q16));
    }
    ASSERT_GE(x.size(), 300u);
    const double cx = correlation(x, xm), cy = correlation(y, ym), cz = correlation(z, zm);
    std::printf("  %-13s %zu records: |X + X'| <= %.2e counts; X, Y, Z against the mirrored ones: correlation %.6f, %.6f, "
                "%.6f\n",
                name, x.size(), worst_x, cx, cy, cz);
    EXPECT_LT(worst_x, 0.01);  // X's own turnaround noise is 0.004 count rms
    EXPECT_GT(cx, 0.999);
    EXPECT_GT(cy, 0.999);
    EXPECT_GT(cz, 0.999);
    EXPECT_EQ(m.status_of_all() & (sb::kNoValidSignal | sb::kOrientationReversed), 0u);
  }
}

// With the calibration in force (the truth's a, b): the normal wiring and a
// rotation of the channels (swapped and ch2 inverted, which keeps the
// orientation) are never called reversed; swapped, ch2 inverted and ch1
// inverted always, from the first verdict on (8 clean seconds after the
// first: 9 s). On the paper gyro at 1 record/s and paper-noisy at 100/s.
TEST(Plausibility, MirroredChannelsAreFlaggedAgainstTheCalibration) {
  struct Run {
    const char* scenario;
    double rate;
  };
  for (const Run run : {Run{"paper", 1.0}, Run{"paper-noisy", 100.0}}) {
    sim::Scenario s = sim::load_scenario(run.scenario);
    s.duration_s = 12;
    const std::vector<std::int16_t> codes = capture(s);
    fw::PipelineConfig cfg = test::config_for(s, run.rate);
    cfg.compensation = truth_calibration(s);
    std::printf("%s at %g records/s, calibration a %.4e, b %.4e counts per sample unit:\n", run.scenario, run.rate,
                cfg.compensation.a_q40 / 1099511627776.0, cfg.compensation.b_q40 / 1099511627776.0);
    for (const auto& [name, w, mirrored] :
         {std::tuple{"normal", test::Wiring::Normal, false}, std::tuple{"rotated", test::Wiring::Rotated, false},
          std::tuple{"swapped", test::Wiring::Swapped, true}, std::tuple{"ch2 inverted", test::Wiring::Ch2Inverted, true},
          std::tuple{"ch1 inverted", test::Wiring::Ch1Inverted, true}}) {
      SCOPED_TRACE(std::string(run.scenario) + ", " + name);
      hal::MemoryAdcSource mem(codes, s.sample_rate_hz, 14);
      test::RewiredSource src(mem, w);
      const Observed o = observe(src, cfg);
      const auto& c = o.orientation;
      std::printf("  %-13s %u verdicts, a^ %+.4e b^ %+.4e (standard error %.1f %%): orientation_reversed %s\n", name,
                  c.verdicts, c.a_est, c.b_est, 100 * c.rel_error,
                  o.first_reversed < 0 ? "never" : ("from " + std::to_string(o.first_reversed / o.fs) + " s").c_str());
      EXPECT_GE(c.verdicts, 1u);
      EXPECT_EQ(c.reversed, mirrored);
      EXPECT_EQ(o.first_reversed >= 0, mirrored);
      if (mirrored) {
        EXPECT_LE(static_cast<double>(o.first_reversed) / o.fs, 10.0);
        // From the first flagged record on, every record carries it.
        for (const auto& r : o.records) {
          if (static_cast<std::int64_t>(r.end_sample) >= o.first_reversed) {
            EXPECT_TRUE(r.status & sb::kOrientationReversed) << r.sequence;
          }
        }
      }
      EXPECT_EQ(o.status_of_all() & (sb::kNoValidSignal | sb::kDitherFrequencyOff), 0u);
    }
  }
}

// No calibration, no reference: the check stays off whatever the wiring.
TEST(Plausibility, WithoutACalibrationTheOrientationIsNotJudged) {
  const sim::Scenario s = paper(3);
  hal::SimAdcSource sim(s);
  test::RewiredSource src(sim, test::Wiring::Swapped);
  const Observed o = observe(src, test::config_for(s, 100.0));
  EXPECT_FALSE(o.orientation.active);
  EXPECT_EQ(o.orientation.verdicts, 0u);
  EXPECT_EQ(o.status_of_all() & sb::kOrientationReversed, 0u);
}
