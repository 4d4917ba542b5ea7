// The paper's HRP-4 experiment (experiments/paper_hrp4_arms.yaml) on the simulated robot with
// realistic noise, friction and 5 % model error, through both isolation methods.

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "proprio/experiments/runner.h"
#include "support/test_support.h"

namespace proprio {
namespace {

TEST(PaperHrp4, ForceWithinThreeNewtonsAndLinksPerMethod) {
  const std::string dir = test::makeTempDir("proprio-paper-hrp4");
  RunOptions options;
  options.out_dir = dir;
  options.progress = false;
  const RunResult result = runScenarioFile(
      std::string(PROPRIO_SOURCE_DIR) + "/experiments/paper_hrp4_arms.yaml", options);
  ASSERT_EQ(result.variants.size(), 2u);

  for (const char* f : {"estimates.csv", "estimates_paper.csv", "estimates_robust.csv", "truth.csv",
                        "sensors.csv", "metrics.json", "force.svg", "robot.svg", "force_paper.svg",
                        "force_robust.svg", "robot_paper.svg", "robot_robust.svg"})
    EXPECT_TRUE(std::filesystem::exists(dir + "/" + f)) << f;
  EXPECT_EQ(test::readFile(dir + "/estimates.csv"), test::readFile(dir + "/estimates_paper.csv"));

  std::ifstream in(dir + "/metrics.json");
  const nlohmann::json m = nlohmann::json::parse(in);
  ASSERT_EQ(m["variants"].size(), 2u);
  for (const auto& v : m["variants"]) {
    const nlohmann::json& metrics = v["metrics"];
    std::cout << v["name"].get<std::string>() << ": median force error "
              << metrics["force_error_N"]["median"] << " N, isolation accuracy "
              << metrics["isolation_accuracy"] << "\n";
    EXPECT_LT(metrics["force_error_N"]["median"].get<double>(), 3.0) << v["name"];
    ASSERT_EQ(metrics["windows"].size(), 4u) << "one window per push";
    for (const auto& w : metrics["windows"]) EXPECT_TRUE(w["detected"].get<bool>());
  }
  // Per contact, the link each method found most often (the report states them).
  ASSERT_EQ(m["contacts"].size(), 4u);
  for (const auto& c : m["contacts"]) {
    std::cout << c["name"].get<std::string>() << " (" << c["true_link"].get<std::string>()
              << "): paper -> " << c["link_found"]["paper"].get<std::string>() << ", robust -> "
              << c["link_found"]["robust"].get<std::string>() << "\n";
    EXPECT_FALSE(c["link_found"]["paper"].get<std::string>().empty());
    // Issue 11: under the realistic preset the robust isolation still finds every pushed link.
    EXPECT_EQ(c["link_found"]["robust"].get<std::string>(), c["true_link"].get<std::string>())
        << c["name"];
  }
  ASSERT_EQ(m["variants"][1]["name"], "robust");
  EXPECT_GT(m["variants"][1]["metrics"]["isolation_accuracy"].get<double>(), 0.95);
  // The paper's finding: with friction hiding the elbow torque, its isolation stops short of the
  // right elbow (HRP-4: "both elbow pushes were isolated to the shoulder").
  EXPECT_NE(m["contacts"][0]["link_found"]["paper"].get<std::string>(), "r_elbow_link");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace proprio
