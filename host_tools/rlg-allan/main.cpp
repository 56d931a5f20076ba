// rlg-allan: overlapping Allan deviation of X (before compensation) and G =
// X - a Y - b Z (after, with a calibration file), in deg/h, with confidence
// intervals, the angle random walk and the bias instability.
#include <cmath>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "allan.hpp"
#include "records.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Overlapping Allan deviation of the gyro's records (X, and G = X - a Y - b Z with a calibration), in deg/h, "
               "with confidence intervals, the angle random walk (deg/sqrt(h)) and the bias instability."};
  std::string records_file, calibration, sidecar, out = "allan.json";
  double arcsec_per_count = 0;
  app.add_option("records", records_file, "records CSV from rlg-run")->required();
  app.add_option("--calibration", calibration, "calibration file from rlg-calib: also analyse G = X - a Y - b Z "
                 "(without it, G is analysed when the records carry a compensated G)");
  app.add_option("--arcsec-per-count", arcsec_per_count, "scale factor, arcsec per count (1/4 fringe)");
  app.add_option("--capture", sidecar, "capture sidecar: takes the scale factor from it");
  app.add_option("-o,--out", out, "results as JSON")->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    if (!sidecar.empty()) arcsec_per_count = rlg::host::arcsec_per_count_from_capture(sidecar);
    if (!(arcsec_per_count > 0)) {
      fmt::print(stderr, "rlg-allan: give --arcsec-per-count or --capture (the scale factor)\n");
      return 2;
    }
    const rlg::host::RecordsFile rf = rlg::host::read_records(records_file);
    double a = 0, b = 0;
    const bool with_g = !calibration.empty();
    if (with_g) {
      std::ifstream in(calibration);
      if (!in) throw std::runtime_error(fmt::format("{}: cannot open the calibration", calibration));
      const auto j = nlohmann::json::parse(in);
      a = j.at("a").get<double>();
      b = j.at("b").get<double>();
    }
    // Without a calibration file, the records' own G (from a compensating
    // firmware) is analysed when it differs from X.
    bool recorded_g = false;
    if (!with_g) {
      for (const auto& r : rf.records) recorded_g = recorded_g || r.g_counts != r.x_counts;
    }
    std::vector<double> x, g;
    std::size_t flagged = 0;
    double tau0 = 0;
    for (std::size_t i = 0; i < rf.records.size(); ++i) {
      const auto& r = rf.records[i];
      if (i > 0 && tau0 == 0) tau0 = r.t_end_s - rf.records[i - 1].t_end_s;
      if (r.status != 0) {
        ++flagged;
        continue;
      }
      x.push_back(r.x_counts);
      g.push_back(recorded_g ? r.g_counts : r.x_counts - a * r.y_samples - b * r.z_samples);
    }
    if (!(tau0 > 0) || x.size() < 5) {
      fmt::print(stderr, "rlg-allan: {} usable records: too few for an Allan deviation\n", x.size());
      return 2;
    }
    // counts per period -> deg/h
    const double to_deg_h = arcsec_per_count / 3600.0 / tau0 * 3600.0;
    for (auto& v : x) v *= to_deg_h;
    for (auto& v : g) v *= to_deg_h;
    nlohmann::json j = {{"records", records_file}, {"tau0_s", tau0}, {"records_used", x.size()}, {"records_flagged", flagged},
                        {"unit", "deg/h"}};
    auto analyse = [&](const char* name, const std::vector<double>& y) {
      const auto ad = rlg::host::overlapping_adev(y, tau0);
      const auto arw = rlg::host::fit_arw(ad);
      const auto bi = rlg::host::bias_instability(ad);
      fmt::print("\n{}: overlapping Allan deviation (deg/h), 68 % confidence\n  {:>10} {:>12} {:>12} {:>12} {:>8}\n", name,
                 "tau (s)", "adev", "low", "high", "edf");
      nlohmann::json pts = nlohmann::json::array();
      for (const auto& p : ad) {
        fmt::print("  {:10.1f} {:12.4e} {:12.4e} {:12.4e} {:8.1f}\n", p.tau_s, p.adev, p.lo, p.hi, p.edf);
        pts.push_back({{"tau_s", p.tau_s}, {"adev_deg_h", p.adev}, {"lo", p.lo}, {"hi", p.hi}, {"edf", p.edf}});
      }
      nlohmann::json r = {{"adev", pts}};
      if (arw) {
        fmt::print("  angle random walk {:.3e} deg/sqrt(h) ({:.3e} to {:.3e}), fit over tau {:.0f} to {:.0f} s ({} points)\n",
                   arw->arw, arw->arw_lo, arw->arw_hi, arw->tau_min_s, arw->tau_max_s, arw->points);
        r["arw_deg_rt_h"] = arw->arw;
        r["arw_interval"] = {arw->arw_lo, arw->arw_hi};
        r["arw_tau_range_s"] = {arw->tau_min_s, arw->tau_max_s};
      } else {
        fmt::print("  no -1/2 slope region: angle random walk not estimated\n");
      }
      if (bi) {
        fmt::print("  bias instability {:.3e} deg/h\n", *bi);
        r["bias_instability_deg_h"] = *bi;
      }
      if (const auto q = rlg::host::quantization_noise(ad)) {
        // deg/h x s = arcsec
        fmt::print("  quantization noise {:.3e} arcsec (slope -1 region)\n", *q);
        r["quantization_arcsec"] = *q;
      }
      j[name] = r;
    };
    analyse("X", x);
    if (with_g || recorded_g) analyse("G", g);
    std::ofstream(out) << j.dump(2) << "\n";
    fmt::print("\nrlg-allan: wrote {}\n", out);
  } catch (const rlg::host::RecordsError& e) {
    fmt::print(stderr, "rlg-allan: bad records: {}\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    fmt::print(stderr, "rlg-allan: {}\n", e.what());
    return 1;
  }
  return 0;
}
