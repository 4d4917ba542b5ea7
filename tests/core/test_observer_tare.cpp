// Standstill calibration (ObserverConfig::tare_time) against the plant: with a perturbed mass
// model the residual's base force carries the model's weight error, and the calibration removes
// it. Ground truth (the mass error) from the two models, never from the observer.

#include <gtest/gtest.h>

#include <cmath>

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

// The motor torques the residual used and their mean over the window's second half (the samples
// the offset is averaged over): what a gain error leaves in the residual after the tare is the gain
// times the torque's change since then (the multi-contact estimator's gain-error thresholds).
TEST(ObserverTare, KeepsTheStandstillTorques) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  PlantConfig pc;
  pc.noise.torque_noise = 0.1;
  pc.noise.torque_gain_error = 0.05;
  Plant plant(robot, pc);
  ObserverConfig oc;
  oc.tare_time = 0.5;
  Observer observer(robot, plant.layout(), oc);
  const int window = static_cast<int>(std::lround(oc.tare_time * oc.rate));
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(robot.dof());
  SensorFrame s;
  for (int i = 0; i < window; ++i) {
    plant.step(&s, nullptr);
    observer.update(s);
    EXPECT_EQ(observer.jointTorques().size(), robot.dof());
    if (i >= window / 2) sum += observer.jointTorques();
    if (i + 1 < window) {
      EXPECT_EQ(observer.tareTorques().norm(), 0.0) << "sample " << i;
    }
  }
  const Eigen::VectorXd mean = sum / double(window - window / 2);
  ASSERT_GT(mean.cwiseAbs().maxCoeff(), 0.3) << "the joints hold the standing posture";
  EXPECT_LT((observer.tareTorques() - mean).cwiseAbs().maxCoeff(), 1e-9);
  // Standing still, the filtered torques stay at their standstill values (noise 0.1 N m).
  for (int i = 0; i < 40; ++i) {
    plant.step(&s, nullptr);
    observer.update(s);
  }
  EXPECT_LT((observer.jointTorques() - observer.tareTorques()).cwiseAbs().maxCoeff(), 0.3);
  observer.reset();
  EXPECT_EQ(observer.tareTorques().norm(), 0.0);

  ObserverConfig none;
  Observer untared(robot, plant.layout(), none);
  plant.step(&s, nullptr);
  untared.update(s);
  EXPECT_EQ(untared.tareTorques().norm(), 0.0);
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
