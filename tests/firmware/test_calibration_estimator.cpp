// Eqs. 7-8 on the device (calibration_estimator.hpp): the estimate equals an
// independent least-squares fit of the same quantised records to 1e-9, is
// within its statistical error of the a, b the records were made with,
// comes at the first full window and then once per sub-window, follows a
// lock-in that changes, ignores flagged records entirely, and refuses
// (estimating stays raised, compensation off) when Y and Z are collinear.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "rlg/fw/calibration_estimator.hpp"
#include "rlg/fw/status.hpp"

using namespace rlg::fw;

namespace {

constexpr double kA = 8.69e-5, kB = 2.33e-5;  // counts per sample unit: the paper gyro's (109 deg/h, 30 deg)
constexpr double kNoiseCounts = 0.01;         // X's own noise per record
constexpr double kYzSigma = 5000;             // sample units per record at 1 record/s

struct Records {
  std::vector<OutputRecord> r;
  std::mt19937 g{20230157};
  std::normal_distribution<double> n{0, 1};
  void add(double a, double b, std::uint32_t status = 0, bool collinear = false) {
    const double y = kYzSigma * n(g), z = collinear ? y : kYzSigma * n(g);
    const double x = 11.7 + a * y + b * z + kNoiseCounts * n(g);
    r.push_back(OutputRecord{static_cast<std::uint32_t>(r.size()), 0, std::llround(x * 16777216.0),
                             std::llround(y * 65536.0), std::llround(z * 65536.0), 0, status, 1});
  }
};

/// Least squares of X on (1, Y, Z) over records [from, to), in the inputs'
/// quantisation (X Q.16, Y and Z Q.8), by normal equations in long double.
void reference_fit(const std::vector<OutputRecord>& rs, std::size_t from, std::size_t to, double& a, double& b) {
  long double n = 0, sx = 0, sy = 0, sz = 0, syy = 0, szz = 0, syz = 0, sxy = 0, sxz = 0;
  for (std::size_t i = from; i < to; ++i) {
    if (rs[i].status != 0) continue;
    const long double x = static_cast<long double>(rs[i].x_q24 >> 8), y = static_cast<long double>(rs[i].y_q16 >> 8),
                      z = static_cast<long double>(rs[i].z_q16 >> 8);
    n += 1; sx += x; sy += y; sz += z; syy += y * y; szz += z * z; syz += y * z; sxy += x * y; sxz += x * z;
  }
  const long double cyy = syy / n - (sy / n) * (sy / n), czz = szz / n - (sz / n) * (sz / n);
  const long double cyz = syz / n - (sy / n) * (sz / n), cxy = sxy / n - (sx / n) * (sy / n);
  const long double cxz = sxz / n - (sx / n) * (sz / n), det = cyy * czz - cyz * cyz;
  a = static_cast<double>((czz * cxy - cyz * cxz) / det / 256);
  b = static_cast<double>((cyy * cxz - cyz * cxy) / det / 256);
}

}  // namespace

TEST(CalibrationEstimator, TheFirstFullWindowGivesTheLeastSquaresEstimateWithinItsError) {
  CalibrationEstimatorState st;
  estimator_init(st, EstimatorConfig{true, 75, 8});
  CompensationConfig comp;
  Records rec;
  std::size_t first_solve = 0;
  for (std::size_t i = 0; i < 600; ++i) {
    rec.add(kA, kB);
    EXPECT_EQ(estimator_status_bits(st), status_bits::kEstimating) << i;
    if (estimator_take_record(st, rec.r.back(), comp) && first_solve == 0) first_solve = i + 1;
  }
  EXPECT_EQ(first_solve, 600u);  // 8 sub-windows of 75
  EXPECT_EQ(st.solves, 1u);
  EXPECT_EQ(estimator_status_bits(st), 0u);
  ASSERT_TRUE(comp.enabled);
  double ra = 0, rb = 0;
  reference_fit(rec.r, 0, 600, ra, rb);
  EXPECT_NEAR(st.a, ra, 1e-9 * std::fabs(ra));  // the exact sums: the same regression
  EXPECT_NEAR(st.b, rb, 1e-9 * std::fabs(ra));
  EXPECT_NEAR(static_cast<double>(comp.a_q40), st.a * 1099511627776.0, 0.5);
  EXPECT_NEAR(static_cast<double>(comp.b_q40), st.b * 1099511627776.0, 0.5);
  // Against the truth: the standard error of each coefficient is sigma_e / (sqrt(n) sigma_yz).
  const double se = kNoiseCounts / (std::sqrt(600.0) * kYzSigma);
  EXPECT_LT(std::fabs(st.a - kA), 5 * se);
  EXPECT_LT(std::fabs(st.b - kB), 5 * se);
  EXPECT_GT(std::fabs(st.a - kB), 100 * se);  // a and b are told apart (a swap would fail above)
}

TEST(CalibrationEstimator, TheWindowSlidesOneSubWindowASolveAndFollowsALockInThatChanges) {
  CalibrationEstimatorState st;
  estimator_init(st, EstimatorConfig{true, 75, 8});
  CompensationConfig comp;
  Records rec;
  std::vector<std::size_t> solves_at;
  for (std::size_t i = 0; i < 1200; ++i) {
    rec.add(i < 600 ? kA : 2 * kA, kB);
    if (estimator_take_record(st, rec.r.back(), comp)) solves_at.push_back(i + 1);
    if (i + 1 == 900) {
      // Half the window each: the fit sees the mean of the two.
      EXPECT_NEAR(st.a, 1.5 * kA, 0.12 * kA);  // 4 sigma of the halves' weights (0.03 kA)
      double ra = 0, rb = 0;
      reference_fit(rec.r, 300, 900, ra, rb);
      EXPECT_NEAR(st.a, ra, 1e-9 * std::fabs(ra));
    }
  }
  ASSERT_EQ(solves_at.size(), 9u);
  for (std::size_t k = 0; k < solves_at.size(); ++k) EXPECT_EQ(solves_at[k], 600 + 75 * k);
  const double se = kNoiseCounts / (std::sqrt(600.0) * kYzSigma);
  EXPECT_LT(std::fabs(st.a - 2 * kA), 5 * se);  // the window holds only the new lock-in
  EXPECT_LT(std::fabs(st.b - kB), 5 * se);
}

TEST(CalibrationEstimator, FlaggedRecordsChangeNothingAndCollinearInputsAreRefused) {
  CompensationConfig clean, mixed;
  CalibrationEstimatorState a, b;
  estimator_init(a, EstimatorConfig{true, 75, 8});
  estimator_init(b, EstimatorConfig{true, 75, 8});
  Records good, bad;
  for (int i = 0; i < 600; ++i) {
    good.add(kA, kB);
    (void)estimator_take_record(a, good.r.back(), clean);
    (void)estimator_take_record(b, good.r.back(), mixed);
    if (i % 6 == 0) {  // a clipped record in between: X far off, flagged
      bad.add(100 * kA, -kB, status_bits::kAdcClip);
      EXPECT_FALSE(estimator_take_record(b, bad.r.back(), mixed));
    }
  }
  ASSERT_TRUE(clean.enabled);
  EXPECT_EQ(mixed.a_q40, clean.a_q40);
  EXPECT_EQ(mixed.b_q40, clean.b_q40);
  EXPECT_EQ(b.solves, a.solves);
  // Y = Z on every record: a and b cannot be told apart; no estimate, compensation stays off.
  CalibrationEstimatorState st;
  estimator_init(st, EstimatorConfig{true, 75, 8});
  CompensationConfig off;
  Records same;
  for (int i = 0; i < 1200; ++i) {
    same.add(kA, kB, 0, true);
    EXPECT_FALSE(estimator_take_record(st, same.r.back(), off));
  }
  EXPECT_FALSE(off.enabled);
  EXPECT_FALSE(st.valid);
  EXPECT_EQ(estimator_status_bits(st), status_bits::kEstimating);
  // Estimation off: never a solve, never the bit.
  CalibrationEstimatorState none;
  estimator_init(none, EstimatorConfig{false, 75, 8});
  for (const OutputRecord& r : good.r) EXPECT_FALSE(estimator_take_record(none, r, off));
  EXPECT_EQ(estimator_status_bits(none), 0u);
  // Fewer than 3 points: no regression.
  CovSums two;
  cov_add(two, 1, 2, 3);
  cov_add(two, 2, 5, 1);
  CovRegression r;
  EXPECT_FALSE(cov_regress(two, r));
}
