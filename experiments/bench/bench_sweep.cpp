// Sweep rates on the project's humanoid, as `proprio sweep` prints them: trials per CPU second of
// the trial loop (process CPU time, which a shared machine distorts less than wall time), one job.
//  - BM_SweepStaticSingle: single contacts, the robust single-contact observer (goal 10,000/s).
//  - BM_SweepStaticPairMulti: two contacts, the multi-contact estimator with Ceres (goal 1,000/s).
//  - BM_SweepDynamic: plant runs with one contact, the robust observer, one posture; rtf_per_cpu =
//    trial time (settle to the end of the hold) per CPU second (goal 15), plant_rtf_per_cpu = the
//    time the plant actually simulated per CPU second (one settling per job and named posture),
//    plant_own_rtf = the same per CPU second spent inside the plants (without the estimators).
//  - BM_SweepDynamicSink, BM_SweepDynamicRubber: the same on the 1 mm sink and on rubber soles
//    (dynamic.soles), whatever the plant's default.
//  - BM_SweepDynamicFriction: single_vs_multi.yaml's plant (friction on every joint, realistic
//    noise, half the postures random) with the single-contact observer only.
//  - BM_SweepJobs: the pair sweep with --jobs 1 and then --jobs 2: speedup = wall time of one job
//    over that of two (goal 1.8 on 2 free cores; meaningless on a loaded machine), cpu_ratio =
//    CPU time of two jobs over one (about 1 when nothing is shared: no lock, allocator or output
//    contention), cpu_speedup = one job's CPU time over the busiest worker's of two (the speedup
//    with a free core per worker), and each worker's share of the trials and its CPU time against
//    the wall time.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "proprio/experiments/sweep.h"

namespace {

proprio::SweepResult runText(const std::string& name, const std::string& body, int jobs = 1) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("proprio-bench-" + name);
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "sweep.yaml").string();
  std::ofstream(path) << "robot:\n  urdf: " << PROPRIO_MODELS_DIR
                      << "/proprio_humanoid/urdf/proprio_humanoid.urdf\n"
                      << body;
  proprio::SweepOptions o;
  o.out_dir = (dir / "out").string();
  o.progress = false;
  o.jobs = jobs;
  o.plots = false;
  std::ostringstream sink;
  o.summary_stream = &sink;
  return proprio::runSweepFile(path, o);
}

void report(benchmark::State& state, const proprio::SweepResult& r) {
  state.counters["trials"] = r.trials_done;
  state.counters["trials_per_cpu_s"] = r.trials_per_second;
  state.counters["trials_per_wall_s"] = r.wall_seconds > 0 ? r.trials_done / r.wall_seconds : 0;
}

