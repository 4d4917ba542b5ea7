// Standstill calibration (ObserverConfig::tare_time) against the plant: with a perturbed mass
// model the residual's base force carries the model's weight error, and the calibration removes
// it. Ground truth (the mass error) from the two models, never from the observer.

#include <gtest/gtest.h>

#include "proprio/core/model_error.h"
#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

struct Standstill {
  Eigen::Vector3d mean_f = Eigen::Vector3d::Zero();  // over the last second
  double max_f = 0.0;                                // over the last second
  int detected_in_window = 0;                        // detections during the tare window
};

Standstill standStill(const RobotModel& exact, const RobotModel& observed, double tare_time) {
  PlantConfig pc;
  Plant plant(exact, pc);
  ObserverConfig oc;
  oc.tare_time = tare_time;
  oc.threshold_abs = 0.5;  // low, so a detection during the window would show
  Observer observer(observed, plant.layout(), oc);
  SensorFrame s;
  TruthFrame truth;
  Standstill run;
  int n = 0;
  while (plant.time() < 3.0) {
    plant.step(&s, &truth);
    const Estimate& e = observer.update(s);
    if (s.t < tare_time) run.detected_in_window += e.detected;
    if (s.t < 2.0) continue;
    run.mean_f += e.f_W;
    run.max_f = std::max(run.max_f, e.f_W.norm());
    ++n;
  }
  run.mean_f /= n;
  return run;
}

TEST(ObserverTare, RemovesTheModelsWeightError) {
  const RobotModel exact = loadUrdf(test::ownModelUrdf());
  const RobotModel observed = perturbModel(exact, 5.0, 2019);
  const double dm_g = (observed.totalMass() - exact.totalMass()) * 9.81;
  ASSERT_GT(std::abs(dm_g), 1.0) << "the seed should give a visible mass error";

  const Standstill raw = standStill(exact, observed, 0.0);
  // Without calibration the base force rows carry the model's weight error, along z.
  EXPECT_NEAR(raw.mean_f.z(), dm_g, 0.05 * std::abs(dm_g) + 0.05);
  EXPECT_LT(raw.mean_f.head<2>().norm(), 0.1);

  const Standstill tared = standStill(exact, observed, 1.0);
  EXPECT_LT(tared.max_f, 0.1 * std::abs(dm_g));
  EXPECT_EQ(tared.detected_in_window, 0);
}

TEST(ObserverTare, RefusesANegativeWindow) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  Plant plant(robot, PlantConfig{});
  ObserverConfig oc;
  oc.tare_time = -1.0;
  try {
    Observer observer(robot, plant.layout(), oc);
    FAIL() << "expected a throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tare_time"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace proprio
