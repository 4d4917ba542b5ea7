// Real-time factor of the simulation plant: 45 s of the project's 37-DoF humanoid at 200 Hz with
// compliant feet (settling not counted), sensors sampled every period.
#include <benchmark/benchmark.h>

#include <chrono>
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
BENCHMARK(BM_PlantRealTimeFactor)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
