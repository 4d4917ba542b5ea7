// The causal differentiator bank: exact on constants and ramps, the documented delay on a slow
// sine, argument checks.

#include <gtest/gtest.h>

#include <cmath>

#include "proprio/core/filters.h"

namespace proprio {
namespace {

TEST(DifferentiatorBank, ConstantAndRamp) {
  DifferentiatorBank bank(2, 200.0, 15.0);
  bank.reset(Eigen::Vector2d(1.0, 0.0));
  for (int k = 0; k < 400; ++k) bank.update(Eigen::Vector2d(1.0, 0.3 * k / 200.0));
  EXPECT_NEAR(bank.value()[0], 1.0, 1e-12);
  EXPECT_NEAR(bank.derivative()[0], 0.0, 1e-10);
  // A ramp of slope 0.3: derivative exact, value lagging by the documented delay.
  EXPECT_NEAR(bank.derivative()[1], 0.3, 1e-9);
  EXPECT_NEAR(bank.value()[1], 0.3 * (399 / 200.0 - bank.delay()), 1e-9);
  EXPECT_NEAR(bank.delay(), 2.0 / (2 * M_PI * 15.0), 1e-15);
}

TEST(DifferentiatorBank, SlowSineIsDelayed) {
  const double rate = 1000.0, f = 0.5, w = 2 * M_PI * f;
  DifferentiatorBank bank(1, rate, 20.0, 1.0);
  Eigen::VectorXd u(1);
  u[0] = 0.0;
  bank.reset(u);
  double worst_y = 0, worst_dy = 0;
  for (int k = 0; k < 4000; ++k) {
    const double t = k / rate;
    u[0] = std::sin(w * t);
    bank.update(u);
    if (k < 1000) continue;
    worst_y = std::max(worst_y, std::abs(bank.value()[0] - std::sin(w * (t - bank.delay()))));
    worst_dy =
        std::max(worst_dy, std::abs(bank.derivative()[0] - w * std::cos(w * (t - bank.delay()))));
  }
  EXPECT_LT(worst_y, 2e-3);
  EXPECT_LT(worst_dy, 2e-3 * w);
}

TEST(DifferentiatorBank, BadArguments) {
  EXPECT_THROW(DifferentiatorBank(1, 0.0, 10.0), std::invalid_argument);
  EXPECT_THROW(DifferentiatorBank(1, 200.0, 100.0), std::invalid_argument);
  EXPECT_THROW(DifferentiatorBank(1, 200.0, 10.0, 0.0), std::invalid_argument);
  try {
    DifferentiatorBank(-1, 200.0, 10.0);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "DifferentiatorBank: expected channels >= 0, got -1");
  }
  DifferentiatorBank bank(2, 200.0, 10.0);
  EXPECT_THROW(bank.update(Eigen::VectorXd::Zero(3)), std::invalid_argument);
}

}  // namespace
}  // namespace proprio