void BM_SweepStaticSingle(benchmark::State& state) {
  for (auto _ : state)
    report(state, runText("single", R"(trials: 5000
contacts: {counts: [1]}
estimators:
  - {name: robust, type: single, observer: {isolation: robust, selection: push, rows: all}}
)"));
}
BENCHMARK(BM_SweepStaticSingle)->Iterations(1)->Unit(benchmark::kSecond);

void BM_SweepStaticPairMulti(benchmark::State& state) {
  for (auto _ : state)
    report(state, runText("pair", R"(trials: 500
contacts: {counts: [2]}
estimators:
  - {name: multi, type: multi, solver: ceres, observer: {isolation: robust},
     multicontact: {direction: push}}
)"));
}
BENCHMARK(BM_SweepStaticPairMulti)->Iterations(1)->Unit(benchmark::kSecond);

void reportDynamic(benchmark::State& state, const proprio::SweepResult& r, double per_trial) {
  report(state, r);
  state.counters["rtf_per_cpu"] = r.realtime_factor;
  state.counters["rtf_check"] = r.cpu_seconds > 0 ? r.trials_done * per_trial / r.cpu_seconds : 0;
  state.counters["plant_s"] = r.plant_seconds;
  state.counters["plant_rtf_per_cpu"] = r.plant_realtime_factor;
  state.counters["plant_own_rtf"] = r.plant_own_realtime_factor;
}

// soles: "" (the plant's default), "sink" or "rubber".
void sweepDynamic(benchmark::State& state, const std::string& soles) {
  const double per_trial = 0.5 + 0.3 + 0.2 + 0.5;  // settle, quiet, ramp, hold
  const std::string body = std::string(R"(trials: 12
mode: dynamic
contacts: {links: ["*elbow_link", "*wrist*", "*shoulder_roll_link"]}
dynamic: {settle: 0.5, quiet: 0.3, ramp: 0.2, hold: 0.5)") +
                           (soles.empty() ? "" : ", soles: " + soles) + R"(}
estimators:
  - {name: robust, type: single, observer: {isolation: robust, selection: push}}
)";
  for (auto _ : state) reportDynamic(state, runText("dynamic" + soles, body), per_trial);
}

void BM_SweepDynamic(benchmark::State& state) { sweepDynamic(state, ""); }
BENCHMARK(BM_SweepDynamic)->Iterations(1)->Unit(benchmark::kSecond);

// The same trials on each sole, whatever the default: the 1 mm sink and rubber (docs/plant.md).
void BM_SweepDynamicSink(benchmark::State& state) { sweepDynamic(state, "sink"); }
BENCHMARK(BM_SweepDynamicSink)->Iterations(1)->Unit(benchmark::kSecond);
void BM_SweepDynamicRubber(benchmark::State& state) { sweepDynamic(state, "rubber"); }
BENCHMARK(BM_SweepDynamicRubber)->Iterations(1)->Unit(benchmark::kSecond);

// single_vs_multi.yaml's plant (friction on every joint, realistic noise, its postures, half of
// them random and settled each) with the single-contact observer only: the plant's own cost.
void BM_SweepDynamicFriction(benchmark::State& state) {
  const double per_trial = 0.5 + 0.6 + 0.2 + 0.5;
  for (auto _ : state)
    reportDynamic(state, runText("dynamic_friction", R"(trials: 12
seed: 2023
mode: dynamic
contacts: {counts: [1, 2, 3], links: all, different_links: true,
           force: {min: 10, max: 40, direction: push, cone: 30}}
postures:
  named:
    standing: {}
    arms_forward: {r_shoulder_pitch: -0.5, l_shoulder_pitch: -0.5, r_elbow: -0.5, l_elbow: -0.5}
  random: {share: 0.5, fraction: 0.3}
sensors: {noise: realistic}
friction:
  "*": {coulomb: 0.1, viscous: 0.05, static: 0.15}
dynamic: {rate: 200, settle: 0.5, quiet: 0.6, ramp: 0.2, hold: 0.5}
estimators:
  - {name: single, type: single, observer: {isolation: robust, selection: push, rows: all, tare: 0.5}}
)"),
                  per_trial);
}
BENCHMARK(BM_SweepDynamicFriction)->Iterations(1)->Unit(benchmark::kSecond);

void BM_SweepJobs(benchmark::State& state) {
  const char* body = R"(trials: 1000
contacts: {counts: [2]}
estimators:
  - {name: multi, type: multi, solver: ceres, observer: {isolation: robust},
     multicontact: {direction: push}}
)";
  for (auto _ : state) {
    const proprio::SweepResult one = runText("jobs1", body, 1);
    const proprio::SweepResult two = runText("jobs2", body, 2);
    state.counters["speedup"] = two.wall_seconds > 0 ? one.wall_seconds / two.wall_seconds : 0;
    state.counters["cpu_ratio"] = one.cpu_seconds > 0 ? two.cpu_seconds / one.cpu_seconds : 0;
    // What the speedup would be with a free core per worker: one job's CPU time over the busiest
    // worker's of two (the wall-time speedup tends to it on an idle machine).
    double busiest = 0;
    for (double c : two.worker_cpu_seconds) busiest = std::max(busiest, c);
    state.counters["cpu_speedup"] = busiest > 0 ? one.cpu_seconds / busiest : 0;
    for (size_t j = 0; j < two.worker_trials.size(); ++j) {
      state.counters["w" + std::to_string(j) + "_trials"] = two.worker_trials[j];
      state.counters["w" + std::to_string(j) + "_cpu_over_wall"] =
          two.wall_seconds > 0 ? two.worker_cpu_seconds[j] / two.wall_seconds : 0;
    }
  }
}
BENCHMARK(BM_SweepJobs)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace
