// view.html: the pages of a run, a replay and an isolability map, opened in Debian's Chromium
// (headless, WebGL through SwiftShader), read back through the state the page exposes for tests
// (the proprio-state element) and saved as screenshots under the build folder
// (build/tests/view/*.png). Plus the page writer's own checks (sizes, decimation, bad input).

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/csv.h"
#include "proprio/experiments/view.h"
#include "support/test_support.h"

namespace proprio {
namespace {

namespace fs = std::filesystem;

int shell(const std::string& cmd) {
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

int cli(const std::string& args, const std::string& log) {
  return shell(std::string(PROPRIO_CLI) + " " + args + " > " + log + " 2>&1");
}

std::string screenshotDir() {
  const std::string dir = PROPRIO_VIEW_TEST_OUTPUT_DIR;
  fs::create_directories(dir);
  return dir;
}

std::string unescapeHtml(std::string s) {
  const std::pair<const char*, const char*> entities[] = {{"&lt;", "<"},    {"&gt;", ">"},
                                                          {"&quot;", "\""}, {"&#39;", "'"},
                                                          {"&nbsp;", " "},  {"&amp;", "&"}};
  for (const auto& [from, to] : entities)
    for (size_t p = s.find(from); p != std::string::npos; p = s.find(from, p + 1))
      s.replace(p, std::strlen(from), to);
  return s;
}

/// Opens `page#fragment&test` in headless Chromium, saves a screenshot and returns the page's test
/// state (the JSON in its proprio-state element).
nlohmann::json openInChromium(const std::string& page, const std::string& fragment,
                              const std::string& screenshot) {
  const std::string profile = test::makeTempDir("proprio-chromium");
  const std::string dom = profile + "/dom.html", err = profile + "/stderr.txt";
  fs::remove(screenshot);
  const std::string cmd =
      "timeout 240 chromium --headless --no-sandbox --use-angle=swiftshader "
      "--enable-unsafe-swiftshader --disable-gpu-sandbox --disable-background-networking "
      "--disable-component-update --disable-sync --no-first-run --hide-scrollbars "
      "--user-data-dir=" +
      profile + " --window-size=1280,800 --virtual-time-budget=8000 --screenshot=" + screenshot +
      " --dump-dom 'file://" + fs::absolute(page).string() + "#" + fragment + "&test' > " + dom +
      " 2> " + err;
  const int status = shell(cmd);
  const std::string text = test::readFile(dom);
  const std::string errors = test::readFile(err);
  fs::remove_all(profile);
  EXPECT_EQ(status, 0) << "chromium failed (is Debian's chromium installed? scripts/setup.sh "
                          "installs it):\n"
                       << errors;
  const std::string open = "<pre id=\"proprio-state\" hidden=\"\">";
  const size_t a = text.find(open);
  const size_t b = a == std::string::npos ? a : text.find("</pre>", a);
  if (b == std::string::npos) {
    ADD_FAILURE() << "no proprio-state element in the page's DOM:\n"
                  << text.substr(0, 2000) << "\n"
                  << errors;
    return nlohmann::json::object();
  }
  const std::string state = unescapeHtml(text.substr(a + open.size(), b - a - open.size()));
  try {
    return nlohmann::json::parse(state);
  } catch (const std::exception& e) {
    ADD_FAILURE() << "proprio-state is not JSON (" << e.what() << "): " << state.substr(0, 2000);
    return nlohmann::json::object();
  }
}

double dist(const nlohmann::json& a, const Eigen::Vector3d& b) {
  return std::sqrt(std::pow(a[0].get<double>() - b.x(), 2) +
                   std::pow(a[1].get<double>() - b.y(), 2) +
                   std::pow(a[2].get<double>() - b.z(), 2));
}

/// The row of `table` whose t is nearest to `t`.
size_t rowAt(const CsvTable& table, double t) {
  size_t best = 0;
  for (size_t r = 0; r < table.rows.size(); ++r)
    if (std::abs(table.number(r, "t") - t) < std::abs(table.number(best, "t") - t)) best = r;
  return best;
}

/// The page was drawn: a robot on the canvas, all its triangles rendered, no error.
void expectDrawn(const nlohmann::json& s) {
  ASSERT_TRUE(s.value("ready", false)) << s.dump();
  EXPECT_TRUE(s["errors"].empty()) << s["errors"].dump();
  const nlohmann::json& c = s["canvas"];
  EXPECT_GT(c["width"].get<int>(), 600);
  EXPECT_GT(c["non_background"].get<double>(), 0.05) << "canvas looks blank: " << c.dump();
  EXPECT_GE(c["triangles"].get<int>(), c["mesh_triangles"].get<int>());
  EXPECT_GT(c["mesh_triangles"].get<int>(), 10000);
}

/// A 3 s run, no noise: the right elbow pushed from 0.8 s to 2.5 s; two observer variants.
std::string scenario() {
  return "robot:\n  urdf: " + test::ownModelUrdf() +
         "\n  posture: {r_shoulder_pitch: -0.5, r_elbow: -0.5, r_shoulder_roll: -0.2}\n"
         "simulation: {duration: 3.0, rate: 200, seed: 11}\n"
         "contacts:\n"
         "  - {link: r_elbow_link, point: [0.0328, 0, -0.08], force: [-30, 0, 0], frame: link,\n"
         "     start: 0.8, end: 2.5, ramp: 0.3}\n"
         "observer: {selection: push, joint_threshold: 0.1}\n"
         "observer_variants:\n  - {name: paper, isolation: paper}\n"
         "  - {name: robust, isolation: robust}\n";
}

class ViewPages : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new std::string(test::makeTempDir("proprio-view"));
    test::writeFile(*dir_ + "/s.yaml", scenario());
    run_status_ =
        cli("run " + *dir_ + "/s.yaml --out " + *dir_ + "/run --no-progress", *dir_ + "/run.log");
    replay_status_ =
        cli("replay " + *dir_ + "/run/sensors.csv --robot " + test::ownModelUrdf() +
                " --scenario " + *dir_ + "/s.yaml --out " + *dir_ + "/replay --no-progress",
            *dir_ + "/replay.log");
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::string* dir_;
  static int run_status_, replay_status_;
};
std::string* ViewPages::dir_ = nullptr;
int ViewPages::run_status_ = -1;
int ViewPages::replay_status_ = -1;

TEST_F(ViewPages, RunPageShowsTheContactAtTheSliderTimeAndNoContactBefore) {
  ASSERT_EQ(run_status_, 0) << test::readFile(*dir_ + "/run.log");
  const std::string page = *dir_ + "/run/view.html";
  ASSERT_TRUE(fs::exists(page));
  EXPECT_LT(fs::file_size(page), 10u << 20);
  EXPECT_NE(test::readFile(*dir_ + "/run.log").find("view.html:"), std::string::npos);
  // Self-contained: no reference to anything outside the file.
  const std::string html = test::readFile(page);
  for (const char* ref : {"src=\"http", "src='http", "<link ", "src=\"file", "import("})
    EXPECT_EQ(html.find(ref), std::string::npos) << ref;

  // Slide to 0.4 s (no contact), then click the |f| panel at 1.6 s (the push held).
  const std::string png = screenshotDir() + "/run_t1.6.png";
  const nlohmann::json s = openInChromium(page, "slide=0.4&click=1.6", png);
  expectDrawn(s);
  ASSERT_TRUE(fs::exists(png));
  EXPECT_GT(fs::file_size(png), 20000u);
  EXPECT_EQ(s["kind"], "run");
  EXPECT_TRUE(s["has_truth"].get<bool>());
  // One track per observer variant and one for the multi-contact estimator, each its own colour.
  ASSERT_EQ(s["tracks"].size(), 3u);
  EXPECT_EQ(s["tracks"][0]["name"], "paper");
  EXPECT_EQ(s["tracks"][1]["name"], "robust");
  EXPECT_EQ(s["tracks"][2]["name"].get<std::string>().rfind("multi (", 0), 0u);
  std::set<std::string> colours;
  for (const auto& tr : s["tracks"]) colours.insert(tr["colour"].get<std::string>());
  EXPECT_EQ(colours.size(), 3u);

  // The history: the slider at 0.4 s showed no contact, in words.
  const nlohmann::json& h = s["history"];
  ASSERT_GE(h.size(), 2u);
  const nlohmann::json& before = h[h.size() - 2];
  EXPECT_NEAR(before["t"].get<double>(), 0.4, 1.0 / 30);
  for (const auto& tr : before["tracks"]) {
    EXPECT_FALSE(tr["contact"].get<bool>());
    EXPECT_EQ(tr["status"], "no contact");
  }
  EXPECT_EQ(before["truth"], 0);
  EXPECT_EQ(before["tracks"].size(), 3u);
  EXPECT_NE(before["side_text"].get<std::string>().find("no contact"), std::string::npos);

  // The click moved the slider to 1.6 s, where the true contact and the estimates are shown.
  const nlohmann::json& now = s["shown"];
  const double t = now["t"].get<double>();
  EXPECT_NEAR(t, 1.6, 1.0 / 30);
  EXPECT_EQ(s["slider"], now["frame"]);
  const CsvTable truth = readCsv(*dir_ + "/run/truth.csv");
  const size_t tr = rowAt(truth, t);
  ASSERT_NEAR(truth.number(tr, "t"), t, 1e-4);
  ASSERT_EQ(now["truth"].size(), 1u);
  const nlohmann::json& tc = now["truth"][0];
  EXPECT_EQ(tc["link"], "r_elbow_link");
  EXPECT_TRUE(tc["arrow"].get<bool>());
  const Eigen::Vector3d p_true(truth.number(tr, "px"), truth.number(tr, "py"),
                               truth.number(tr, "pz"));
  const Eigen::Vector3d f_true(truth.number(tr, "fx"), truth.number(tr, "fy"),
                               truth.number(tr, "fz"));
  EXPECT_LT(dist(tc["p"], p_true), 1e-5);
  EXPECT_LT(dist(tc["f"], f_true), 1e-3);
  // Each track shows what its estimator wrote: the paper's isolation stops at the shoulder in this
  // posture (no arm joint axis crosses the line of action), the robust one finds the elbow.
  std::set<std::string> highlighted;
  for (int k = 0; k < 2; ++k) {
    const nlohmann::json& e = now["tracks"][k];
    const std::string name = e["name"];
    SCOPED_TRACE(name);
    const CsvTable est = readCsv(*dir_ + "/run/estimates_" + name + ".csv");
    const size_t r = rowAt(est, t);
    ASSERT_NEAR(est.number(r, "t"), t, 1e-4);
    EXPECT_EQ(e["contact"].get<bool>(), est.text(r, "status") == "contact");
    ASSERT_EQ(e["shown"].size(), 1u);
    const nlohmann::json& c = e["shown"][0];
    EXPECT_EQ(c["link"], est.text(r, "link"));
    EXPECT_EQ(c["line"].get<bool>(), est.text(r, "line_determined") == "1");
    EXPECT_TRUE(c["arrow"].get<bool>());
    EXPECT_LT(dist(c["f"],
                   Eigen::Vector3d(est.number(r, "fx"), est.number(r, "fy"), est.number(r, "fz"))),
              1e-4);
    EXPECT_EQ(c["point"].is_array(), est.text(r, "point_found") == "1");
    if (c["point"].is_array()) {
      EXPECT_LT(dist(c["point"], Eigen::Vector3d(est.number(r, "px"), est.number(r, "py"),
                                                 est.number(r, "pz"))),
                1e-5);
    }
    if (c["highlighted"].get<bool>()) highlighted.insert(c["link"].get<std::string>());
  }
  EXPECT_EQ(highlighted.size(), 2u);
  // The multi-contact track shows what estimates_multi.csv holds at that time.
  {
    const nlohmann::json& e = now["tracks"][2];
    const CsvTable est = readCsv(*dir_ + "/run/estimates_multi.csv");
    std::vector<size_t> rows;
    const double t_row = est.number(rowAt(est, t), "t");
    ASSERT_NEAR(t_row, t, 1e-4);
    for (size_t r = 0; r < est.rows.size(); ++r)
      if (est.number(r, "t") == t_row && est.text(r, "count") != "0") rows.push_back(r);
    ASSERT_EQ(e["shown"].size(), rows.size());
    ASSERT_FALSE(rows.empty());
    EXPECT_EQ(e["contact"].get<bool>(), est.text(rows[0], "status") == "solved");
    for (size_t i = 0; i < rows.size(); ++i) {
      const nlohmann::json& c = e["shown"][i];
      EXPECT_EQ(c["link"], est.text(rows[i], "link"));
      EXPECT_LT(dist(c["f"], Eigen::Vector3d(est.number(rows[i], "fx"), est.number(rows[i], "fy"),
                                             est.number(rows[i], "fz"))),
                1e-4);
      EXPECT_EQ(c["point"].is_array(), est.text(rows[i], "identifiable") == "1");
    }
  }
  // Against the simulator's truth: the robust track shows the right link and point.
  const nlohmann::json& robust = now["tracks"][1]["shown"][0];
  EXPECT_EQ(robust["link"], "r_elbow_link");
  EXPECT_EQ(now["tracks"][1]["status"], "contact");
  ASSERT_TRUE(robust["point"].is_array());
  EXPECT_LT(dist(robust["point"], p_true), 0.01);
  EXPECT_LT(dist(robust["f"], f_true), 0.05 * f_true.norm());
  EXPECT_NE(now["side_text"].get<std::string>().find("r_elbow_link"), std::string::npos);
}

TEST_F(ViewPages, ReplayPageShowsTheEstimatesAlone) {
  ASSERT_EQ(replay_status_, 0) << test::readFile(*dir_ + "/replay.log");
  const std::string page = *dir_ + "/replay/view.html";
  ASSERT_TRUE(fs::exists(page));
  const std::string png = screenshotDir() + "/replay_t1.6.png";
  const nlohmann::json s = openInChromium(page, "slide=1.6", png);
  expectDrawn(s);
  ASSERT_TRUE(fs::exists(png));
  EXPECT_EQ(s["kind"], "replay");
  EXPECT_FALSE(s["has_truth"].get<bool>());
  ASSERT_EQ(s["tracks"].size(), 2u);
  const nlohmann::json& now = s["shown"];
  EXPECT_TRUE(now["truth"].empty());
  EXPECT_NEAR(now["t"].get<double>(), 1.6, 1.0 / 30);
  EXPECT_EQ(s["slider"], now["frame"]);
  // What the page shows is what the estimator wrote.
  const CsvTable est = readCsv(*dir_ + "/replay/estimates_robust.csv");
  const size_t r = rowAt(est, now["t"].get<double>());
  ASSERT_EQ(est.text(r, "status"), "contact");
  const nlohmann::json& c = now["tracks"][1]["shown"][0];
  EXPECT_EQ(c["link"], est.text(r, "link"));
  EXPECT_LT(dist(c["point"],
                 Eigen::Vector3d(est.number(r, "px"), est.number(r, "py"), est.number(r, "pz"))),
            1e-5);
  EXPECT_LT(
      dist(c["f"], Eigen::Vector3d(est.number(r, "fx"), est.number(r, "fy"), est.number(r, "fz"))),
      1e-4);
}

TEST(View, IsolabilityMapColoursEachLinkByItsRate) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  IsolabilityMapData d;
  d.title = "Isolability map (synthetic rates)";
  // Synthetic: the rate falls from the hands to the trunk, as a sweep on the arms would give.
  const std::map<std::string, double> rates = {
      {"r_hand_link", 1.0},           {"l_hand_link", 1.0},          {"r_forearm_link", 0.97},
      {"l_forearm_link", 0.96},       {"r_elbow_link", 0.9},         {"l_elbow_link", 0.88},
      {"r_shoulder_yaw_link", 0.7},   {"l_shoulder_yaw_link", 0.66}, {"r_shoulder_roll_link", 0.4},
      {"l_shoulder_roll_link", 0.35}, {"head_link", 0.55},           {"torso_link", 0.1},
      {"r_thigh_link", 0.3},          {"l_thigh_link", 0.0}};
  d.rate = rates;
  d.table = "contacts  estimator  isolation %  found %\n1         single     71.2         68.0\n";
  const std::string dir = test::makeTempDir("proprio-view-map");
  const std::string page = dir + "/isolability.html";
  writeIsolabilityMap(page, robot, d);
  const std::string png = screenshotDir() + "/isolability_map.png";
  const nlohmann::json s = openInChromium(page, "", png);
  expectDrawn(s);
  ASSERT_TRUE(fs::exists(png));
  EXPECT_EQ(s["kind"], "map");
  int seen = 0;
  for (const auto& m : s["map"]) {
    const std::string link = m["link"];
    const auto it = rates.find(link);
    if (it == rates.end()) {
      EXPECT_TRUE(m["rate"].is_null()) << link;
      EXPECT_EQ(m["colour"], "#e8e8e8") << link;
      continue;
    }
    ++seen;
    EXPECT_NEAR(m["rate"].get<double>(), it->second, 1e-9) << link;
    if (it->second == 1.0) {
      EXPECT_EQ(m["colour"], "#1a9850") << link;
    } else if (it->second == 0.0) {
      EXPECT_EQ(m["colour"], "#d73027") << link;
    }
  }
  EXPECT_EQ(seen, static_cast<int>(rates.size()));
  EXPECT_NE(s["side_text"].get<std::string>().find("isolation %"), std::string::npos);
  fs::remove_all(dir);
}

/// 45 s at 200 Hz of the project's robot swaying, two estimators with a contact on every sample.
ViewData longRun(const RobotModel& robot) {
  ViewData d;
  const int n = 45 * 200;
  const int elbow = robot.bodyIndex("r_elbow_link");
  for (int k = 0; k < n; ++k) {
    const double t = k / 200.0;
    d.t.push_back(t);
    d.q.push_back(Eigen::VectorXd::Constant(robot.dof(), 0.2 * std::sin(t)));
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = Eigen::Vector3d(0.01 * t, 0, 0.8);
    d.X_WB.push_back(X);
    ViewContact c;
    c.body = elbow;
    c.f_W = Eigen::Vector3d(-20, 5, 3 * std::sin(t));
    c.has_line = c.has_point = true;
    c.p_WL = c.p_WC = Eigen::Vector3d(0.2, -0.3, 1.0);
    c.d_W = c.f_W.normalized();
    d.truth.push_back({c});
    for (int e = 0; e < 2; ++e) {
      if (k == 0) d.tracks.push_back({e ? "multi" : "single", "", 5.9, {}});
      ViewSample s;
      s.contact = true;
      s.status = "contact";
      s.f_W = c.f_W;
      s.contacts = {c, c};
      d.tracks[e].samples.push_back(s);
    }
  }
  return d;
}

TEST(View, A45SecondRunOfTheProjectsRobotStaysUnder10MB) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  const ViewData d = longRun(robot);
  ViewStats stats;
  const auto begin = std::chrono::steady_clock::now();
  const std::string html = viewHtml(robot, d, {}, &stats);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  EXPECT_EQ(stats.bytes, html.size());
  EXPECT_LT(html.size(), 10u << 20);
  EXPECT_LE(stats.frames, 45 * 30 + 1);
  EXPECT_GE(stats.frames, 45 * 28);  // 200 Hz sub-sampled by 7: 28.6 fps
  EXPECT_EQ(stats.triangles, 39872);
  EXPECT_NE(html.find("three.js"), std::string::npos);
  EXPECT_EQ(html.find("/*PROPRIO_DATA*/"), std::string::npos);
  std::cout << "45 s page: " << html.size() / 1e6 << " MB, " << stats.frames << " frames, "
            << seconds << " s\n";
}

