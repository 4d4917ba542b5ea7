// Observers on several threads at once (issue 11): each thread builds its own Observer from one
// shared, const RobotModel and SensorLayout and runs it over one shared, const sensor stream. They
// share only immutable data, so every thread's estimates equal the single-threaded run's, bit for
// bit. Built with -fsanitize=thread (a separate build folder, see docs/sensors.md "Concurrency")
// this test is the ThreadSanitizer check that they really share nothing mutable.

#include <gtest/gtest.h>

#include <thread>
#include <vector>

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "support/test_support.h"

namespace proprio {
namespace {

struct Digest {
  std::vector<Eigen::Vector3d> f_W, p_WC;
  std::vector<int> body;
  std::vector<EstimateStatus> status;
  bool operator==(const Digest& o) const {
    return f_W == o.f_W && p_WC == o.p_WC && body == o.body && status == o.status;
  }
};

Digest runObserver(const RobotModel& robot, const SensorLayout& layout,
                   const std::vector<SensorFrame>& frames, const ObserverConfig& config) {
  Observer obs(robot, layout, config);
  Digest d;
  for (const SensorFrame& f : frames) {
    const Estimate& e = obs.update(f);
    d.f_W.push_back(e.f_W);
    d.p_WC.push_back(e.p_WC);
    d.body.push_back(e.body);
    d.status.push_back(e.status);
  }
  return d;
}

TEST(ObserverThreads, ObserversOnSeveralThreadsShareOnlyImmutableData) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  PlantConfig pc;
  pc.noise = NoiseConfig::realistic();
  pc.posture = {{"r_shoulder_pitch", -0.5}, {"r_elbow", -0.5}};
  ExternalForce push;
  push.link = "r_elbow_link";
  push.p_L = Eigen::Vector3d(0.0328, 0.0, -0.08);
  push.f = Eigen::Vector3d(-30.0, 0.0, 0.0);
  push.in_link_frame = true;
  push.start = 0.3;
  push.ramp = 0.2;
  pc.contacts = {push};
  pc.settle_time = 1.0;
  std::vector<SensorFrame> frames;
  SensorLayout layout;
  {
    Plant plant(robot, pc);
    layout = plant.layout();
    plant.run(1.0, &frames, nullptr);
  }
  // Two configurations, so threads also differ in what they run.
  std::vector<ObserverConfig> configs(2);
  configs[0].isolation = ObserverConfig::Isolation::kRobust;
  configs[0].selection = ObserverConfig::Selection::kPush;
  configs[1].residual = ObserverConfig::Residual::kMomentum;
  configs[1].surface = ObserverConfig::Surface::kHull;
  const std::vector<Digest> reference{runObserver(robot, layout, frames, configs[0]),
                                      runObserver(robot, layout, frames, configs[1])};
  int detected = 0;
  for (EstimateStatus s : reference[0].status) detected += s == EstimateStatus::kContact;
  ASSERT_GT(detected, 50) << "the push must be seen for the comparison to mean something";

  const int threads = 4;
  std::vector<Digest> results(threads);
  std::vector<std::thread> pool;
  for (int i = 0; i < threads; ++i)
    pool.emplace_back([&, i] { results[i] = runObserver(robot, layout, frames, configs[i % 2]); });
  for (std::thread& t : pool) t.join();
  for (int i = 0; i < threads; ++i) EXPECT_TRUE(results[i] == reference[i % 2]) << "thread " << i;
}

}  // namespace
}  // namespace proprio
