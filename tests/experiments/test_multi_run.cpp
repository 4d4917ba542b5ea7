// `proprio run experiments/two_elbows.yaml` end to end with the multi-contact estimator beside the
// single observer (issue 9): estimates_multi.csv, the per-contact metrics, the figures, the
// side-by-side summary, replay, and that `estimators: [single]` leaves the single outputs alone.
// Per-contact figures are recomputed here from estimates_multi.csv and truth.csv (the simulator's
// ground truth), not taken from the estimator or the metrics code.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "proprio/experiments/csv.h"
#include "proprio/experiments/runner.h"
#include "support/test_support.h"

namespace proprio {
namespace {

namespace fs = std::filesystem;

const char* kMultiColumns =
    "t,contact_id,detected,count,link,fx,fy,fz,point_found,px,py,pz,lx,ly,lz,identifiable,status";

std::string scenarioPath() {
  return std::string(PROPRIO_SOURCE_DIR) + "/experiments/two_elbows.yaml";
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

nlohmann::json readJson(const std::string& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in);
}

struct TrueContact {
  std::string link;
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_L = Eigen::Vector3d::Zero();
};

struct EstContact {
  int id = -1;
  std::string link;
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  bool found = false;
  Eigen::Vector3d p_L = Eigen::Vector3d::Zero();
};

struct Sample {
  bool detected = false;
  int count = 0;
  std::vector<EstContact> est;
  std::map<int, TrueContact> truth;  // by scenario contact
};

class MultiRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::makeTempDir("proprio-multi-run"));
    RunOptions options;
    options.out_dir = *dir_ + "/run";
    options.progress = false;
    std::ostringstream summary;
    options.summary_stream = &summary;
    result_ = new RunResult(runScenarioFile(scenarioPath(), options));
    summary_ = new std::string(summary.str());
    std::cout << *summary_;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete result_;
    delete summary_;
  }

  static std::string out(const std::string& file) { return *dir_ + "/run/" + file; }

  /// estimates_multi.csv and truth.csv joined by the text of t.
  static std::vector<Sample> samples() {
    const CsvTable est = readCsv(out("estimates_multi.csv"));
    const CsvTable truth = readCsv(out("truth.csv"));
    std::vector<Sample> s;
    std::map<std::string, size_t> index;
    for (size_t r = 0; r < est.rows.size(); ++r) {
      const std::string t = est.text(r, "t");
      if (!index.count(t)) {
        index[t] = s.size();
        s.emplace_back();
      }
      Sample& x = s[index[t]];
      x.detected = est.text(r, "detected") == "1";
      x.count = static_cast<int>(est.number(r, "count"));
      if (x.count == 0) continue;
      EstContact c;
      c.id = static_cast<int>(est.number(r, "contact_id"));
      c.link = est.text(r, "link");
      c.f = {est.number(r, "fx"), est.number(r, "fy"), est.number(r, "fz")};
      c.found = est.text(r, "point_found") == "1";
      if (c.found) c.p_L = {est.number(r, "lx"), est.number(r, "ly"), est.number(r, "lz")};
      x.est.push_back(c);
    }
    for (size_t r = 0; r < truth.rows.size(); ++r) {
      Sample& x = s.at(index.at(truth.text(r, "t")));
      TrueContact c;
      c.link = truth.text(r, "link");
      c.f = {truth.number(r, "fx"), truth.number(r, "fy"), truth.number(r, "fz")};
      c.p_L = {truth.number(r, "lx"), truth.number(r, "ly"), truth.number(r, "lz")};
      x.truth[static_cast<int>(truth.number(r, "contact"))] = c;
    }
    return s;
  }

  static double threshold() {
    return readJson(out("metrics.json"))["multi"]["metrics"]["threshold_N"].get<double>();
  }

  static std::string* dir_;
  static RunResult* result_;
  static std::string* summary_;
};

std::string* MultiRun::dir_ = nullptr;
RunResult* MultiRun::result_ = nullptr;
std::string* MultiRun::summary_ = nullptr;

TEST_F(MultiRun, WritesEstimatesMultiWithOneRowPerSampleAndContact) {
  for (const char* f : {"estimates.csv", "estimates_multi.csv", "truth.csv", "metrics.json",
                        "force.svg", "robot.svg", "force_multi.svg", "robot_multi.svg"})
    EXPECT_TRUE(fs::exists(out(f))) << f;
  std::ifstream in(out("estimates_multi.csv"));
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, kMultiColumns);

  const CsvTable est = readCsv(out("estimates_multi.csv"));
  const CsvTable single = readCsv(out("estimates.csv"));
  std::map<std::string, int> rows_of;
  std::map<std::string, std::set<std::string>> ids_of;
  for (size_t r = 0; r < est.rows.size(); ++r) {
    const std::string t = est.text(r, "t");
    ++rows_of[t];
    const int count = static_cast<int>(est.number(r, "count"));
    if (count == 0) {
      // The one row of a sample without a contact: every contact field empty.
      for (const char* col : {"contact_id", "link", "fx", "px", "lx", "identifiable"})
        EXPECT_TRUE(est.text(r, col).empty()) << "row " << r << " " << col;
      continue;
    }
    EXPECT_TRUE(ids_of[t].insert(est.text(r, "contact_id")).second) << "id twice at t " << t;
    EXPECT_FALSE(est.text(r, "link").empty()) << "row " << r;
    for (const char* col : {"fx", "fy", "fz"}) EXPECT_TRUE(std::isfinite(est.number(r, col)));
    if (est.text(r, "point_found") != "1") continue;
    for (const char* col : {"px", "py", "pz", "lx", "ly", "lz"}) {
      EXPECT_TRUE(std::isfinite(est.number(r, col))) << "row " << r << " " << col;
    }
  }
  // Every sample of the single estimates has its rows, as many as its count (or one).
  ASSERT_EQ(rows_of.size(), single.rows.size());
  for (size_t r = 0; r < est.rows.size(); ++r) {
    const int count = static_cast<int>(est.number(r, "count"));
    EXPECT_EQ(rows_of[est.text(r, "t")], std::max(1, count)) << "t " << est.text(r, "t");
  }
  // The figures have one lane per scenario contact.
  const std::string svg = test::readFile(out("force_multi.svg"));
  EXPECT_NE(svg.find("left elbow (true link l_elbow_link)"), std::string::npos);
  EXPECT_NE(svg.find("right elbow (true link r_elbow_link)"), std::string::npos);
}

TEST_F(MultiRun, EachElbowIsFoundWithItsForceAndPoint) {
  // Issue 9, noise-free, exact model, compliant feet, two contacts on different branches: per
  // contact, link correct on >= 99 % of samples, median force error <= 0.5 N, point found on
  // >= 95 %, median point error <= 5 mm. Counted from the files, over the detected samples in
  // which the contact's own force exceeds the threshold.
  const std::vector<Sample> s = samples();
  const double thr = threshold();
  const nlohmann::json contacts = readJson(out("metrics.json"))["multi"]["metrics"]["contacts"];
  ASSERT_EQ(contacts.size(), 2u);
  for (int c = 0; c < 2; ++c) {
    int samples = 0, on_link = 0, found = 0;
    std::vector<double> force_error, point_error;
    for (const Sample& x : s) {
      auto it = x.truth.find(c);
      if (it == x.truth.end() || !(it->second.f.norm() > thr) || !x.detected) continue;
      ++samples;
      const EstContact* best = nullptr;
      for (const auto& e : x.est)
        if (e.link == it->second.link &&
            (!best || (e.p_L - it->second.p_L).norm() < (best->p_L - it->second.p_L).norm()))
          best = &e;
      if (!best) continue;
      ++on_link;
      force_error.push_back((best->f - it->second.f).norm());
      if (!best->found) continue;
      ++found;
      point_error.push_back((best->p_L - it->second.p_L).norm());
    }
    ASSERT_GT(samples, 1000) << "contact " << c;
    const double link_rate = static_cast<double>(on_link) / samples;
    const double found_rate = static_cast<double>(found) / samples;
    std::cout << contacts[c]["name"].get<std::string>() << ": " << samples << " samples, link "
              << 100 * link_rate << " %, median force error " << median(force_error) << " N, found "
              << 100 * found_rate << " %, median point error " << 1e3 * median(point_error)
              << " mm\n";
    EXPECT_GE(link_rate, 0.99) << "contact " << c;
    EXPECT_LE(median(force_error), 0.5) << "contact " << c;
    EXPECT_GE(found_rate, 0.95) << "contact " << c;
    EXPECT_LE(median(point_error), 0.005) << "contact " << c;

    // metrics.json agrees with the count from the files.
    const nlohmann::json& m = contacts[c];
    EXPECT_EQ(m["samples"].get<int>(), samples);
    EXPECT_NEAR(m["link_accuracy"].get<double>(), link_rate, 1e-12);
    EXPECT_NEAR(m["found_rate"].get<double>(), found_rate, 1e-12);
    EXPECT_LE(m["force_error_N"]["median"].get<double>(), 0.5);
    EXPECT_LE(m["point_error_m"]["median"].get<double>(), 0.005);
    EXPECT_EQ(m["true_link"].get<std::string>(), c == 0 ? "l_elbow_link" : "r_elbow_link");
  }
}

TEST_F(MultiRun, ContactCountFollowsArrivalsAndDeparturesWithinThreeSamples) {
  const std::vector<Sample> s = samples();
  const double thr = threshold();
  const int n = static_cast<int>(s.size());
  std::vector<int> true_count(n), est_count(n);
  for (int k = 0; k < n; ++k) {
    for (const auto& [c, tc] : s[k].truth) true_count[k] += tc.f.norm() > thr ? 1 : 0;
    est_count[k] = s[k].count;
  }
  int changes = 0;
  for (int k = 1; k < n; ++k) {
    if (true_count[k] == true_count[k - 1]) continue;
    ++changes;
    bool followed = false;
    for (int j = std::max(1, k - 3); j <= std::min(n - 1, k + 3); ++j)
      followed = followed || (est_count[j] == true_count[k] && est_count[j - 1] != est_count[j]);
    EXPECT_TRUE(followed) << "true count " << true_count[k - 1] << " -> " << true_count[k]
                          << " at sample " << k;
  }
  EXPECT_EQ(changes, 4) << "two arrivals and two departures";
  const nlohmann::json m = readJson(out("metrics.json"))["multi"]["metrics"];
  ASSERT_EQ(m["count_changes"].size(), 4u);
  for (const auto& ch : m["count_changes"]) {
    EXPECT_TRUE(ch["followed"].get<bool>());
    EXPECT_LE(std::abs(ch["delay_samples"].get<int>()), 3);
  }
  EXPECT_GT(m["count_accuracy"].get<double>(), 0.95);
}

TEST_F(MultiRun, MetricsAndSummaryPutSingleAndMultiSideBySide) {
  const nlohmann::json root = readJson(out("metrics.json"));
  ASSERT_TRUE(root.contains("multi"));
  const nlohmann::json& multi = root["multi"];
  EXPECT_EQ(multi["estimates"].get<std::string>(), "estimates_multi.csv");
  EXPECT_EQ(multi["config"]["solver"].get<std::string>(), "ipopt");
  EXPECT_EQ(multi["config"]["direction"].get<std::string>(), "pull");
  EXPECT_GT(multi["metrics"]["solve_time_s"]["count"].get<int>(), 1000);
  // The single observer is still there, as without multi-contact.
  EXPECT_TRUE(root.contains("variants"));
  EXPECT_TRUE(root.contains("metrics"));
  // Scored the same way, the single observer (one contact per sample) cannot have both elbows
  // while both pull: its link rate is well below the multi-contact estimator's on one of them.
  const nlohmann::json& single = multi["single_as_multi"]["contacts"];
  const nlohmann::json& est = multi["metrics"]["contacts"];
  double single_worst = 1.0, multi_worst = 1.0;
  for (int c = 0; c < 2; ++c) {
    single_worst = std::min(single_worst, single[c]["link_accuracy"].get<double>());
    multi_worst = std::min(multi_worst, est[c]["link_accuracy"].get<double>());
  }
  EXPECT_LT(single_worst, 0.9);
  EXPECT_GT(multi_worst, single_worst);

  ASSERT_TRUE(result_->multi.has_value());
  EXPECT_EQ(result_->multi->solver, "ipopt");
  EXPECT_NE(summary_->find("single: link%"), std::string::npos) << *summary_;
  EXPECT_NE(summary_->find("multi:  link%"), std::string::npos) << *summary_;
  EXPECT_NE(summary_->find("multi-contact (solver ipopt"), std::string::npos) << *summary_;
  for (const char* name : {"left elbow", "right elbow"})
    EXPECT_NE(summary_->find(name), std::string::npos) << name;
}

TEST_F(MultiRun, ReplayRunsMultiWhenTheScenarioAsksAndReproducesIt) {
  ReplayOptions replay;
  replay.log = out("sensors.csv");
  replay.urdf = std::string(PROPRIO_MODELS_DIR) + "/proprio_humanoid/urdf/proprio_humanoid.urdf";
  replay.scenario = scenarioPath();
  RunOptions options;
  options.out_dir = *dir_ + "/replay";
  options.progress = false;
  options.summary = false;
  const RunResult r = replayLog(replay, options);
  ASSERT_TRUE(r.multi.has_value());
  // time_budget_ms: 0 in two_elbows.yaml: the solves do not depend on the machine's speed.
  EXPECT_EQ(test::readFile(*dir_ + "/replay/estimates_multi.csv"),
            test::readFile(out("estimates_multi.csv")));
  EXPECT_TRUE(fs::exists(*dir_ + "/replay/force_multi.svg"));
  // Without a scenario, a replay runs the single observer only.
  replay.scenario.clear();
  options.out_dir = *dir_ + "/replay_single";
  const RunResult plain = replayLog(replay, options);
  EXPECT_FALSE(plain.multi.has_value());
  EXPECT_FALSE(fs::exists(*dir_ + "/replay_single/estimates_multi.csv"));
}

TEST(MultiRunOptions, SingleOnlyWritesWhatItWroteBeforeAndMultiDoesNotChangeIt) {
  // A shortened two_elbows (2.5 s) run twice: `estimators: [single]` and `[single, multi]`.
  const std::string dir = test::makeTempDir("proprio-multi-options");
  Scenario sc = parseScenarioFile(scenarioPath());
  sc.simulation.duration = 2.5;
  sc.contacts[0].start = 0.5, sc.contacts[0].end = 2.0, sc.contacts[0].ramp = 0.3;
  sc.contacts[1].start = 1.0, sc.contacts[1].end = 2.4, sc.contacts[1].ramp = 0.3;
  RunOptions options;
  options.progress = false;
  std::ostringstream single_summary, both_summary;
  Scenario single = sc;
  single.estimators = {true, false};
  options.out_dir = dir + "/single";
  options.summary_stream = &single_summary;
  const RunResult rs = runScenario(single, options);
  options.out_dir = dir + "/both";
  options.summary_stream = &both_summary;
  const RunResult rb = runScenario(sc, options);
  EXPECT_FALSE(rs.multi.has_value());
  ASSERT_TRUE(rb.multi.has_value());
  for (const char* f : {"estimates_multi.csv", "force_multi.svg", "robot_multi.svg"}) {
    EXPECT_FALSE(fs::exists(dir + "/single/" + f)) << f;
    EXPECT_TRUE(fs::exists(dir + "/both/" + f)) << f;
  }
  // The single observer's outputs are the same bytes whether or not multi-contact runs beside it.
  for (const char* f : {"estimates.csv", "truth.csv", "sensors.csv", "force.svg", "robot.svg"})
    EXPECT_EQ(test::readFile(dir + "/single/" + f), test::readFile(dir + "/both/" + f)) << f;
  nlohmann::json js = readJson(dir + "/single/metrics.json");
  nlohmann::json jb = readJson(dir + "/both/metrics.json");
  EXPECT_FALSE(js.contains("multi"));
  jb.erase("multi");
  // Update times differ between runs; everything else is the same.
  for (auto* j : {&js, &jb})
    for (auto& v : (*j)["variants"]) v["metrics"].erase("update_time_s");
  js["metrics"].erase("update_time_s");
  jb["metrics"].erase("update_time_s");
  EXPECT_EQ(js, jb);
  EXPECT_EQ(single_summary.str().find("multi-contact"), std::string::npos);
  EXPECT_NE(both_summary.str().find("multi-contact"), std::string::npos);

  // `estimators: [multi]`: the single observer computes the residual but writes nothing.
  Scenario multi = sc;
  multi.estimators = {false, true};
  options.out_dir = dir + "/multi";
  std::ostringstream multi_summary;
  options.summary_stream = &multi_summary;
  const RunResult rm = runScenario(multi, options);
  ASSERT_TRUE(rm.multi.has_value());
  EXPECT_FALSE(fs::exists(dir + "/multi/estimates.csv"));
  EXPECT_FALSE(fs::exists(dir + "/multi/force.svg"));
  EXPECT_EQ(test::readFile(dir + "/multi/estimates_multi.csv"),
            test::readFile(dir + "/both/estimates_multi.csv"));
  EXPECT_FALSE(readJson(dir + "/multi/metrics.json").contains("variants"));
  EXPECT_EQ(multi_summary.str().find("variant "), std::string::npos) << multi_summary.str();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace proprio