TEST(View, RefusesDataThatDoNotFitTheRobot) {
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  ViewData d;
  d.t = {0.0, 0.1};
  d.q = {Eigen::VectorXd::Zero(robot.dof()), Eigen::VectorXd::Zero(robot.dof())};
  d.X_WB = {Eigen::Isometry3d::Identity(), Eigen::Isometry3d::Identity()};
  auto message = [&](const ViewData& data) {
    try {
      viewHtml(robot, data);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  ViewData bad = d;
  bad.q[1] = Eigen::VectorXd::Zero(3);
  EXPECT_EQ(message(bad), "view: posture 1 has 3 coordinates, robot 'proprio_humanoid' has 37");
  bad = d;
  bad.t[1] = 0.0;
  EXPECT_NE(message(bad).find("time does not increase at sample 1"), std::string::npos);
  bad = d;
  bad.tracks.push_back({"single", "blue", 0.0, {ViewSample{}, ViewSample{}}});
  EXPECT_EQ(message(bad), "view: track 'single' colour 'blue', expected #rrggbb");
  bad = d;
  bad.tracks.push_back({"single", "", 0.0, {ViewSample{}}});
  EXPECT_EQ(message(bad), "view: track 'single' has 1 samples, expected 2");
  bad = d;
  ViewSample s;
  s.contacts.push_back(ViewContact{});
  s.contacts.back().body = 99;
  bad.tracks.push_back({"single", "", 0.0, {ViewSample{}, s}});
  EXPECT_NE(message(bad).find("body index 99 is not a body of robot 'proprio_humanoid'"),
            std::string::npos);

  IsolabilityMapData m;
  m.rate["r_elbo_link"] = 0.5;
  try {
    isolabilityMapHtml(robot, m);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no link named 'r_elbo_link'"), std::string::npos)
        << e.what();
  }
  m.rate.clear();
  m.rate["r_elbow_link"] = 1.5;
  EXPECT_THROW(isolabilityMapHtml(robot, m), std::invalid_argument);
}

TEST(View, NamesWhereItLookedForThreeJs) {
  try {
    findThreeJs("/nonexistent/three");
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("/nonexistent/three/three.min.js"), std::string::npos) << what;
    EXPECT_NE(what.find("libjs-three"), std::string::npos) << what;
  }
  // The CLI refuses before simulating or writing anything; --no-view runs without three.js.
  const std::string dir = test::makeTempDir("proprio-view-cli");
  test::writeFile(dir + "/s.yaml", "robot:\n  urdf: " + test::ownModelUrdf() +
                                       "\nsimulation: {duration: 0.2, rate: 200}\n");
  EXPECT_EQ(shell("PROPRIO_THREE_DIR=/nonexistent " + std::string(PROPRIO_CLI) + " run " + dir +
                  "/s.yaml --out " + dir + "/bad --no-progress > " + dir + "/bad.log 2>&1"),
            1);
  EXPECT_NE(test::readFile(dir + "/bad.log").find("libjs-three"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir + "/bad"));
  EXPECT_EQ(shell("PROPRIO_THREE_DIR=/nonexistent " + std::string(PROPRIO_CLI) + " run " + dir +
                  "/s.yaml --out " + dir + "/noview --no-progress --no-view > " + dir +
                  "/noview.log 2>&1"),
            0)
      << test::readFile(dir + "/noview.log");
  EXPECT_TRUE(fs::exists(dir + "/noview/estimates.csv"));
  EXPECT_FALSE(fs::exists(dir + "/noview/view.html"));
  fs::remove_all(dir);
}

TEST(View, VertexClusteringKeepsTheShapeWithinTheBudget) {
  // A unit sphere of 81,920 triangles (an icosahedron subdivided 6 times).
  TriangleMesh m;
  const double g = (1 + std::sqrt(5.0)) / 2;
  for (const auto& v : std::vector<Eigen::Vector3d>{{-1, g, 0},
                                                    {1, g, 0},
                                                    {-1, -g, 0},
                                                    {1, -g, 0},
                                                    {0, -1, g},
                                                    {0, 1, g},
                                                    {0, -1, -g},
                                                    {0, 1, -g},
                                                    {g, 0, -1},
                                                    {g, 0, 1},
                                                    {-g, 0, -1},
                                                    {-g, 0, 1}})
    m.vertices.push_back(v.normalized());
  m.triangles = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                 {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                 {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                 {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (int level = 0; level < 6; ++level) {
    std::map<std::pair<int, int>, int> mid;
    auto middle = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.vertices.push_back((m.vertices[a] + m.vertices[b]).normalized());
      return mid[key] = static_cast<int>(m.vertices.size()) - 1;
    };
    std::vector<Eigen::Vector3i> next;
    for (const auto& t : m.triangles) {
      const int a = middle(t[0], t[1]), b = middle(t[1], t[2]), c = middle(t[2], t[0]);
      next.insert(next.end(), {{t[0], a, c}, {t[1], b, a}, {t[2], c, b}, {a, b, c}});
    }
    m.triangles = next;
  }
  ASSERT_EQ(m.numTriangles(), 81920);
  const TriangleMesh d = decimateMesh(m, 5000);
  EXPECT_LE(d.numTriangles(), 5000);
  EXPECT_GT(d.numTriangles(), 1000);  // not collapsed to a few faces
  double area = 0.0;
  for (const auto& t : d.triangles) {
    for (int i = 0; i < 3; ++i) ASSERT_LT(t[i], static_cast<int>(d.vertices.size()));
    area += 0.5 *
            (d.vertices[t[1]] - d.vertices[t[0]]).cross(d.vertices[t[2]] - d.vertices[t[0]]).norm();
  }
  for (const auto& v : d.vertices) EXPECT_NEAR(v.norm(), 1.0, 0.03);
  EXPECT_NEAR(area, 4 * M_PI, 0.1 * 4 * M_PI);
  // Deterministic, and a mesh within the budget is left as it is.
  const TriangleMesh again = decimateMesh(m, 5000);
  ASSERT_EQ(again.vertices.size(), d.vertices.size());
  for (size_t i = 0; i < d.vertices.size(); ++i) EXPECT_EQ(again.vertices[i], d.vertices[i]);
  EXPECT_EQ(decimateMesh(d, 5000).numTriangles(), d.numTriangles());
}

}  // namespace
}  // namespace proprio
