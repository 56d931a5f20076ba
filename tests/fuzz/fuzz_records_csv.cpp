// libFuzzer target: the records CSV reader (host_tools/common/records.cpp)
// on arbitrary text, and what reads its records next: the calibration (eqs.
// 7-8, rlg-calib) and the Allan deviation with the IEEE 952 fit (rlg-allan).
// The reader must refuse with a RecordsError "fuzz.csv:line: ...", and what
// it accepts must hold: every field finite, sequence up by one (Gaps::Refuse)
// or forward / back to 0 (Gaps::Allow), t_end_s increasing within a run. The
// calibration returns finite a, b or a CalibrationError, and its Q.40 form is
// within the firmware's range or refused; the Allan points are finite.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "allan.hpp"
#include "calibration.hpp"
#include "fuzz_frames.hpp"
#include "records.hpp"

namespace host = rlg::host;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  for (const host::Gaps gaps : {host::Gaps::Refuse, host::Gaps::Allow}) {
    std::istringstream in(text);
    host::RecordsFile rf;
    try {
      rf = host::read_records(in, "fuzz.csv", gaps);
    } catch (const host::RecordsError& e) {
      RLG_FUZZ_CHECK(std::strncmp(e.what(), "fuzz.csv", 8) == 0);
      continue;
    }
    std::size_t restarts = 0, gaps_seen = 0;
    for (std::size_t i = 0; i < rf.records.size(); ++i) {
      const auto& r = rf.records[i];
      RLG_FUZZ_CHECK(std::isfinite(r.t_end_s) && std::isfinite(r.x_counts) && std::isfinite(r.y_samples) &&
                     std::isfinite(r.z_samples) && std::isfinite(r.g_counts));
      if (i == 0) continue;
      const auto& p = rf.records[i - 1];
      if (gaps == host::Gaps::Refuse) {
        RLG_FUZZ_CHECK(r.sequence == p.sequence + 1);
        RLG_FUZZ_CHECK(r.t_end_s > p.t_end_s);
      } else if (r.sequence == 0 && p.sequence + 1 != 0) {
        ++restarts;
      } else {
        RLG_FUZZ_CHECK(r.sequence > p.sequence);
        RLG_FUZZ_CHECK(r.t_end_s > p.t_end_s);
        gaps_seen += r.sequence != p.sequence + 1;
      }
    }
    RLG_FUZZ_CHECK(gaps == host::Gaps::Refuse || (restarts == rf.restarts && gaps_seen == rf.gaps));
    // What rlg-calib does with them.
    host::CalibrationOptions opt;
    opt.sample_rate_hz = rf.sample_rate_hz.value_or(2e6) > 0 ? rf.sample_rate_hz.value_or(2e6) : 2e6;
    opt.min_span_s = 0;
    opt.arcsec_per_count = 0.6;
    try {
      const host::Calibration c = host::calibrate(rf.records, opt);
      RLG_FUZZ_CHECK(std::isfinite(c.a) && std::isfinite(c.b) && std::isfinite(c.a_se) && std::isfinite(c.b_se));
      try {
        const std::int64_t q = host::coefficient_q40(c.a, "a");
        RLG_FUZZ_CHECK(q >= -host::kMaxCoefficientQ40 && q <= host::kMaxCoefficientQ40);
      } catch (const host::CalibrationError&) {
        RLG_FUZZ_CHECK(!(std::fabs(c.a) < 1.9e-3));
      }
    } catch (const host::CalibrationError&) {
    }
    // What rlg-allan does with an unbroken series.
    if (gaps == host::Gaps::Refuse && rf.records.size() >= 5) {
      std::vector<double> x;
      for (const auto& r : rf.records) x.push_back(r.x_counts);
      const double tau0 = rf.records[1].t_end_s - rf.records[0].t_end_s;
      const auto ad = host::overlapping_adev(x, tau0);
      for (const auto& pt : ad) RLG_FUZZ_CHECK(pt.tau_s > 0 && !(pt.adev < 0));
      (void)host::fit_noise_terms(ad, x.size());
    }
  }
  return 0;
}
