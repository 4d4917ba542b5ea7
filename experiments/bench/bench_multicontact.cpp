// MultiContactEstimator::update on the project's 37-DoF humanoid, by solver and number of
// simultaneous contacts: BM_MultiContactUpdate/<solver>/<contacts>. The stream: 25 N pushes on
// both elbows (and the head for 3 contacts) in the paper's arms-forward posture, 200 Hz,
// realistic sensor noise, welded feet, exact model, a 1 s tare; the estimator runs on the
// observer's estimate of each sample of the steady part (every sample different: noise). Only the
// estimator's update is timed (manual time); the observer's update runs between timings.
// Counters: the median and the 99th percentile of the update time (us), in wall time (median_us,
// p99_us) and in this thread's CPU time (cpu_median_us, cpu_p99_us, cpu_max_us: on a shared
// machine the wall clock also counts other processes), the mean contact count, candidates and
// solver iterations per sample, the fraction of samples with the solver's answer (not the
// fallback).
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <ctime>
#include <string>
#include <vector>

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/postures.h"
#include "proprio/multicontact/estimator.h"
#include "proprio/solvers/registry.h"

namespace {

struct Stream {
  proprio::RobotModel robot;
  proprio::SensorLayout layout;
  std::vector<proprio::SensorFrame> frames;  // 3 s: 1 s standstill (tare), contacts from 1.3 s
};

proprio::ExternalForce push(const std::string& link, const Eigen::Vector3d& p_L,
                            const Eigen::Vector3d& f_L) {
  proprio::ExternalForce f;
  f.link = link;
  f.p_L = p_L;
  f.f = f_L;
  f.in_link_frame = true;
  f.start = 1.3;
  f.ramp = 0.2;
  return f;
}

const Stream& stream(int contacts) {
  static std::vector<Stream> streams(4);
  Stream& s = streams[contacts];
  if (!s.frames.empty()) return s;
  s.robot = proprio::loadUrdf(std::string(PROPRIO_MODELS_DIR) +
                              "/proprio_humanoid/urdf/proprio_humanoid.urdf");
  proprio::PlantConfig config;
  config.noise = proprio::NoiseConfig::realistic();
  config.feet = proprio::PlantConfig::Feet::kWelded;
  config.posture = proprio::paperPosture(s.robot);
  // Front faces of the elbow link covers (as bench_observer.cpp's point), pushed back with a
  // sideways part; the head pushed from the front.
  config.contacts = {push("r_elbow_link", {0.036, 0.0, -0.08}, {-25.0, 0.0, 8.0}),
                     push("l_elbow_link", {0.036, 0.0, -0.08}, {-25.0, 0.0, -8.0})};
  if (contacts >= 3) config.contacts.push_back(push("head_link", {0.1, 0.0, 0.047}, {-20, 3, 0}));
  proprio::Plant plant(s.robot, config);
  s.layout = plant.layout();
  plant.run(3.0, &s.frames, nullptr);
  return s;
}

// CPU time of this thread: on a shared machine the wall clock also counts other processes.
double threadCpuMicros() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * static_cast<double>(ts.tv_sec) + 1e-3 * static_cast<double>(ts.tv_nsec);
}

void BM_MultiContactUpdate(benchmark::State& state, const std::string& solver, int contacts) {
  const Stream& s = stream(contacts);
  proprio::ObserverConfig oc;
  oc.isolation = proprio::ObserverConfig::Isolation::kRobust;
  oc.selection = proprio::ObserverConfig::Selection::kPush;
  oc.joint_threshold = 0.8;  // N m: above the realistic torque noise and bias
  oc.release_ratio = 0.8;
  oc.debounce = 2;
  oc.tare_time = 1.0;  // the torque biases
  proprio::Observer observer(s.robot, s.layout, oc);
  proprio::mc::MultiContactConfig mc;
  mc.regularization = 1e-3;  // noise (tests/multicontact/test_estimator_sim.cpp)
  // The drives' gain error as the sensors declare it (two standard deviations).
  mc.torque_gain_error = 2.0 * proprio::NoiseConfig::realistic().figures().torque_gain_error;
  proprio::mc::MultiContactEstimator est(observer, mc, proprio::solvers::makeSolver(solver));
  const size_t first = s.frames.size() * 2 / 3;  // steady from 2 s
  for (size_t i = 0; i < first; ++i) est.update(observer.update(s.frames[i]));
  std::vector<double> us, cpu_us;
  us.reserve(1 << 16);
  cpu_us.reserve(1 << 16);
  double count = 0, solved = 0, iterations = 0, candidates = 0;
  size_t i = first;
  for (auto _ : state) {
    const proprio::Estimate& e = observer.update(s.frames[i]);
    const double c0 = threadCpuMicros();
    const auto t0 = std::chrono::steady_clock::now();
    const proprio::mc::MultiEstimate& m = est.update(e);
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double c1 = threadCpuMicros();
    state.SetIterationTime(dt);
    if (us.size() < us.capacity()) {
      us.push_back(1e6 * dt);
      cpu_us.push_back(c1 - c0);
    }
    iterations += m.iterations;
    candidates += m.candidates;
    count += m.count;
    solved += m.status != proprio::mc::MultiStatus::kFallback;
    // At the end of the stream, start again: both forget, and re-live the ramp (untimed).
    if (++i == s.frames.size()) {
      observer.reset();
      est.reset();
      for (size_t j = 0; j < first; ++j) est.update(observer.update(s.frames[j]));
      i = first;
    }
  }
  const auto at = [](std::vector<double>& v, double q) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[std::min(v.size() - 1, static_cast<size_t>(q * v.size()))];
  };
  const double n = static_cast<double>(state.iterations());
  state.counters["median_us"] = at(us, 0.5);
  state.counters["p99_us"] = at(us, 0.99);
  state.counters["cpu_median_us"] = at(cpu_us, 0.5);
  state.counters["cpu_p99_us"] = at(cpu_us, 0.99);
  state.counters["cpu_max_us"] = at(cpu_us, 1.0);
  state.counters["iterations"] = iterations / n;
  state.counters["candidates"] = candidates / n;
  state.counters["contacts"] = count / n;
  state.counters["solved"] = solved / n;
}

// Registered by name: BM_MultiContactUpdate/<solver>/<contacts>.
const bool kRegistered = [] {
  for (const char* solver : {"ceres", "ipopt"})
    for (int contacts : {2, 3})
      benchmark::RegisterBenchmark(
          ("BM_MultiContactUpdate/" + std::string(solver) + "/" + std::to_string(contacts)).c_str(),
          [solver, contacts](benchmark::State& state) {
            BM_MultiContactUpdate(state, solver, contacts);
          })
          ->UseManualTime()
          ->Unit(benchmark::kMicrosecond);
  return true;
}();

}  // namespace
