// `proprio replay` on the sensor log of a simulated run gives the same estimates as `proprio run`.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "proprio/experiments/csv.h"
#include "support/test_support.h"

namespace proprio {
namespace {

/// Runs the CLI with `args`, stdout and stderr into `log`; returns the exit status.
int cli(const std::string& args, const std::string& log) {
  const std::string cmd = std::string(PROPRIO_CLI) + " " + args + " > " + log + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// A short noisy run with two observer variants (no model error: the replay's observer uses the
/// URDF as it is).
std::string scenario() {
  return "robot:\n  urdf: " + test::ownModelUrdf() +
         "\n  posture: {r_shoulder_pitch: -0.5, r_elbow: -0.5, r_shoulder_roll: -0.2}\n"
         "simulation: {duration: 3.0, rate: 200, seed: 11}\n"
         "sensors:\n  noise: realistic\n"
         "contacts:\n"
         "  - {link: r_elbow_link, point: [0.0328, 0, -0.08], force: [-30, 0, 0], frame: link,\n"
         "     start: 0.8, end: 2.5, ramp: 0.3}\n"
         "observer: {selection: push, joint_threshold: 0.8}\n"
         "observer_variants:\n  - {name: paper, isolation: paper}\n"
         "  - {name: robust, isolation: robust, surface: hull}\n";
}

TEST(Replay, GivesTheSameEstimatesAsRun) {
  const std::string dir = test::makeTempDir("proprio-replay");
  test::writeFile(dir + "/s.yaml", scenario());
  ASSERT_EQ(cli("run " + dir + "/s.yaml --out " + dir + "/run", dir + "/run.log"), 0)
      << test::readFile(dir + "/run.log");
  ASSERT_EQ(cli("replay " + dir + "/run/sensors.csv --robot " + test::ownModelUrdf() +
                    " --scenario " + dir + "/s.yaml --out " + dir + "/replay --no-progress",
                dir + "/replay.log"),
            0)
      << test::readFile(dir + "/replay.log");
  for (const char* f : {"estimates.csv", "estimates_paper.csv", "estimates_robust.csv"}) {
    const std::string a = test::readFile(dir + "/run/" + f),
                      b = test::readFile(dir + "/replay/" + f);
    EXPECT_GT(a.size(), 1000u) << f;
    EXPECT_TRUE(a == b) << f << " differs between run and replay";
  }
  // The run detected the push; the replay wrote its metrics and figures but no truth.
  const CsvTable est = readCsv(dir + "/replay/estimates.csv");
  int detected = 0;
  for (size_t r = 0; r < est.rows.size(); ++r) detected += est.text(r, "detected") == "1";
  EXPECT_GT(detected, 200);
  EXPECT_TRUE(std::filesystem::exists(dir + "/replay/metrics.json"));
  EXPECT_TRUE(std::filesystem::exists(dir + "/replay/force.svg"));
  EXPECT_FALSE(std::filesystem::exists(dir + "/replay/truth.csv"));
  // Progress on stderr and the summary table on stdout.
  const std::string run_log = test::readFile(dir + "/run.log");
  EXPECT_NE(run_log.find("proprio run: t"), std::string::npos);
  EXPECT_NE(run_log.find("variant"), std::string::npos);
  EXPECT_NE(run_log.find("r_elbow_link"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Replay, CliRefusesABrokenScenarioBeforeWritingAnything) {
  const std::string dir = test::makeTempDir("proprio-replay-bad");
  std::string bad = scenario();
  bad.replace(bad.find("r_elbow_link"), 12, "r_elbo_link");
  test::writeFile(dir + "/bad.yaml", bad);
  EXPECT_EQ(cli("run " + dir + "/bad.yaml --out " + dir + "/out", dir + "/log"), 1);
  const std::string log = test::readFile(dir + "/log");
  EXPECT_NE(log.find("proprio run: error: " + dir +
                     "/bad.yaml:8: contacts[0].link: robot "
                     "'proprio_humanoid' has no link 'r_elbo_link' (hint: did you mean "
                     "'r_elbow_link'?)"),
            std::string::npos)
      << log;
  EXPECT_FALSE(std::filesystem::exists(dir + "/out"));
  std::filesystem::remove_all(dir);
}

TEST(Replay, RefusesAMissingLog) {
  const std::string dir = test::makeTempDir("proprio-replay-missing");
  EXPECT_EQ(
      cli("replay " + dir + "/none.csv --robot " + test::ownModelUrdf() + " --out " + dir + "/out",
          dir + "/log"),
      1);
  EXPECT_NE(test::readFile(dir + "/log").find("none.csv"), std::string::npos);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace proprio
