// The plant's sensor models (issue 11, docs/sensors.md): quantized encoders and the velocity a
// joint controller computes from them, motor torque from current with a per-joint gain error and
// offset fixed per run, IMU biases and force/torque offsets that walk. Ground truth from the
// plant's own state (trueState(), gains()).

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <tuple>
#include <vector>

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

using test::ownRobot;

TEST(PlantSensors, EncoderVelocityIsTheFilteredDifferenceOfQuantizedReadings) {
  PlantConfig pc;
  pc.noise = NoiseConfig::realistic();
  pc.settle_time = 0.5;
  ExternalForce push;  // a push makes the joints move
  push.link = "r_elbow_link";
  push.f = Eigen::Vector3d(-30, 0, 0);
  push.start = 0.1;
  push.ramp = 0.1;
  pc.contacts = {push};
  Plant plant(ownRobot(), pc);
  const NoiseFigures nf = pc.noise.figures();
  EXPECT_EQ(nf.encoder_resolution, 2 * M_PI / 131072);  // 2^17 counts per revolution
  EXPECT_EQ(nf.velocity_cutoff, 50.0);
  const double T = plant.period(), a = 1.0 - std::exp(-2 * M_PI * nf.velocity_cutoff * T);
  SensorFrame prev, f;
  double worst_recursion = 0.0, worst_quantum = 0.0, largest_vs_true = 0.0;
  for (int k = 0; k < 200; ++k) {
    const RobotState x = plant.trueState();
    plant.step(&f, nullptr);
    for (int i = 0; i < f.q.size(); ++i) {
      const double counts = f.q[i] / nf.encoder_resolution;
      worst_quantum = std::max(worst_quantum, std::abs(counts - std::round(counts)));
      if (k > 0) {
        const double expected = prev.dq[i] + a * ((f.q[i] - prev.q[i]) / T - prev.dq[i]);
        worst_recursion = std::max(worst_recursion, std::abs(f.dq[i] - expected));
      }
      largest_vs_true = std::max(largest_vs_true, std::abs(f.dq[i] - x.dq[i]));
    }
    prev = f;
  }
  EXPECT_LT(worst_quantum, 1e-6);
  EXPECT_LT(worst_recursion, 1e-9);
  EXPECT_GT(largest_vs_true, 1e-3) << "the reading is the encoder's, not the true rate";
}

// tau_read = (1 + g_j) tau + b_j: with the offset and the noise off, the ratio to the true PD
// torque is one constant per joint, about 5 % spread over the joints, fixed by the seed.
TEST(PlantSensors, TorqueGainErrorIsFixedPerJointAndRun) {
  const auto ratios = [](std::uint64_t seed) {
    PlantConfig pc;
    pc.seed = seed;
    pc.settle_time = 0.5;
    pc.noise = NoiseConfig::none();
    pc.noise.torque_gain_error = 0.05;
    // The true PD torque below uses the fixed posture reference; the stabilizer would move it.
    pc.stabilizer.enabled = false;
    Plant plant(ownRobot(), pc);
    const int n = ownRobot().dof();
    std::vector<std::vector<double>> r(n);
    SensorFrame f;
    for (int k = 0; k < 50; ++k) {
      const RobotState x = plant.trueState();
      plant.step(&f, nullptr);
      for (int i = 0; i < n; ++i) {
        const PlantGains::Gain& g = plant.gains()[i];
        const double tau = g.kp * (plant.postureQ()[i] - x.q[i]) - g.kd * x.dq[i];
        if (std::abs(tau) > 0.02) r[i].push_back(f.tau[i] / tau);
      }
    }
    return r;
  };
  const auto a = ratios(5), b = ratios(5), c = ratios(6);
  double sum = 0, sum2 = 0, spread_within = 0;
  int joints = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].empty()) continue;
    for (double v : a[i]) spread_within = std::max(spread_within, std::abs(v - a[i][0]));
    EXPECT_EQ(a[i], b[i]) << "same seed, same gains";
    if (!c[i].empty()) {
      EXPECT_NE(a[i][0], c[i][0]) << "another seed, other gains";
    }
    sum += a[i][0] - 1.0;
    sum2 += (a[i][0] - 1.0) * (a[i][0] - 1.0);
    ++joints;
  }
  ASSERT_GT(joints, 10);
  const double std_dev = std::sqrt(sum2 / joints - (sum / joints) * (sum / joints));
  EXPECT_LT(spread_within, 1e-9);
  EXPECT_GT(std_dev, 0.025);
  EXPECT_LT(std_dev, 0.1);
}

