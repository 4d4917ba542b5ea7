// One Observer::update on the project's 37-DoF humanoid (residual, detection, isolation, line of
// action, mesh point) on a simulated sample with a contact: a 25 N pull on the right elbow link,
// 200 Hz, realistic sensor noise, welded feet. Counters report whether the sample was detected and
// the point found, so the timing is of the full path.
#include <benchmark/benchmark.h>

#include <string>
#include <vector>

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"

namespace {

struct Setup {
  proprio::RobotModel robot;
  proprio::SensorLayout layout;
  std::vector<proprio::SensorFrame> frames;  // 1.5 s with the contact on since 0.5 s
};

const Setup& setup() {
  static const Setup s = [] {
    Setup out;
    out.robot = proprio::loadUrdf(std::string(PROPRIO_MODELS_DIR) +
                                  "/proprio_humanoid/urdf/proprio_humanoid.urdf");
    proprio::PlantConfig config;
    config.rate = 200.0;
    config.noise = proprio::NoiseConfig::realistic();
    config.feet = proprio::PlantConfig::Feet::kWelded;
    proprio::ExternalForce pull;
    pull.link = "r_elbow_link";
    pull.p_L = Eigen::Vector3d(0.036, 0.0, -0.08);  // on the front face of the link cover
    pull.f = Eigen::Vector3d(25.0, 6.0, 8.0);
    pull.start = 0.1;
    pull.ramp = 0.2;
    config.contacts = {pull};
    proprio::Plant plant(out.robot, config);
    out.layout = plant.layout();
    plant.run(1.5, &out.frames, nullptr);
    return out;
  }();
  return s;
}

void BM_ObserverUpdate(benchmark::State& state) {
  const Setup& s = setup();
  proprio::ObserverConfig config;
  config.selection = proprio::ObserverConfig::Selection::kPull;
  config.isolation = proprio::ObserverConfig::Isolation::kRobust;
  proprio::Observer observer(s.robot, s.layout, config);
  // Warm up on the stream; the benchmarked sample is the last one (contact on, steady).
  for (const auto& f : s.frames) observer.update(f);
  // The same sample again and again, each with the next time stamp (a repeated stamp is dropped).
  proprio::SensorFrame frame = s.frames.back();
  double detected = 0, found = 0, n = 0;
  for (auto _ : state) {
    frame.t += 1.0 / config.rate;
    const proprio::Estimate& e = observer.update(frame);
    benchmark::DoNotOptimize(e.p_WC.data());
    detected += e.detected;
    found += e.point_found;
    n += 1;
  }
  state.counters["detected"] = detected / n;
  state.counters["point_found"] = found / n;
}
BENCHMARK(BM_ObserverUpdate)->Unit(benchmark::kMicrosecond);

}  // namespace
