// `proprio sweep`: the sweep file's refusals, exact static frames (the observer recovers the drawn
// contacts), reproducibility over jobs and shards (byte-identical results.csv), a throwing
// estimator, Ctrl-C, the multi-contact estimator, the dynamic mode.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "proprio/experiments/csv.h"
#include "proprio/experiments/sweep.h"
#include "support/test_support.h"

namespace proprio {
namespace {

namespace fs = std::filesystem;

std::string sweepText(const std::string& body) {
  return "robot:\n  urdf: " + test::ownModelUrdf() + "\n" + body;
}

const char* kStatic = R"(trials: 48
seed: 11
contacts:
  counts: {1: 0.5, 2: 0.5}
  links: ["*elbow_link", "*shoulder_roll_link", "*wrist*", head_link]
  force: {min: 10, max: 40, direction: push, cone: 30}
postures:
  named:
    arms_forward: {r_shoulder_pitch: -0.5, l_shoulder_pitch: -0.5, r_elbow: -0.5, l_elbow: -0.5}
  random: {share: 0.5, fraction: 0.3}
estimators:
  - {name: robust, type: single, observer: {isolation: robust, selection: push, rows: all}}
  - {name: paper, type: single, observer: {isolation: paper, selection: push}}
)";

std::string writeSweep(const std::string& dir, const std::string& text) {
  const std::string path = dir + "/sweep.yaml";
  test::writeFile(path, text);
  return path;
}

SweepResult run(const std::string& path, const std::string& out, int jobs = 1, Shard shard = {}) {
  SweepOptions o;
  o.out_dir = out;
  o.jobs = jobs;
  o.shard = shard;
  o.progress = false;
  o.plots = false;
  std::ostringstream sink;
  o.summary_stream = &sink;
  return runSweepFile(path, o);
}

std::string refusal(const std::string& text) {
  try {
    parseSweepString(text, "bad.yaml", "/tmp");
  } catch (const SweepError& e) {
    return e.what();
  }
  return "";
}

TEST(Sweep, RefusesBadFilesNamingTheKeyAndLine) {
  const std::string unknown =
      refusal(sweepText("trials: 3\ntrails: 4\nestimators: [{type: single}]\n"));
  EXPECT_NE(unknown.find("bad.yaml:4: trails: unknown key"), std::string::npos) << unknown;
  EXPECT_NE(unknown.find("did you mean 'trials'"), std::string::npos) << unknown;
  const std::string type = refusal(sweepText("trials: 3\nestimators:\n  - {type: singel}\n"));
  EXPECT_NE(type.find("bad.yaml:5: estimators[0].type: unknown estimator 'singel'"),
            std::string::npos)
      << type;
  EXPECT_NE(type.find("did you mean 'single'"), std::string::npos) << type;
  const std::string cone = refusal(
      sweepText("trials: 3\ncontacts: {force: {cone: 95}}\nestimators: [{type: single}]\n"));
  EXPECT_NE(cone.find("contacts.force.cone"), std::string::npos) << cone;
  const std::string count =
      refusal(sweepText("trials: 3\ncontacts: {counts: {0: 1}}\nestimators: [{type: single}]\n"));
  EXPECT_NE(count.find("contacts.counts.0: expected a contact count from 1 to 8"),
            std::string::npos)
      << count;
  const std::string obs = refusal(
      sweepText("trials: 3\nestimators:\n  - {type: single, observer: {isolation: robus}}\n"));
  EXPECT_NE(obs.find("bad.yaml:5: estimators[0].observer.isolation"), std::string::npos) << obs;
  const std::string twice =
      refusal(sweepText("trials: 3\nestimators: [{type: single}, {type: single}]\n"));
  EXPECT_NE(twice.find("estimator 'single' given twice"), std::string::npos) << twice;
  const std::string soles = refusal(sweepText(
      "trials: 3\nmode: dynamic\ndynamic: {soles: foam}\nestimators: [{type: single}]\n"));
  EXPECT_NE(soles.find("dynamic.soles"), std::string::npos) << soles;
  EXPECT_NE(soles.find("foam"), std::string::npos) << soles;
  const Sweep rubber = parseSweepString(
      sweepText(
          "trials: 3\nmode: dynamic\ndynamic: {soles: rubber}\nestimators: [{type: single}]\n"),
      "ok.yaml", "/tmp");
  ASSERT_TRUE(rubber.soles.has_value());
  EXPECT_EQ(*rubber.soles, ScenarioSimulation::Soles::kRubber);
}

TEST(Sweep, RefusesBadShards) {
  for (const char* bad : {"5/4", "4/4", "1/0", "a/b", "3", "-1/4"}) {
    try {
      parseShard(bad);
      ADD_FAILURE() << bad << " accepted";
    } catch (const SweepError& e) {
      EXPECT_NE(std::string(e.what()).find(std::string("'") + bad + "'"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(parseShard("3/4").index, 3);
  EXPECT_EQ(parseShard("3/4").count, 4);
}

TEST(Sweep, RefusesUnknownLinksAndSolversAtSetUp) {
  const std::string dir = test::makeTempDir("sweep-refuse");
  const std::string link = writeSweep(
      dir,
      sweepText("trials: 3\ncontacts: {links: [r_elbw_link]}\nestimators: [{type: single}]\n"));
  try {
    run(link, dir + "/out");
    ADD_FAILURE() << "unknown link accepted";
  } catch (const SweepError& e) {
    EXPECT_NE(std::string(e.what()).find("contacts.links[0]: no link"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("did you mean 'r_elbow_link'"), std::string::npos)
        << e.what();
  }
  const std::string solver =
      writeSweep(dir, sweepText("trials: 3\nestimators: [{type: multi, solver: nosuchsolver}]\n"));
  try {
    run(solver, dir + "/out");
    ADD_FAILURE() << "unknown solver accepted";
  } catch (const SweepError& e) {
    EXPECT_NE(std::string(e.what()).find("nosuchsolver"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(dir + "/out/results.csv")) << "nothing is written before set-up";
}

// JVRC-1 without `force_sensors`: the sweep takes the feet the plant detects (rfsensor,
// lfsensor) and runs, as the scenario parser does.
TEST(Sweep, Jvrc1RunsWithoutListingItsFootSensors) {
  const std::string dir = test::makeTempDir("sweep-jvrc");
  const std::string path = writeSweep(
      dir, "robot:\n  urdf: " + test::jvrcUrdf() +
               "\n  packages: {jvrc_description: " + test::jvrcPackageDir() +
               "}\ntrials: 6\nseed: 3\ncontacts:\n  counts: {1: 1}\n  links: [R_ELBOW_P_S, "
               "L_ELBOW_P_S]\n  force: {min: 10, max: 40, direction: push, cone: 30}\n"
               "estimators: [{name: robust, type: single, observer: {isolation: robust, "
               "selection: push}}]\n");
  const SweepResult r = run(path, dir + "/out");
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.trials_done, 6);
  const CsvTable t = readCsv(dir + "/out/results.csv");
  ASSERT_EQ(t.rows.size(), 6u);
  for (size_t i = 0; i < t.rows.size(); ++i)
    EXPECT_NE(t.text(i, "cause"), "invalid_trial") << t.text(i, "note");
}

// Perfect measurements: where the observer finds a drawn single contact on its link, it finds
// its force and point to rounding (the synthetic frame holds exactly J^T f), and every drawn
// force lies in the requested range.
TEST(Sweep, StaticFramesCarryTheDrawnContactsExactly) {
  const std::string dir = test::makeTempDir("sweep-static");
  const SweepResult r = run(writeSweep(dir, sweepText(kStatic)), dir + "/out");
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.trials_done, 48);
  const CsvTable t = readCsv(dir + "/out/results.csv");
  int singles = 0, found = 0;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    ASSERT_NE(t.text(i, "cause"), "invalid_trial") << t.text(i, "note");
    const double f = std::hypot(t.number(i, "fx"), t.number(i, "fy"), t.number(i, "fz"));
    EXPECT_GE(f, 10.0 - 1e-9);
    EXPECT_LE(f, 40.0 + 1e-9);
    EXPECT_EQ(t.number(i, "trial"), static_cast<double>(i < 48 ? i / 2 : 24 + (i - 48) / 4))
        << "rows sorted by trial, then contact, then estimator";
    if (t.text(i, "count") != "1" || t.text(i, "estimator") != "robust") continue;
    ++singles;
    if (t.text(i, "found") != "1") continue;
    ++found;
    EXPECT_LT(t.number(i, "force_error"), 1e-6);
    EXPECT_LT(t.number(i, "point_error"), 1e-6);
  }
  EXPECT_EQ(singles, 24);
  EXPECT_GE(found, 18) << "the robust observer finds most single arm and head contacts";
  const std::string md = test::readFile(dir + "/out/summary.md");
  EXPECT_NE(md.find("| 1 | robust | 24 |"), std::string::npos) << md;
}

TEST(Sweep, JobsAndShardsGiveTheSameBytes) {
  const std::string dir = test::makeTempDir("sweep-repro");
  const std::string path = writeSweep(dir, sweepText(kStatic));
  run(path, dir + "/one");
  run(path, dir + "/two", 2);
  std::vector<std::string> shards;
  for (int k = 0; k < 4; ++k) {
    shards.push_back(dir + "/shard" + std::to_string(k));
    run(path, shards.back(), 1, {k, 4});
  }
  std::ostringstream sink;
  const SweepResult m = mergeSweeps(shards, dir + "/merged", false, &sink);
  EXPECT_TRUE(m.complete);
  const std::string one = test::readFile(dir + "/one/results.csv");
  ASSERT_GT(one.size(), 1000u);
  EXPECT_EQ(one, test::readFile(dir + "/two/results.csv"));
  EXPECT_EQ(one, test::readFile(dir + "/merged/results.csv"));
  EXPECT_NE(one, test::readFile(dir + "/shard0/results.csv"));
  // A shard merged twice is refused.
  try {
    mergeSweeps({shards[0], shards[0]}, dir + "/twice", false, &sink);
    ADD_FAILURE() << "a trial in two folders accepted";
  } catch (const SweepError& e) {
    EXPECT_NE(std::string(e.what()).find("trial 0 is in both"), std::string::npos) << e.what();
  }
}

// Dynamic trials reuse one settled plant per named posture and job (Plant::restart): a trial must
// give the same bytes whether its plant is new or was used before by other trials (one job runs
// them all, two jobs share them out, three shards split them).
TEST(Sweep, DynamicTrialsGiveTheSameBytesWhicheverPlantRanThem) {
  const std::string dir = test::makeTempDir("sweep-dynamic-repro");
  const std::string path = writeSweep(dir, sweepText(R"(trials: 6
seed: 8
mode: dynamic
contacts:
  counts: [1, 2]
  links: ["*elbow_link", "*shoulder_roll_link", "*wrist*"]
  force: {min: 10, max: 30}
postures:
  named:
    standing: {}
    arms_forward: {r_shoulder_pitch: -0.5, l_shoulder_pitch: -0.5, r_elbow: -0.5, l_elbow: -0.5}
  random: {share: 0.2, fraction: 0.2}
sensors: {noise: realistic}
friction:
  "*": {coulomb: 0.1, viscous: 0.05, static: 0.15}
dynamic: {settle: 0.3, quiet: 0.15, ramp: 0.1, hold: 0.2}
estimators:
  - {name: robust, type: single, observer: {isolation: robust, selection: push}}
)"));
  const SweepResult r = run(path, dir + "/one");
  EXPECT_TRUE(r.complete);
  run(path, dir + "/two", 2);
  std::vector<std::string> shards;
  for (int k = 0; k < 3; ++k) {
    shards.push_back(dir + "/shard" + std::to_string(k));
    run(path, shards.back(), 1, {k, 3});
  }
  std::ostringstream sink;
  EXPECT_TRUE(mergeSweeps(shards, dir + "/merged", false, &sink).complete);
  const std::string one = test::readFile(dir + "/one/results.csv");
  EXPECT_EQ(one, test::readFile(dir + "/two/results.csv"));
  EXPECT_EQ(one, test::readFile(dir + "/merged/results.csv"));
  // Some named posture has several trials, so one job restarted its plant at least once, and the
  // plants simulated less than the trials' time.
  const CsvTable t = readCsv(dir + "/one/results.csv");
  std::map<std::string, std::set<int>> trials_by_posture;
  for (size_t i = 0; i < t.rows.size(); ++i)
    if (t.text(i, "posture") != "random")
      trials_by_posture[t.text(i, "posture")].insert(static_cast<int>(t.number(i, "trial")));
  size_t most = 0;
  for (const auto& [name, trials] : trials_by_posture) most = std::max(most, trials.size());
  EXPECT_GE(most, 2u);
  EXPECT_LT(r.plant_seconds, 6 * 0.75 - 0.29);
}

// An estimator that throws on its third trial.
class Flaky : public SweepEstimator {
 public:
  void reset() override { ++resets_; }
  void update(const SensorFrame&, SweepOutput* out) override {
    if (resets_ == 3) throw std::runtime_error("flaky estimator gives up, on purpose");
    out->detected = false;
    out->contacts.clear();
  }

 private:
  int resets_ = 0;
};

TEST(Sweep, AThrowingEstimatorFailsItsTrialAndTheSweepGoesOn) {
  registerSweepEstimator("flaky", [](const SweepEstimatorSpec&, const SweepEstimatorContext&) {
    return std::unique_ptr<SweepEstimator>(new Flaky);
  });
  EXPECT_THROW(registerSweepEstimator("flaky", nullptr), std::invalid_argument);
  const std::string dir = test::makeTempDir("sweep-flaky");
  const std::string path = writeSweep(
      dir, sweepText("trials: 6\nestimators:\n  - {type: flaky}\n  - {name: robust, type: single, "
                     "observer: {isolation: robust}}\n"));
  const SweepResult r = run(path, dir + "/out");
  EXPECT_TRUE(r.complete);
  const CsvTable t = readCsv(dir + "/out/results.csv");
  ASSERT_EQ(t.rows.size(), 12u);
  for (size_t i = 0; i < t.rows.size(); ++i) {
    const bool flaky = t.text(i, "estimator") == "flaky";
    const bool third = t.text(i, "trial") == "2";
    EXPECT_EQ(t.text(i, "cause") == "error", flaky && third) << i;
    if (flaky && third) {
      EXPECT_EQ(t.text(i, "note"), "flaky estimator gives up; on purpose");
    } else if (flaky) {
      EXPECT_EQ(t.text(i, "cause"), "not_detected");
    }
  }
  const std::string json = test::readFile(dir + "/out/summary.json");
  EXPECT_NE(json.find("\"error\": 1"), std::string::npos) << json;
}

// Stops the sweep (as Ctrl-C does) when it has seen 20 trials.
volatile bool g_stop = false;
class Stopper : public SweepEstimator {
 public:
  void reset() override {
    if (++resets_ == 20) g_stop = true;
  }
  void update(const SensorFrame&, SweepOutput* out) override { out->detected = false; }

 private:
  int resets_ = 0;
};

TEST(Sweep, StopLeavesAValidPartialResult) {
  registerSweepEstimator("stopper", [](const SweepEstimatorSpec&, const SweepEstimatorContext&) {
    return std::unique_ptr<SweepEstimator>(new Stopper);
  });
  const std::string dir = test::makeTempDir("sweep-stop");
  const std::string path =
      writeSweep(dir, sweepText("trials: 100000\nestimators: [{type: stopper}]\n"));
  SweepOptions o;
  o.out_dir = dir + "/out";
  o.progress = false;
  o.plots = false;
  o.stop = &g_stop;
  std::ostringstream sink;
  o.summary_stream = &sink;
  const SweepResult r = runSweepFile(path, o);
  EXPECT_FALSE(r.complete);
  EXPECT_GE(r.trials_done, 19);
  EXPECT_LT(r.trials_done, 100);
  const CsvTable t = readCsv(dir + "/out/results.csv");
  EXPECT_EQ(static_cast<int>(t.rows.size()), r.trials_done);
  for (size_t i = 0; i < t.rows.size(); ++i)
    EXPECT_EQ(t.number(i, "trial"), static_cast<double>(i));
  EXPECT_NE(test::readFile(dir + "/out/sweep.json").find("\"complete\": false"), std::string::npos);
  EXPECT_NE(sink.str().find("PARTIAL"), std::string::npos);
  const SweepResult m = mergeSweeps({dir + "/out"}, dir + "/merged", false, &sink);
  EXPECT_FALSE(m.complete);
  EXPECT_EQ(test::readFile(dir + "/merged/results.csv"), test::readFile(dir + "/out/results.csv"));
}

// The real Ctrl-C: SIGINT to the command, which exits with 130 and a valid partial result (how
// many trials are done depends on how loaded the machine is).
TEST(Sweep, InterruptLeavesAValidPartialResult) {
  const std::string dir = test::makeTempDir("sweep-interrupt");
  std::string text = sweepText(kStatic);
  text.replace(text.find("trials: 48"), 10, "trials: 5000000");
  const std::string path = writeSweep(dir, text);
  const std::string cmd = "timeout --preserve-status -s INT 5 " + std::string(PROPRIO_CLI) +
                          " sweep " + path + " --out " + dir + "/out --no-progress --no-plots > " +
                          dir + "/log.txt 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130) << test::readFile(dir + "/log.txt");
  const CsvTable t = readCsv(dir + "/out/results.csv");
  EXPECT_EQ(t.columns.size(), 26u);
  EXPECT_NE(test::readFile(dir + "/out/sweep.json").find("\"complete\": false"), std::string::npos);
  EXPECT_NE(test::readFile(dir + "/log.txt").find("PARTIAL"), std::string::npos);
}

// Ceres' glog warnings stay off a sweep's stderr. Trial 4883 of surface_static.yaml makes the
// multi estimator's Levenberg-Marquardt steps fail their Cholesky factorization (Ceres recovers);
// with GLOG_minloglevel=0 (the user's way to see them) the warnings show, so the trial does reach
// that path, and without it stderr stays empty.
TEST(Sweep, CeresWarningsStayOffStderr) {
  const std::string dir = test::makeTempDir("sweep-glog");
  const auto stderrOf = [&](const std::string& env) {
    const std::string cmd = env + std::string(PROPRIO_CLI) + " sweep " + PROPRIO_SOURCE_DIR +
                            "/experiments/sweeps/surface_static.yaml --shard 4883/8000 --out " +
                            dir + "/out --no-progress --no-plots > /dev/null 2> " + dir +
                            "/err.txt";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    return test::readFile(dir + "/err.txt");
  };
  const std::string shown = stderrOf("GLOG_minloglevel=0 ");
  EXPECT_NE(shown.find("Linear solver failure"), std::string::npos) << shown;
  EXPECT_EQ(stderrOf(""), "");
}

TEST(Sweep, MultiContactEstimatorPlugsIn) {
  const std::string dir = test::makeTempDir("sweep-multi");
  const std::string path = writeSweep(dir, sweepText(R"(trials: 16
seed: 3
contacts:
  counts: [2]
  links: ["*elbow_link", "*wrist*"]
postures:
  named:
    arms_forward: {r_shoulder_pitch: -0.5, l_shoulder_pitch: -0.5, r_elbow: -0.5, l_elbow: -0.5}
estimators:
  - {name: single, type: single, observer: {isolation: robust, selection: push}}
  - {name: multi, type: multi, solver: ceres, observer: {isolation: robust}}
)"));
  run(path, dir + "/one");
  run(path, dir + "/two", 2);
  EXPECT_EQ(test::readFile(dir + "/one/results.csv"), test::readFile(dir + "/two/results.csv"));
  const CsvTable t = readCsv(dir + "/one/results.csv");
  std::map<std::string, int> isolated;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    EXPECT_NE(t.text(i, "cause"), "error") << t.text(i, "note");
    isolated[t.text(i, "estimator")] += t.text(i, "isolated") == "1";
  }
  EXPECT_EQ(t.rows.size(), 64u);
  // Two contacts on two arms: one point contact explains at most one of them.
  EXPECT_LE(isolated["single"], 16);
  EXPECT_GT(isolated["multi"], isolated["single"]);
}

// The multi estimator's torque_gain_error defaults, as a scenario's, to twice the gain error the
// trials' sensors simulate; an explicit value, 0 included, wins.
TEST(Sweep, MultiTorqueGainErrorDefaultsToTwiceTheSimulatedGainError) {
  SweepEstimatorSpec spec;
  spec.type = "multi";
  SweepEstimatorContext ctx;
  ctx.torque_gain_error = 0.05;
  EXPECT_DOUBLE_EQ(sweepMultiContactConfig(spec, ctx).torque_gain_error, 0.1);
  spec.options["torque_gain_error"] = "0";
  EXPECT_EQ(sweepMultiContactConfig(spec, ctx).torque_gain_error, 0.0);
  spec.options["torque_gain_error"] = "0.03";
  EXPECT_DOUBLE_EQ(sweepMultiContactConfig(spec, ctx).torque_gain_error, 0.03);
  spec.options["torque_gain_error"] = "1.5";
  try {
    sweepMultiContactConfig(spec, ctx);
    ADD_FAILURE() << "a gain error of 150 % accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("multicontact.torque_gain_error"), std::string::npos)
        << e.what();
  }
  spec.options.clear();
  ctx.torque_gain_error = 0.6;
  EXPECT_THROW(sweepMultiContactConfig(spec, ctx), std::invalid_argument);
}

// What the sweep tells its estimators: the plant's gain error from sensors.noise (its preset or
// an override) in dynamic mode, none in static mode (its frames carry no gain error). A probe
// estimator records the multi configuration it would get.
std::vector<double> g_probed_gain;
class GainProbe : public SweepEstimator {
 public:
  void reset() override {}
  void update(const SensorFrame&, SweepOutput* out) override { out->detected = false; }
};

TEST(Sweep, MultiTorqueGainErrorDefaultFollowsTheSweepsNoise) {
  registerSweepEstimator(
      "gainprobe", [](const SweepEstimatorSpec& spec, const SweepEstimatorContext& ctx) {
        g_probed_gain.push_back(sweepMultiContactConfig(spec, ctx).torque_gain_error);
        return std::unique_ptr<SweepEstimator>(new GainProbe);
      });
  const std::string dir = test::makeTempDir("sweep-gain");
  const auto probe = [&](const std::string& mode, const std::string& sensors,
                         const std::string& multicontact) {
    g_probed_gain.clear();
    const std::string path =
        writeSweep(dir, sweepText("trials: 1\nmode: " + mode +
                                  "\ncontacts: {links: [\"*elbow_link\"]}\n" + sensors +
                                  "dynamic: {settle: 0.05, quiet: 0.02, ramp: 0.02, hold: 0.02}\n"
                                  "estimators:\n  - {type: gainprobe" +
                                  multicontact + "}\n"));
    const SweepResult r = run(path, dir + "/out");
    EXPECT_TRUE(r.complete);
    EXPECT_EQ(g_probed_gain.size(), 1u);
    return g_probed_gain.empty() ? -1.0 : g_probed_gain.front();
  };
  const std::string realistic = "sensors: {noise: realistic}\n";
  EXPECT_DOUBLE_EQ(probe("dynamic", realistic, ""), 0.1);
  EXPECT_EQ(probe("dynamic", realistic, ", multicontact: {torque_gain_error: 0}"), 0.0);
  EXPECT_EQ(probe("dynamic", "", ""), 0.0);
  EXPECT_DOUBLE_EQ(
      probe("dynamic", "sensors: {noise: {preset: realistic, torque_gain_error: 0.02}}\n", ""),
      0.04);
  EXPECT_EQ(probe("static", realistic, ""), 0.0);
}

// dynamic.soles sets the plant's feet as a scenario's simulation.soles, with its sensors: rubber
// with period-mean readings, sink with instantaneous ones; without the key PlantConfig's own (the
// 1 mm sink, instantaneous readings: the README tables' figures).
TEST(Sweep, DynamicSolesMapToThePlantsSolesAndSensors) {
  const auto plant = [](const std::string& dynamic) {
    return sweepPlantConfig(
        parseSweepString(sweepText("trials: 3\nmode: dynamic\ndynamic: " + dynamic +
                                   "\nestimators: [{type: single}]\n"),
                         "ok.yaml", "/tmp"));
  };
  const PlantConfig rubber = plant("{rate: 250, settle: 0.4, soles: rubber}");
  EXPECT_EQ(rubber.contact.sole_modulus, PlantContact::kRubberModulus);
  EXPECT_TRUE(rubber.period_mean_sensors);
  EXPECT_EQ(rubber.rate, 250.0);
  EXPECT_EQ(rubber.settle_time, 0.4);
  const PlantConfig sink = plant("{soles: sink}");
  EXPECT_EQ(sink.contact.sole_modulus, 0.0);
  EXPECT_FALSE(sink.period_mean_sensors);
  const PlantConfig none = plant("{hold: 0.4}");
  EXPECT_EQ(none.contact.sole_modulus, 0.0);
  EXPECT_EQ(none.contact.sole_modulus, PlantConfig().contact.sole_modulus);
  EXPECT_FALSE(none.period_mean_sensors);
  EXPECT_EQ(none.period_mean_sensors, PlantConfig().period_mean_sensors);
  EXPECT_EQ(none.settle_time, 0.5);
}

// The momentum residual's model at the period's midpoint follows the plant's sensors, as in a
// scenario (modelAtMidpoint): on for period-mean readings unless the estimator's `midpoint` says
// otherwise.
TEST(Sweep, ModelAtMidpointFollowsThePlantsSensors) {
  SweepEstimatorSpec spec;
  spec.type = "single";
  spec.observer.residual = "momentum";
  SweepEstimatorContext ctx;
  EXPECT_FALSE(sweepObserverConfig(spec, ctx).model_at_midpoint);
  ctx.period_mean_sensors = true;
  EXPECT_TRUE(sweepObserverConfig(spec, ctx).model_at_midpoint);
  spec.observer.midpoint = false;
  EXPECT_FALSE(sweepObserverConfig(spec, ctx).model_at_midpoint);
  ctx.period_mean_sensors = false;
  spec.observer.midpoint = true;
  EXPECT_TRUE(sweepObserverConfig(spec, ctx).model_at_midpoint);
  // The same rule as a scenario's observer.
  for (bool period_means : {false, true})
    for (std::optional<bool> given :
         {std::optional<bool>(), std::optional<bool>(false), std::optional<bool>(true)})
      EXPECT_EQ(modelAtMidpoint(period_means, given), given ? *given : period_means);
  const std::string bad = refusal(sweepText(
      "trials: 3\nestimators:\n  - {type: single, observer: {residual: momentum, midpiont: "
      "false}}\n"));
  EXPECT_NE(bad.find("bad.yaml:5: estimators[0].observer.midpiont: unknown key"), std::string::npos)
      << bad;
  EXPECT_NE(bad.find("did you mean 'midpoint'"), std::string::npos) << bad;
}

// What a sweep's estimators get: a probe estimator records the observer configuration it would
// run. Rubber soles: the midpoint on for a momentum estimator, off where its spec says
// `midpoint: false`; the sink, no soles key and static frames: off.
std::map<std::string, bool> g_probed_midpoint;
TEST(Sweep, RubberSweepsMomentumEstimatorsTakeTheModelAtTheMidpoint) {
  registerSweepEstimator(
      "midprobe", [](const SweepEstimatorSpec& spec, const SweepEstimatorContext& ctx) {
        g_probed_midpoint[spec.name] = sweepObserverConfig(spec, ctx).model_at_midpoint;
        return std::unique_ptr<SweepEstimator>(new GainProbe);
      });
  const std::string dir = test::makeTempDir("sweep-midpoint");
  const auto probe = [&](const std::string& mode, const std::string& soles) {
    g_probed_midpoint.clear();
    const std::string path = writeSweep(
        dir, sweepText("trials: 1\nmode: " + mode +
                       "\ncontacts: {links: [\"*elbow_link\"]}\n"
                       "dynamic: {settle: 0.05, quiet: 0.02, ramp: 0.02, hold: 0.02" +
                       soles +
                       "}\n"
                       "estimators:\n"
                       "  - {name: momentum, type: midprobe, observer: {residual: momentum}}\n"
                       "  - {name: off, type: midprobe, observer: {residual: momentum, "
                       "midpoint: false}}\n"
                       "  - {name: on, type: midprobe, observer: {residual: momentum, "
                       "midpoint: true}}\n"));
    const SweepResult r = run(path, dir + "/out");
    EXPECT_TRUE(r.complete);
    EXPECT_EQ(g_probed_midpoint.size(), 3u);
    return g_probed_midpoint;
  };
  const std::map<std::string, bool> rubber = probe("dynamic", ", soles: rubber");
  EXPECT_TRUE(rubber.at("momentum"));
  EXPECT_FALSE(rubber.at("off"));
  EXPECT_TRUE(rubber.at("on"));
  for (const auto& [mode, soles] : std::vector<std::pair<std::string, std::string>>{
           {"dynamic", ", soles: sink"}, {"dynamic", ""}, {"static", ", soles: rubber"}}) {
    const std::map<std::string, bool> m = probe(mode, soles);
    EXPECT_FALSE(m.at("momentum")) << mode << soles;
    EXPECT_FALSE(m.at("off")) << mode << soles;
    EXPECT_TRUE(m.at("on")) << mode << soles;
  }
}

std::string dynamicElbowSweep(const std::string& force, const std::string& soles = "") {
  return sweepText(R"(trials: 2
seed: 5
mode: dynamic
contacts:
  links: ["*elbow_link"]
  force: )" + force +
                   R"(
postures:
  named:
    arms_forward: {r_shoulder_pitch: -0.5, l_shoulder_pitch: -0.5, r_elbow: -0.5, l_elbow: -0.5}
dynamic: {settle: 0.3, quiet: 0.2, ramp: 0.1, hold: 0.3)" +
                   (soles.empty() ? "" : ", soles: " + soles) + R"(}
estimators:
  - {name: robust, type: single, observer: {isolation: robust, selection: push}}
)");
}

// dynamic.soles picks the plant's feet: the same pushes lift a rubber sole far less than the
// 1 mm sink (docs/plant.md: a CoP off the middle lifts the sink's heel by millimetres, rubber's
// by a tenth of one).
TEST(Sweep, DynamicSolesPickThePlantsFeet) {
  const std::string dir = test::makeTempDir("sweep-soles");
  run(writeSweep(dir, dynamicElbowSweep("{min: 30, max: 40}", "sink")), dir + "/sink");
  run(writeSweep(dir, dynamicElbowSweep("{min: 30, max: 40}", "rubber")), dir + "/rubber");
  const CsvTable sink = readCsv(dir + "/sink/results.csv");
  const CsvTable rubber = readCsv(dir + "/rubber/results.csv");
  ASSERT_EQ(sink.rows.size(), 2u);
  ASSERT_EQ(rubber.rows.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_GT(sink.number(i, "plant_lift_mm"), 0.3) << i;
    EXPECT_LT(rubber.number(i, "plant_lift_mm"), 0.5 * sink.number(i, "plant_lift_mm")) << i;
  }
}

// Each dynamic row carries what the plant really did over the hold (base tilt, sole lift and
// slip, from the run's start): without a push the robot stands still, a 20-30 N push on an
// elbow moves it measurably (the soles' compliance), and static rows have no plant.
TEST(Sweep, DynamicTrialsRunThePlant) {
  const std::string dir = test::makeTempDir("sweep-dynamic");
  const SweepResult r = run(writeSweep(dir, dynamicElbowSweep("{min: 20, max: 30}")), dir + "/out");
  EXPECT_TRUE(r.complete);
  const CsvTable t = readCsv(dir + "/out/results.csv");
  ASSERT_EQ(t.rows.size(), 2u);
  for (size_t i = 0; i < t.rows.size(); ++i) {
    EXPECT_EQ(t.text(i, "mode"), "dynamic");
    EXPECT_EQ(t.text(i, "isolated"), "1") << t.text(i, "cause") << " " << t.text(i, "note");
    EXPECT_LT(t.number(i, "force_error"), 3.0);
    EXPECT_GT(t.number(i, "plant_tilt_deg"), 0.05) << i;
    EXPECT_LT(t.number(i, "plant_tilt_deg"), 5.0) << i;
    EXPECT_GT(t.number(i, "plant_lift_mm") + t.number(i, "plant_slip_mm"), 0.1) << i;
    EXPECT_LT(t.number(i, "plant_slip_mm"), 20.0) << i;
  }
  const SweepResult still =
      run(writeSweep(dir, dynamicElbowSweep("{min: 0.01, max: 0.02}")), dir + "/still");
  EXPECT_TRUE(still.complete);
  const CsvTable s = readCsv(dir + "/still/results.csv");
  ASSERT_EQ(s.rows.size(), 2u);
  for (size_t i = 0; i < s.rows.size(); ++i) {
    EXPECT_LT(s.number(i, "plant_tilt_deg"), 0.1) << i;
    EXPECT_LT(s.number(i, "plant_lift_mm"), 0.2) << i;
    EXPECT_LT(s.number(i, "plant_slip_mm"), 0.2) << i;
    EXPECT_LT(s.number(i, "plant_tilt_deg"), t.number(i, "plant_tilt_deg")) << i;
  }
  const std::string md = test::readFile(dir + "/out/summary.md");
  EXPECT_NE(md.find("Stance lost against the plant's truth"), std::string::npos) << md;
  const std::string static_dir = dir + "/static";
  run(writeSweep(dir, sweepText(kStatic)), static_dir);
  const CsvTable st = readCsv(static_dir + "/results.csv");
  for (size_t i = 0; i < st.rows.size(); ++i)
    for (const char* c : {"plant_tilt_deg", "plant_lift_mm", "plant_slip_mm"})
      EXPECT_EQ(st.text(i, c), "") << i << " " << c;
  EXPECT_EQ(test::readFile(static_dir + "/summary.md").find("plant's truth"), std::string::npos);
}

// The summary splits the stance-lost rows by the plant's truth: over 2 degrees of tilt or 2 mm of
// sole lift or slip the robot really moved, below it stood still and the verdict was false. The
// rows of a real dynamic sweep are set to known values and merged (the summary is recomputed).
TEST(Sweep, StanceLostIsSplitByThePlantsTruth) {
  const std::string dir = test::makeTempDir("sweep-split");
  run(writeSweep(dir, dynamicElbowSweep("{min: 0.01, max: 0.02}")), dir + "/out");
  const CsvTable t = readCsv(dir + "/out/results.csv");
  ASSERT_EQ(t.rows.size(), 2u);
  // trial 0: stance lost, a sole lifted 2.5 mm; trial 1: stance lost, the plant still;
  const std::vector<std::vector<std::pair<std::string, std::string>>> set{
      {{"cause", "stance_lost"},
       {"plant_tilt_deg", "0.5"},
       {"plant_lift_mm", "2.5"},
       {"plant_slip_mm", "0.1"}},
      {{"cause", "stance_lost"},
       {"plant_tilt_deg", "1.9"},
       {"plant_lift_mm", "1.9"},
       {"plant_slip_mm", "1.9"}}};
  std::string text;
  for (size_t c = 0; c < t.columns.size(); ++c) text += (c ? "," : "") + t.columns[c];
  text += "\n";
  for (size_t i = 0; i < t.rows.size(); ++i) {
    std::vector<std::string> f = t.rows[i];
    for (const auto& [name, v] : set[i]) f[t.column(name)] = v;
    for (size_t c = 0; c < f.size(); ++c) text += (c ? "," : "") + f[c];
    text += "\n";
  }
  test::writeFile(dir + "/out/results.csv", text);
  std::ostringstream sink;
  mergeSweeps({dir + "/out"}, dir + "/merged", false, &sink);
  const std::string md = test::readFile(dir + "/merged/summary.md");
  EXPECT_NE(md.find("| 1 | robust | 2 | 2 | 1 | 1 | 0 |"), std::string::npos) << md;
  const std::string json = test::readFile(dir + "/merged/summary.json");
  EXPECT_NE(json.find("\"plant_still\": 1"), std::string::npos) << json;
  EXPECT_NE(json.find("\"plant_moved\": 1"), std::string::npos) << json;
  EXPECT_EQ(test::readFile(dir + "/merged/results.csv"), text) << "merging keeps the bytes";
}

// An estimator whose observer reports the robot not standing (kStanceLost) on every other trial.
// A sweep's own draws never topple the robot (a force the feet cannot carry is redrawn: the
// dynamic test above), so a fall is staged here; the observer's side of it is test_stance.cpp.
class Falling : public SweepEstimator {
 public:
  void reset() override { ++resets_; }
  void update(const SensorFrame&, SweepOutput* out) override {
    out->detected = false;
    out->stance_lost = resets_ % 2 == 0;
    out->contacts.clear();
  }

 private:
  int resets_ = 0;
};

TEST(Sweep, SamplesWithTheStanceLostAreAFailureCauseOfTheirOwn) {
  registerSweepEstimator("falling", [](const SweepEstimatorSpec&, const SweepEstimatorContext&) {
    return std::unique_ptr<SweepEstimator>(new Falling);
  });
  const std::string dir = test::makeTempDir("sweep-fall");
  const std::string path = writeSweep(
      dir,
      sweepText("trials: 4\ncontacts: {counts: {1: 1.0}}\nestimators:\n  - {type: falling}\n"));
  const SweepResult r = run(path, dir + "/out");
  EXPECT_TRUE(r.complete);
  const CsvTable t = readCsv(dir + "/out/results.csv");
  ASSERT_EQ(t.rows.size(), 4u);
  for (size_t i = 0; i < t.rows.size(); ++i)
    EXPECT_EQ(t.text(i, "cause"), i % 2 == 1 ? "stance_lost" : "not_detected") << i;
  EXPECT_NE(test::readFile(dir + "/out/summary.json").find("\"stance_lost\": 2"),
            std::string::npos);
  const std::string md = test::readFile(dir + "/out/summary.md");
  EXPECT_NE(md.find("| not identifiable | stance lost | error |"), std::string::npos) << md;
}

}  // namespace
}  // namespace proprio