// Two plants with the same seed and physics, one with the walks: the difference of their readings
// is the walk alone, whose increment variance grows linearly with the lag (sigma^2 lag).
TEST(PlantSensors, ImuBiasesAndForceOffsetsWalk) {
  PlantConfig pc;
  pc.settle_time = 0.5;
  pc.noise = NoiseConfig::none();
  std::vector<SensorFrame> still, walking;
  Plant(ownRobot(), pc).run(10.0, &still, nullptr);
  pc.noise.gyro_bias = 0.01;
  pc.noise.gyro_bias_walk = 1e-3;
  pc.noise.accel_bias_walk = 1e-2;
  pc.noise.ft_force_drift = 0.05;
  Plant plant(ownRobot(), pc);
  plant.run(10.0, &walking, nullptr);
  const double T = plant.period();
  const auto variance = [&](int lag, auto channel) {
    double s = 0, s2 = 0;
    int n = 0;
    for (size_t k = 0; k + lag < walking.size(); k += lag) {
      const double d = (channel(walking[k + lag]) - channel(still[k + lag])) -
                       (channel(walking[k]) - channel(still[k]));
      s += d;
      s2 += d * d;
      ++n;
    }
    return s2 / n - (s / n) * (s / n);
  };
  const auto gyro = [](const SensorFrame& f) { return f.imu.w_WI_I.x(); };
  const auto accel = [](const SensorFrame& f) { return f.imu.a_I.y(); };
  const auto force = [](const SensorFrame& f) { return f.wrenches[0].f_S.x(); };
  for (const auto& [name, sigma, v2, v20] :
       {std::tuple{"gyro", 1e-3, variance(2, gyro), variance(20, gyro)},
        std::tuple{"accel", 1e-2, variance(2, accel), variance(20, accel)},
        std::tuple{"ft", 0.05, variance(2, force), variance(20, force)}}) {
    std::printf("%s: increment variance over 10 ms %.3g, over 0.1 s %.3g (walk %.3g, %.3g)\n", name,
                v2, v20, sigma * sigma * 2 * T, sigma * sigma * 20 * T);
    EXPECT_NEAR(v2 / (sigma * sigma * 2 * T), 1.0, 0.15) << name;
    EXPECT_NEAR(v20 / (sigma * sigma * 20 * T), 1.0, 0.4) << name;
  }
  // The turn-on gyro bias (0.01 rad/s std) shows from the first sample.
  EXPECT_GT((walking[0].imu.w_WI_I - still[0].imu.w_WI_I).cwiseAbs().maxCoeff(), 0.002);
}

