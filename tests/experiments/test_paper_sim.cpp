// The paper's simulation experiment (experiments/paper_sim_elbows.yaml): the must-show items of
// issue 5, read from the files `proprio run` writes.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "proprio/experiments/csv.h"
#include "proprio/experiments/runner.h"
#include "support/test_support.h"

namespace proprio {
namespace {

struct Sample {
  bool detected = false;
  Eigen::Vector3d f_est = Eigen::Vector3d::Zero();
  std::string link;
  bool found = false;
  Eigen::Vector3d p_L_est = Eigen::Vector3d::Zero();
  Eigen::Vector3d f_true = Eigen::Vector3d::Zero();
  std::vector<std::string> true_links;
  std::map<std::string, Eigen::Vector3d> true_p_L;  // by link
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

class PaperSim : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::makeTempDir("proprio-paper-sim"));
    RunOptions options;
    options.out_dir = *dir_;
    options.progress = false;
    options.summary = true;
    runScenarioFile(std::string(PROPRIO_SOURCE_DIR) + "/experiments/paper_sim_elbows.yaml",
                    options);
  }
  static void TearDownTestSuite() {
    std::filesystem::remove_all(*dir_);
    delete dir_;
  }

  /// Per-sample data joined from estimates.csv and truth.csv by the text of t.
  static std::vector<Sample> samples() {
    const CsvTable est = readCsv(*dir_ + "/estimates.csv");
    const CsvTable truth = readCsv(*dir_ + "/truth.csv");
    std::map<std::string, size_t> index;
    std::vector<Sample> s(est.rows.size());
    for (size_t r = 0; r < est.rows.size(); ++r) {
      index[est.text(r, "t")] = r;
      s[r].detected = est.text(r, "detected") == "1";
      s[r].f_est = {est.number(r, "fx"), est.number(r, "fy"), est.number(r, "fz")};
      s[r].link = est.text(r, "link");
      s[r].found = est.text(r, "point_found") == "1";
      if (s[r].found)
        s[r].p_L_est = {est.number(r, "lx"), est.number(r, "ly"), est.number(r, "lz")};
    }
    for (size_t r = 0; r < truth.rows.size(); ++r) {
      Sample& x = s.at(index.at(truth.text(r, "t")));
      x.f_true +=
          Eigen::Vector3d(truth.number(r, "fx"), truth.number(r, "fy"), truth.number(r, "fz"));
      x.true_links.push_back(truth.text(r, "link"));
      x.true_p_L[truth.text(r, "link")] = {truth.number(r, "lx"), truth.number(r, "ly"),
                                           truth.number(r, "lz")};
    }
    return s;
  }

  static nlohmann::json metrics() {
    std::ifstream in(*dir_ + "/metrics.json");
    return nlohmann::json::parse(in);
  }

  static std::string* dir_;
};

std::string* PaperSim::dir_ = nullptr;

TEST_F(PaperSim, WritesTheOutputs) {
  for (const char* f :
       {"estimates.csv", "truth.csv", "sensors.csv", "metrics.json", "force.svg", "robot.svg"})
    EXPECT_TRUE(std::filesystem::exists(*dir_ + "/" + f)) << f;
  std::ifstream in(*dir_ + "/estimates.csv");
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header.rfind("t,detected,fx,fy,fz,link,point_found,px,py,pz,lx,ly,lz", 0), 0u);
  for (const char* svg : {"force.svg", "robot.svg"}) {
    const auto size = std::filesystem::file_size(*dir_ + "/" + svg);
    EXPECT_GT(size, 1000u) << svg;
    EXPECT_LT(size, 2000000u) << svg;
  }
}

TEST_F(PaperSim, DetectionFollowsTheThresholdCrossingsWithinTwoSamples) {
  const std::vector<Sample> s = samples();
  const double threshold = metrics()["variants"][0]["observer"]["threshold_N"].get<double>();
  const int n = static_cast<int>(s.size());
  std::vector<std::pair<int, int>> windows;  // truth ||f|| > threshold, inclusive
  for (int k = 0; k < n; ++k) {
    if (!(s[k].f_true.norm() > threshold)) continue;
    if (!windows.empty() && windows.back().second == k - 1) {
      windows.back().second = k;
    } else {
      windows.emplace_back(k, k);
    }
  }
  ASSERT_EQ(windows.size(), 2u) << "one window per contact";
  for (const auto& [begin, end] : windows) {
    int first = -1, last = -1;
    for (int k = std::max(0, begin - 2); k <= std::min(n - 1, end + 2); ++k)
      if (s[k].detected) {
        if (first < 0) first = k;
        last = k;
      }
    ASSERT_GE(first, 0);
    EXPECT_LE(std::abs(first - begin), 2) << "detection start vs crossing at sample " << begin;
    EXPECT_LE(std::abs(last - end), 2) << "detection end vs crossing at sample " << end;
    for (int k = first; k <= last; ++k) EXPECT_TRUE(s[k].detected) << "gap at sample " << k;
  }
  for (int k = 0; k < n; ++k) {
    bool near = false;
    for (const auto& [begin, end] : windows) near = near || (k >= begin - 2 && k <= end + 2);
    if (!near) {
      EXPECT_FALSE(s[k].detected) << "false alarm at sample " << k;
    }
  }
}

TEST_F(PaperSim, LinkForceAndPoint) {
  const std::vector<Sample> s = samples();
  int detected = 0, correct = 0, found = 0;
  std::vector<double> force_error, point_error;
  for (const Sample& x : s) {
    if (!x.detected) continue;
    ++detected;
    const bool ok =
        std::find(x.true_links.begin(), x.true_links.end(), x.link) != x.true_links.end();
    correct += ok ? 1 : 0;
    found += x.found ? 1 : 0;
    force_error.push_back((x.f_est - x.f_true).norm());
    if (x.found && ok) point_error.push_back((x.p_L_est - x.true_p_L.at(x.link)).norm());
  }
  ASSERT_GT(detected, 1000);
  const double link_rate = static_cast<double>(correct) / detected;
  const double found_rate = static_cast<double>(found) / detected;
  std::cout << "detected " << detected << " samples; link correct " << 100 * link_rate
            << " %; median force error " << median(force_error) << " N; found " << 100 * found_rate
            << " %; median point error " << 1e3 * median(point_error) << " mm\n";
  EXPECT_GE(link_rate, 0.99);
  EXPECT_LT(median(force_error), 0.5);
  EXPECT_GE(found_rate, 0.95);
  EXPECT_LT(median(point_error), 0.005);

  // metrics.json reports the same figures (over detected samples inside the windows).
  const nlohmann::json m = metrics()["metrics"];
  EXPECT_GE(m["isolation_accuracy"].get<double>(), 0.99);
  EXPECT_LT(m["force_error_N"]["median"].get<double>(), 0.5);
  EXPECT_GE(m["found_rate"].get<double>(), 0.95);
  EXPECT_LT(m["point_error_m"]["median"].get<double>(), 0.005);
  EXPECT_LT(m["false_alarm_rate"].get<double>(), 0.01);
  EXPECT_GT(m["update_time_s"]["median"].get<double>(), 0.0);
  for (const auto& w : m["windows"]) {
    EXPECT_TRUE(w["detected"].get<bool>());
    EXPECT_LE(std::abs(w["start_delay_samples"].get<int>()), 2);
    EXPECT_LE(std::abs(w["end_delay_samples"].get<int>()), 2);
  }
}

}  // namespace
}  // namespace proprio
