// rlg-allan: overlapping Allan deviation of X (before compensation) and G =
// X - a Y - b Z (after, with a calibration file), in deg/h, with confidence
// intervals; the IEEE 952 noise terms fitted together (the ARW headline, the
// angle noise in arcsec, ...), the -1/2 slope-line ARW beside it, and the
// curve's minimum for the bias instability.
#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "allan.hpp"
#include "allan_report.hpp"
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
  CLI::App app{"Overlapping Allan deviation of the gyro's records (X, and G = X - a Y - b Z with a calibration), in deg/h, "
               "with confidence intervals, the IEEE 952 noise terms fitted together (angle noise, angle random walk, bias "
               "instability, rate random walk, rate ramp) and the -1/2 slope-line reading of the ARW."};
  std::string records_file, calibration, sidecar, out = "allan.json";
  double arcsec_per_count = 0;
  app.add_option("records", records_file, "records CSV from rlg-run")->required();
  app.add_option("--calibration", calibration, "calibration file from rlg-calib: also analyse G = X - a Y - b Z "
                 "(without it, G is analysed when the records carry a compensated G)");
  app.add_option("--arcsec-per-count", arcsec_per_count, "scale factor, arcsec per count (1/4 fringe)");
  app.add_option("--capture", sidecar, "capture sidecar: takes the scale factor from it");
  app.add_option("-o,--out", out, "results as JSON")->capture_default_str();
  bool refuse_flagged = false;
  app.add_flag("--refuse-flagged", refuse_flagged, "refuse records with status flags (by default the longest run of "
               "unflagged records is analysed, and the rest left out and counted)");
  rlg::host::NoiseFitOptions fit_opt;
  std::string weights = "edf";
  bool keep_unresolved = false;
  app.add_option("--fit-tau-min", fit_opt.tau_min_s, "IEEE 952 fit: shortest tau used, s")->check(rlg::host::at_least(0));
  app.add_option("--fit-tau-max", fit_opt.tau_max_s, "IEEE 952 fit: longest tau used, s")->check(rlg::host::above(0));
  app.add_option("--fit-weights", weights, "IEEE 952 fit weights: edf (1/var of each point under the fitted noise) or "
                 "relative (every relative residual alike, as PyPI allan-variance does)")
      ->check(CLI::IsMember({"edf", "relative"}))->capture_default_str();
  app.add_flag("--keep-unresolved", keep_unresolved, "IEEE 952 fit: keep the terms the data do not resolve in the model "
               "(by default they are dropped one at a time and the rest refitted)");
  if (const auto rc = rlg::host::parse_command_line(app, argc, argv)) return *rc;
  // SIGINT / SIGTERM: the results are written whole if their write has begun,
  // else not at all; exit 130 either way.
  rlg::host::install_interrupt_handlers();
  fit_opt.weights = weights == "edf" ? rlg::host::NoiseFitOptions::Weights::Edf : rlg::host::NoiseFitOptions::Weights::Relative;
  fit_opt.drop_unresolved = !keep_unresolved;
  try {
    std::vector<rlg::host::RunFile> inputs = {{"the records", records_file}};
    if (!calibration.empty()) inputs.push_back({"--calibration", calibration});
    if (!sidecar.empty()) inputs.push_back({"--capture", sidecar});
    rlg::host::check_run_files(inputs, {{"--out", out}});
    if (!sidecar.empty()) arcsec_per_count = rlg::host::arcsec_per_count_from_capture(sidecar);
    if (!(arcsec_per_count > 0)) {
      message(stderr, "rlg-allan: give --arcsec-per-count or --capture (the scale factor)\n");
      return 2;
    }
    const rlg::host::RecordsFile rf = rlg::host::read_records(records_file);
    double a = 0, b = 0;
    const bool with_g = !calibration.empty();
    if (with_g) {
      const rlg::host::CalibrationFileValues cal = rlg::host::read_calibration_file(calibration, rf.sample_rate_hz);
      if (!cal.warning.empty()) message(stderr, "rlg-allan: warning: {}\n", cal.warning);
      a = cal.a;
      b = cal.b;
    }
    // Without a calibration file, the records' own G (from a compensating
    // firmware) is analysed when it differs from X.
    bool recorded_g = false;
    if (!with_g) {
      for (const auto& r : rf.records) recorded_g = recorded_g || r.g_counts != r.x_counts;
    }
    // Flagged records are never joined across: an Allan deviation of a
    // series with a hole in it is not the series'. The longest run of
    // unflagged records is analysed (or, --refuse-flagged, any flag refuses).
    std::size_t flagged = 0, flagged_runs = 0;
    std::size_t best_first = 0, best_n = 0;
    for (std::size_t i = 0; i < rf.records.size();) {
      if (rf.records[i].status != 0) {
        const std::size_t start = i;
        while (i < rf.records.size() && rf.records[i].status != 0) ++i;
        flagged += i - start;
        ++flagged_runs;
        continue;
      }
      const std::size_t start = i;
      while (i < rf.records.size() && rf.records[i].status == 0) ++i;
      if (i - start > best_n) {
        best_first = start;
        best_n = i - start;
      }
    }
    if (flagged > 0 && refuse_flagged) {
      for (const auto& r : rf.records) {
        if (r.status != 0) {
          message(stderr, "rlg-allan: {}: record {} has status 0x{:04x} ({}); {} flagged records in {} runs "
                     "(--refuse-flagged; without it the longest unflagged run is analysed)\n", records_file, r.sequence,
                     r.status, rlg::host::status_names(r.status), flagged, flagged_runs);
          return 2;
        }
      }
    }
    const std::size_t left_out = rf.records.size() - best_n;
    if (flagged > 0 && best_n > 0) {
      const auto& f = rf.records[best_first];
      const auto& l = rf.records[best_first + best_n - 1];
      message(stdout, "rlg-allan: {} flagged records in {} runs; analysing the longest unflagged run, records {}..{} "
                 "(t_end {:.3f} to {:.3f} s, {} records); {} records left out ({} flagged, {} unflagged outside the run)\n",
                 flagged, flagged_runs, f.sequence, l.sequence, f.t_end_s, l.t_end_s, best_n, left_out, flagged,
                 left_out - flagged);
    }
    std::vector<double> x, g;
    double tau0 = 0;
    for (std::size_t i = best_first; i < best_first + best_n; ++i) {
      const auto& r = rf.records[i];
      if (i > best_first && tau0 == 0) tau0 = r.t_end_s - rf.records[i - 1].t_end_s;
      x.push_back(r.x_counts);
      g.push_back(recorded_g ? r.g_counts : r.x_counts - a * r.y_samples - b * r.z_samples);
    }
    if (!(tau0 > 0) || x.size() < 5) {
      message(stderr, "rlg-allan: {} usable records{}: too few for an Allan deviation\n", x.size(),
                 flagged > 0 ? fmt::format(" in the longest unflagged run ({} flagged records in {} runs)", flagged,
                                           flagged_runs)
                             : std::string());
      return 2;
    }
    // counts per period -> deg/h
    const double to_deg_h = arcsec_per_count / 3600.0 / tau0 * 3600.0;
    for (auto& v : x) v *= to_deg_h;
    for (auto& v : g) v *= to_deg_h;
    nlohmann::json j = {{"records", records_file}, {"tau0_s", tau0}, {"records_used", x.size()}, {"records_flagged", flagged},
                        {"flagged_runs", flagged_runs}, {"records_left_out", left_out},
                        {"span", {{"first_sequence", rf.records[best_first].sequence},
                                  {"last_sequence", rf.records[best_first + best_n - 1].sequence},
                                  {"t_first_end_s", rf.records[best_first].t_end_s},
                                  {"t_last_end_s", rf.records[best_first + best_n - 1].t_end_s}}},
                        {"unit", "deg/h"}};
    auto analyse = [&](const char* name, const std::vector<double>& y) {
      const auto ad = rlg::host::overlapping_adev(y, tau0);
      const auto fit = rlg::host::fit_noise_terms(ad, y.size(), fit_opt);
      const auto line = rlg::host::slope_line_arw(ad);
      const auto bi = rlg::host::bias_instability(ad);
      message(stdout, "\n{}: overlapping Allan deviation (deg/h), 68 % confidence\n  {:>10} {:>12} {:>12} {:>12} {:>8}\n", name,
                 "tau (s)", "adev", "low", "high", "edf");
      nlohmann::json pts = nlohmann::json::array();
      for (const auto& p : ad) {
        message(stdout, "  {:10.1f} {:12.4e} {:12.4e} {:12.4e} {:8.1f}\n", p.tau_s, p.adev, p.lo, p.hi, p.edf);
        pts.push_back({{"tau_s", p.tau_s}, {"adev_deg_h", p.adev}, {"lo", p.lo}, {"hi", p.hi}, {"edf", p.edf}});
      }
      nlohmann::json r = {{"adev", pts}};
      if (fit) {
        using namespace rlg::host;
        message(stdout, "  IEEE 952 fit of the five terms over tau {:g} to {:g} s ({} points, chi2 {:.1f}):\n", fit->tau_min_s,
                   fit->tau_max_s, fit->points, fit->chi2);
        for (std::size_t k = 0; k < kNoiseTerms; ++k) message(stdout, "    {:<30} {}\n", kTermName[k], term_text(*fit, k));
        const auto& n = fit->terms[kAngleRandomWalk];
        message(stdout, "  angle random walk {:.3e} deg/sqrt(h) (+- {:.1e}, IEEE 952 fit{}); angle noise {:.3f} arcsec\n", n.value,
                   n.sd, n.resolved ? "" : ", not resolved", fit->terms[kQuantization].value);
        // The headline ARW is the fit's; the slope-line reading stays beside it.
        r["arw_deg_rt_h"] = n.value;
        r["arw_interval"] = {std::max(0.0, n.value - n.sd), n.value + n.sd};
        r["arw_tau_range_s"] = {fit->tau_min_s, fit->tau_max_s};
        r["arw_resolved"] = n.resolved;
        r["angle_noise_arcsec"] = fit->terms[kQuantization].value;
        r["ieee952_fit"] = noise_fit_json(*fit);
      } else {
        message(stdout, "  too few points for the IEEE 952 fit\n");
      }
      if (line) {
        message(stdout, "  -1/2 slope line (reading of the plot): {:.3e} deg/sqrt(h) ({:.3e} to {:.3e}), tau {:.0f} to {:.0f} s ({} points)\n",
                   line->arw, line->arw_lo, line->arw_hi, line->tau_min_s, line->tau_max_s, line->points);
        r["arw_slope_line_deg_rt_h"] = line->arw;
        r["arw_slope_line_interval"] = {line->arw_lo, line->arw_hi};
        r["arw_slope_line_tau_range_s"] = {line->tau_min_s, line->tau_max_s};
      } else {
        message(stdout, "  no -1/2 slope region over tau >= 1 s: no slope-line reading\n");
      }
      if (bi) {
        message(stdout, "  bias instability {:.3e} deg/h (curve minimum / 0.664)\n", *bi);
        r["bias_instability_deg_h"] = *bi;
      }
      if (const auto q = rlg::host::quantization_noise(ad)) {
        // deg/h x s = arcsec
        message(stdout, "  quantization noise {:.3e} arcsec (slope -1 region)\n", *q);
        r["quantization_arcsec"] = *q;
      }
      j[name] = r;
    };
    analyse("X", x);
    if (with_g || recorded_g) analyse("G", g);
    if (rlg::host::interrupted()) return rlg::host::interrupted_exit("rlg-allan", out, false);
    rlg::host::OutputFile file(out);  // whole or not at all; every write checked
    file.write(j.dump(2) + "\n");
    file.commit();
    message(stdout, "\nrlg-allan: wrote {}\n", out);
    if (rlg::host::interrupted()) return rlg::host::interrupted_exit("rlg-allan", out, true);
  } catch (const rlg::host::UsageError& e) {
    message(stderr, "rlg-allan: {}\n", e.what());
    return rlg::host::kUsageExit;
  } catch (const rlg::host::RecordsError& e) {
    message(stderr, "rlg-allan: bad records: {}\n", e.what());
    return 2;
  } catch (const rlg::host::CalibrationError& e) {
    message(stderr, "rlg-allan: bad calibration: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    message(stderr, "rlg-allan: {}\n", e.what());
    return 1;
  }
  return 0;
}