// Period-mean sensors report the period's mean: under a vertical push ramped at r = 125 N/s the
// feet's summed load reads r T / 2 (0.31 N) below the instantaneous one (the mean over [t - T, t]
// is the load at t - T / 2), and the same as it at rest. A restart gives the same bits again.
TEST(PlantSensors, PeriodMeanReadingsAreThePeriodMean) {
  const RobotModel& robot = ownRobot();
  PlantConfig pc;
  pc.settle_time = 0.5;
  pc.noise = NoiseConfig::none();
  ExternalForce push;
  push.link = robot.bodies[0].name;
  push.f = Eigen::Vector3d(0, 0, -100);
  push.start = 0.2;
  push.ramp = 0.8;
  pc.contacts = {push};
  const auto load = [](const SensorFrame& f) {
    double sum = 0;
    for (const WrenchReading& w : f.wrenches) sum += w.f_S.norm();
    return sum;
  };
  std::vector<SensorFrame> instant, mean, again;
  Plant(robot, pc).run(0.9, &instant, nullptr);
  pc.period_mean_sensors = true;
  Plant plant(robot, pc);
  plant.run(0.9, &mean, nullptr);
  plant.restart(pc.seed, pc.contacts);
  plant.run(0.9, &again, nullptr);
  const double T = plant.period(), rate = 100.0 / 0.8;
  double rest = 0, lag = 0;
  int n = 0;
  for (size_t k = 0; k < instant.size(); ++k) {
    const double t = instant[k].t;
    if (t > 0.1 && t < 0.2) rest = std::max(rest, std::abs(load(instant[k]) - load(mean[k])));
    if (t > 0.4 && t < 0.9) {
      lag += load(instant[k]) - load(mean[k]);
      ++n;
    }
    EXPECT_EQ(load(mean[k]), load(again[k])) << "t = " << t;
    // The means are taken on the interpolant: the trajectory (encoders, gyro) is the same bits.
    EXPECT_EQ(instant[k].q, mean[k].q) << "t = " << t;
    EXPECT_EQ(instant[k].imu.w_WI_I, mean[k].imu.w_WI_I) << "t = " << t;
  }
  lag /= n;
  std::printf("|instant - mean| at rest %.2g N; under the ramp %.4f N (r T / 2 = %.4f N)\n", rest,
              lag, rate * T / 2);
  EXPECT_LT(rest, 0.01);
  EXPECT_NEAR(lag, rate * T / 2, 0.1 * rate * T / 2);
}

// Motor torque readings cannot exceed the drive's range: the plant clips them at the URDF effort
// (the joint itself gets the full torque), and the observer flags those samples as saturated.
TEST(PlantSensors, TorqueReadingsClipAtTheEffortLimit) {
  RobotModel robot = ownRobot();
  const int j = robot.jointIndex("r_shoulder_pitch");
  robot.joints[j].effort = 2.0;  // N m, below what the push below asks of the shoulder
  PlantConfig pc;
  pc.settle_time = 0.5;
  pc.noise = NoiseConfig::none();
  ExternalForce push;
  push.link = "r_elbow_link";
  push.f = Eigen::Vector3d(-30, 0, 0);
  push.start = 0.2;
  push.ramp = 0.2;
  pc.contacts = {push};
  Plant plant(robot, pc);
  std::vector<SensorFrame> frames;
  plant.run(1.0, &frames, nullptr);
  int i = 0;
  while (plant.layout().joints[i] != "r_shoulder_pitch") ++i;
  ObserverConfig oc;
  oc.rate = 1.0 / plant.period();
  Observer obs(robot, plant.layout(), oc);
  int at_limit = 0, above = 0, flagged = 0, flagged_at_limit = 0;
  for (const SensorFrame& f : frames) {
    const double tau = std::abs(f.tau[i]);
    at_limit += tau == 2.0;
    above += tau > 2.0;
    const Estimate& e = obs.update(f);
    if (e.faults & faultBit(InputFault::kSaturated)) {
      ++flagged;
      flagged_at_limit +=
          tau == 2.0 && e.fault == InputFault::kSaturated &&
          sensorChannelName(plant.layout(), e.fault_channel) == "tau_r_shoulder_pitch";
    }
  }
  std::printf("r_shoulder_pitch at its 2 N m limit on %d of %zu samples\n", at_limit,
              frames.size());
  EXPECT_EQ(above, 0);
  EXPECT_GT(at_limit, 50);
  EXPECT_EQ(flagged, at_limit);
  EXPECT_EQ(flagged_at_limit, at_limit);
}

}  // namespace
}  // namespace proprio
