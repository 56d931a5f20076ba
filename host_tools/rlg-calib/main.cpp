// rlg-calib: estimate the lock-in compensation coefficients a and b from
// output records (paper eqs. 7-8) and write the calibration file.
#include <cmath>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "calibration.hpp"
#include "command_line.hpp"
#include "interrupt.hpp"
#include "output_file.hpp"
#include "records.hpp"
#include "run_files.hpp"
#include "standard_streams.hpp"

using rlg::host::message;

int main(int argc, char** argv) {
  rlg::host::guard_standard_streams();
  CLI::App app{"Calibrate the lock-in compensation: covariance regression of X on Y and Z (paper eqs. 7-8), giving a, b, "
               "the lock-in and the offset angle; writes a calibration file for the firmware."};
  std::string records_file, out = "calibration.json", sidecar;
  double fs = 0, arcsec_per_count = 0, min_span = 60;
  bool refuse_flagged = false;
  app.add_option("records", records_file, "records CSV from rlg-run (or rlg-canlog)")->required();
  app.add_option("-o,--out", out, "calibration file to write")->capture_default_str();
  app.add_option("--fs", fs, "ADC sample rate, Hz (default: from the records' header)")->check(rlg::host::within(1e3, 1e8));
  app.add_option("--arcsec-per-count", arcsec_per_count, "scale factor, arcsec per count (1/4 fringe), for the lock-in in deg/h")
      ->check(rlg::host::within(1e-9, 1e9));
  app.add_option("--capture", sidecar, "capture sidecar: takes the scale factor from it");
  app.add_option("--min-span", min_span, "shortest calibration accepted, s")->capture_default_str()->check(rlg::host::within(0, 1e9));
  app.add_flag("--refuse-flagged", refuse_flagged, "refuse records with status flags instead of leaving them out");
  if (const auto rc = rlg::host::parse_command_line(app, argc, argv)) return *rc;
  // SIGINT / SIGTERM: the calibration is written whole if its write has begun,
  // else not at all; exit 130 either way.
  rlg::host::install_interrupt_handlers();
  try {
    std::vector<rlg::host::RunFile> inputs = {{"the records", records_file}};
    if (!sidecar.empty()) inputs.push_back({"--capture", sidecar});
    rlg::host::check_run_files(inputs, {{"--out", out}});
    const rlg::host::RecordsFile rf = rlg::host::read_records(records_file, rlg::host::Gaps::Allow);
    if (rf.gaps > 0 || rf.restarts > 0) {
      // The regression needs no unbroken series: records lost on a CAN bus
      // (rlg-canlog) or a reset of the gyro only shorten the calibration.
      message(stdout, "rlg-calib: {} records missing in {} gaps, {} restarts of the sequence: calibrating on the {} present\n",
                 rf.missing_records, rf.gaps, rf.restarts, rf.records.size());
    }
    rlg::host::CalibrationOptions opt;
    if (fs > 0 && rf.sample_rate_hz && std::fabs(*rf.sample_rate_hz - fs) > 1e-9 * fs) {
      message(stderr, "rlg-calib: --fs {} Hz, but {} says its records were made at {} Hz (a and b are per sample: "
                 "give the rate of the records, or leave --fs out)\n", fs, records_file, *rf.sample_rate_hz);
      return 2;
    }
    opt.sample_rate_hz = fs > 0 ? fs : rf.sample_rate_hz.value_or(0.0);
    opt.min_span_s = min_span;
    opt.exclude_flagged = !refuse_flagged;
    if (arcsec_per_count > 0) opt.arcsec_per_count = arcsec_per_count;
    if (!sidecar.empty()) opt.arcsec_per_count = rlg::host::arcsec_per_count_from_capture(sidecar);
    const rlg::host::Calibration c = rlg::host::calibrate(rf.records, opt);
    // Range-checked before the narrowing (a non-finite or out-of-range a is refused, nothing written).
    const std::int64_t a_q40 = rlg::host::coefficient_q40(c.a, "a");
    const std::int64_t b_q40 = rlg::host::coefficient_q40(c.b, "b");
    nlohmann::json j = {
        {"a", c.a}, {"b", c.b}, {"a_se", c.a_se}, {"b_se", c.b_se},
        {"a_q40", a_q40}, {"b_q40", b_q40},
        {"fixed_point", "G_q24 = X_q24 - ((a_q40 * Y_q16 + b_q40 * Z_q16) >> 32); a, b in counts per sample unit"},
        {"ab_cov", c.ab_cov},
        {"lockin_beat_rad_per_s", c.lockin_beat_rad_per_s},
        {"lockin_beat_se_rad_per_s", c.lockin_beat_se_rad_per_s},
        {"offset_angle_deg", c.offset_angle_deg},
        {"offset_angle_se_deg", c.offset_angle_se_deg},
        {"explained_fraction", c.explained_fraction},
        {"records_used", c.records_used}, {"records_excluded", c.records_excluded},
        {"span_s", c.span_s}, {"sample_rate_hz", opt.sample_rate_hz}, {"records_file", records_file}};
    if (c.lockin_deg_per_h) {
      j["lockin_deg_per_h"] = *c.lockin_deg_per_h;
      j["lockin_se_deg_per_h"] = *c.lockin_se_deg_per_h;
    }
    if (rlg::host::interrupted()) return rlg::host::interrupted_exit("rlg-calib", out, false);
    rlg::host::OutputFile file(out);  // whole or not at all; every write checked
    file.write(j.dump(2) + "\n");
    file.commit();
    message(stdout, "rlg-calib: {} records over {:.0f} s ({} flagged left out)\n", c.records_used, c.span_s, c.records_excluded);
    message(stdout, "  a = {:.6e} +- {:.1e}, b = {:.6e} +- {:.1e} counts per sample unit\n", c.a, c.a_se, c.b, c.b_se);
    message(stdout, "  lock-in {} ({:.3f} +- {:.3f} rad/s of beat), offset angle {:.3f} +- {:.3f} deg; a Y + b Z explains "
            "{:.2f} % of var(X)\n",
            c.lockin_deg_per_h ? fmt::format("{:.3f} +- {:.3f} deg/h", *c.lockin_deg_per_h, *c.lockin_se_deg_per_h)
                               : std::string("(give --arcsec-per-count for deg/h)"),
            c.lockin_beat_rad_per_s, c.lockin_beat_se_rad_per_s, c.offset_angle_deg, c.offset_angle_se_deg,
            100.0 * c.explained_fraction);
    message(stdout, "  wrote {}\n", out);
    if (rlg::host::interrupted()) return rlg::host::interrupted_exit("rlg-calib", out, true);
  } catch (const rlg::host::UsageError& e) {
    message(stderr, "rlg-calib: {}\n", e.what());
    return rlg::host::kUsageExit;
  } catch (const rlg::host::RecordsError& e) {
    message(stderr, "rlg-calib: bad records: {}\n", e.what());
    return 2;
  } catch (const rlg::host::CalibrationError& e) {
    message(stderr, "rlg-calib: cannot calibrate: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    message(stderr, "rlg-calib: {}\n", e.what());
    return 1;
  }
  return 0;
}
