// A real Slurm run of a small sweep: tests/experiments/slurm_localhost.sh starts munge, slurmctld
// and slurmd on localhost, submits a 4-task array (experiments/slurm/sweep.sbatch) and the merge
// job; the merged results.csv must equal, byte for byte, the same sweep run on one machine. Fails,
// does not skip, when Slurm cannot start.

#include <gtest/gtest.h>

#include <cstdlib>
#include <sstream>
#include <string>

#include "proprio/experiments/sweep.h"
#include "support/test_support.h"

namespace proprio {
namespace {

TEST(SweepSlurm, ArrayJobMergesToTheOneMachineResult) {
  const std::string dir = test::makeTempDir("sweep-slurm");
  const std::string sweep = dir + "/sweep.yaml";
  test::writeFile(sweep, "robot:\n  urdf: " + test::ownModelUrdf() + R"(
trials: 40
seed: 21
contacts:
  counts: {1: 0.5, 2: 0.5}
  links: ["*arm*", "*elbow*", "*wrist*", head_link]
estimators:
  - {name: robust, type: single, observer: {isolation: robust, selection: push}}
)");
  SweepOptions o;
  o.out_dir = dir + "/one";
  o.progress = false;
  o.plots = false;
  std::ostringstream sink;
  o.summary_stream = &sink;
  runSweepFile(sweep, o);
  const std::string cmd = "bash " + std::string(PROPRIO_SOURCE_DIR) +
                          "/tests/experiments/slurm_localhost.sh " + dir + "/slurm " + PROPRIO_CLI +
                          " " + sweep + " " + PROPRIO_SOURCE_DIR + " > " + dir + "/slurm.log 2>&1";
  const int status = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << test::readFile(dir + "/slurm.log");
  const std::string one = test::readFile(dir + "/one/results.csv");
  ASSERT_GT(one.size(), 500u);
  EXPECT_EQ(one, test::readFile(dir + "/slurm/out/merged/results.csv"));
  for (int k = 0; k < 4; ++k)
    EXPECT_FALSE(
        test::readFile(dir + "/slurm/out/shard_" + std::to_string(k) + "/results.csv").empty());
}

}  // namespace
}  // namespace proprio
