// Real-time factor of the simulation plant: 45 s of the project's 37-DoF humanoid at 200 Hz with
// compliant feet (settling not counted), sensors sampled every period: on the 1 mm sink with
// instantaneous readings (argument 0, PlantConfig's default) or a scenario's default rubber soles
// with period-mean sensors (1).
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <ctime>
#include <string>

#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"

namespace {

void BM_PlantRealTimeFactor(benchmark::State& state) {
  const proprio::RobotModel robot = proprio::loadUrdf(
      std::string(PROPRIO_MODELS_DIR) + "/proprio_humanoid/urdf/proprio_humanoid.urdf");
  proprio::PlantConfig config;
  config.rate = 200.0;
  config.feet = proprio::PlantConfig::Feet::kCompliant;
  config.noise = proprio::NoiseConfig::realistic();
  if (state.range(0) == 1) {
    config.contact.sole_modulus = proprio::PlantContact::kRubberModulus;
    config.period_mean_sensors = true;
  }
  proprio::ExternalForce push;
  push.link = "r_elbow_link";
  push.f = Eigen::Vector3d(0.0, 25.0, 0.0);
  push.start = 5.0;
  push.end = 20.0;
  push.ramp = 1.0;
  config.contacts = {push};
  constexpr double kDuration = 45.0;
  double simulated = 0.0, wall = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    proprio::Plant plant(robot, config);
    proprio::SensorFrame sensors;
    proprio::TruthFrame truth;
    state.ResumeTiming();
    const auto t0 = std::chrono::steady_clock::now();
    while (plant.time() < kDuration) plant.step(&sensors, &truth);
    wall += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    simulated += kDuration;
    benchmark::DoNotOptimize(sensors.q.data());
  }
  state.counters["rtf"] = simulated / wall;
}
BENCHMARK(BM_PlantRealTimeFactor)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1);

// A dynamic sweep's plant alone: one plant settled for 0.5 s, then 12 trials restarted from it
// (Plant::restart), each 1 s of a push ramped in over 0.2 s from 0.3 s and held (20-35 N on an
// elbow, a wrist or a shoulder, sideways, forward or back), on the 1 mm sink (argument 0), rubber
// soles (1) or rubber soles with period-mean sensors (2, PlantConfig::period_mean_sensors), the
// implicit integrator's Jacobian by CPodes' finite differences (second argument 0) or the plant's
// own (1, PlantConfig::Jacobian::kPlant).
// rtf_per_cpu = simulated trial time per CPU second (process CPU time); the integrator's work per
// control period and the restarts by cause over all trials; real_* the evaluations of the dynamics
// per period in the first 50 ms after the restart, the rest of the quiet phase, the ramp and the
// hold; ref_d1_rms, ref_d2_rms the first and second differences of the stabilizer's references from
// period to period over the hold (rad, the norm over the joints).
void BM_PlantTrials(benchmark::State& state) {
  const proprio::RobotModel robot = proprio::loadUrdf(
      std::string(PROPRIO_MODELS_DIR) + "/proprio_humanoid/urdf/proprio_humanoid.urdf");
  proprio::PlantConfig config;
  config.settle_time = 0.5;
  config.noise = proprio::NoiseConfig::realistic();
  const int soles = static_cast<int>(state.range(0));
  config.contact.sole_modulus =
      soles == 1 || soles == 2 ? proprio::PlantContact::kRubberModulus : 0.0;
  config.period_mean_sensors = soles == 2;
  if (soles == 3)  // single_vs_multi.yaml's joints: friction on every one
    for (const proprio::Joint& j : robot.joints)
      if (j.coordinate >= 0) config.joint_friction[j.name] = {0.1, 0.05, 0.15};
  config.jacobian = state.range(1) == 1 ? proprio::PlantConfig::Jacobian::kPlant
                                        : proprio::PlantConfig::Jacobian::kFiniteDifference;
  const char* links[] = {"r_elbow_link", "l_wrist_pitch_link", "r_shoulder_roll_link"};
  const Eigen::Vector3d dirs[] = {{0, 1, 0}, {1, 0, 0}, {-1, 0, 0}, {0, -1, 0}};
  constexpr int kTrials = 12;
  constexpr double kRun = 1.0;
  double cpu = 0, simulated = 0;
  proprio::PlantIntegratorStats sum;
  proprio::PlantRestarts restarts;
  Eigen::VectorXd r1, r2;
  double acc1 = 0, acc2 = 0, nacc = 0;
  double phase_real[4] = {0, 0, 0, 0}, phase_periods[4] = {0, 0, 0, 0};
  for (auto _ : state) {
    proprio::Plant plant(robot, config);
    proprio::SensorFrame sensors;
    proprio::TruthFrame truth;
    const std::clock_t c0 = std::clock();
    for (int k = 0; k < kTrials; ++k) {
      proprio::ExternalForce push;
      push.link = links[k % 3];
      push.f = (20.0 + 5.0 * (k % 4)) * dirs[(k / 3) % 4];
      push.start = 0.3;
      push.ramp = 0.2;
      push.end = 3.0;
      plant.restart(static_cast<std::uint64_t>(k + 1), {push});
      while (plant.time() < kRun - 1e-9) {
        const double t = plant.time();
        const long before = plant.integratorStats().realizations;
        plant.step(&sensors, &truth);
        const int phase = t < 0.05 ? 0 : t < 0.3 ? 1 : t < 0.5 ? 2 : 3;
        phase_real[phase] += plant.integratorStats().realizations - before;
        phase_periods[phase] += 1;
        const Eigen::VectorXd r = plant.references();
        if (r1.size() == r.size() && phase == 3) {
          const Eigen::VectorXd d2 = r - 2 * r1 + r2, d1 = r - r1;
          acc2 += d2.squaredNorm();
          acc1 += d1.squaredNorm();
          nacc += 1;
        }
        r2 = r1;
        r1 = r;
      }
      sum += plant.integratorStats();
      restarts = plant.restarts();
      simulated += kRun;
    }
    cpu += static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;
    benchmark::DoNotOptimize(sensors.q.data());
  }
  const double periods = simulated * config.rate;
  state.counters["rtf_per_cpu"] = cpu > 0 ? simulated / cpu : 0;
  state.counters["steps_per_period"] = sum.steps / periods;
  state.counters["failed_per_period"] = (sum.attempts - sum.steps) / periods;
  state.counters["error_failures"] = static_cast<double>(sum.error_failures);
  state.counters["conv_failures"] = static_cast<double>(sum.convergence_failures);
  state.counters["iterations_per_period"] = sum.iterations / periods;
  state.counters["realizations_per_period"] = sum.realizations / periods;
  state.counters["jacobians_per_period"] = sum.jacobians / periods;
  state.counters["setups_per_period"] = sum.setups / periods;
  const char* phases[] = {"real_first50ms", "real_quiet", "real_ramp", "real_hold"};
  for (int i = 0; i < 4; ++i)
    state.counters[phases[i]] = phase_periods[i] > 0 ? phase_real[i] / phase_periods[i] : 0;
  state.counters["ref_d1_rms"] = std::sqrt(acc1 / std::max(nacc, 1.0));
  state.counters["ref_d2_rms"] = std::sqrt(acc2 / std::max(nacc, 1.0));
  state.counters["restarts_foot"] = static_cast<double>(restarts.foot);
  state.counters["restarts_failed"] = static_cast<double>(restarts.failed_step);
  state.counters["foot_absorbed"] = static_cast<double>(restarts.foot_absorbed);
}
BENCHMARK(BM_PlantTrials)
    ->ArgsProduct({{0, 1, 2, 3}, {0, 1}})
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace
