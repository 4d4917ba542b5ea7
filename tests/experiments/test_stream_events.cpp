// Stream events in `proprio run` and `proprio replay` (issue 11): a recorded log with a NaN, a
// gap, a repeated sample and a cut last line replays, counts each in metrics.json and the summary,
// and `--strict` makes the first one an error naming the line and the column; a force/torque
// sensor at its range (the scenario's ft_force_range) is counted as saturated in a run.

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "support/test_support.h"

namespace proprio {
namespace {

int cli(const std::string& args, const std::string& log) {
  const std::string cmd = std::string(PROPRIO_CLI) + " " + args + " > " + log + " 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

std::string scenario(const std::string& sensors) {
  return "robot:\n  urdf: " + test::ownModelUrdf() +
         "\n  posture: {r_shoulder_pitch: -0.5, r_elbow: -0.5, r_shoulder_roll: -0.2}\n"
         "simulation: {duration: 1.5, rate: 200, seed: 3}\n"
         "sensors:\n  noise: " +
         sensors +
         "\n"
         "contacts:\n"
         "  - {link: r_elbow_link, point: [0.0328, 0, -0.08], force: [-30, 0, 0], frame: link,\n"
         "     start: 0.5, end: 1.4, ramp: 0.2}\n"
         "observer: {selection: push, joint_threshold: 0.8, isolation: robust}\n";
}

std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

// The index of a column in the header line.
int column(const std::string& header, const std::string& name) {
  int k = 0;
  std::istringstream in(header);
  for (std::string c; std::getline(in, c, ','); ++k)
    if (c == name) return k;
  return -1;
}

std::string replaceField(const std::string& row, int field, const std::string& value) {
  std::vector<std::string> f;
  std::istringstream in(row);
  for (std::string c; std::getline(in, c, ',');) f.push_back(c);
  f[field] = value;
  std::string out;
  for (size_t i = 0; i < f.size(); ++i) out += (i ? "," : "") + f[i];
  return out;
}

nlohmann::json metrics(const std::string& dir) {
  std::ifstream in(dir + "/metrics.json");
  return nlohmann::json::parse(in);
}

TEST(StreamEvents, ReplayCountsThemAndStrictNamesTheFirst) {
  const std::string dir = test::makeTempDir("proprio-stream-events");
  test::writeFile(dir + "/s.yaml", scenario("realistic"));
  ASSERT_EQ(cli("run " + dir + "/s.yaml --out " + dir + "/run --no-plots --no-progress",
                dir + "/run.log"),
            0)
      << test::readFile(dir + "/run.log");
  // A clean simulated run has no stream events.
  EXPECT_EQ(metrics(dir + "/run")["stream_events"]["gap"], 0);
  EXPECT_NE(test::readFile(dir + "/run.log").find("stream events: none"), std::string::npos);

  std::vector<std::string> log = lines(test::readFile(dir + "/run/sensors.csv"));
  const int header = 4;  // 0-based: 4 comment lines (2 force sensors), then the header
  ASSERT_EQ(log[header].substr(0, 2), "t,");
  const int tau = column(log[header], "tau_r_elbow");
  ASSERT_GT(tau, 0);
  // Line numbers are 1-based: data line L is log[L - 1].
  log[150 - 1] = replaceField(log[150 - 1], tau, "nan");  // a NaN on line 150
  log.insert(log.begin() + 200, log[200 - 1]);            // line 201 repeats line 200
  log.erase(log.begin() + 250, log.begin() + 253);        // 3 samples lost after line 250
  std::string text;
  for (const auto& l : log) text += l + "\n";
  text.resize(text.size() - 1 - log.back().size() / 2);  // the logger stopped mid-line
  test::writeFile(dir + "/broken.csv", text);
  const std::string replay = "replay " + dir + "/broken.csv --robot " + test::ownModelUrdf() +
                             " --scenario " + dir + "/s.yaml --no-plots --no-progress --out ";

  ASSERT_EQ(cli(replay + dir + "/replay", dir + "/replay.log"), 0)
      << test::readFile(dir + "/replay.log");
  const nlohmann::json ev = metrics(dir + "/replay")["stream_events"];
  std::cout << ev.dump() << "\n";
  EXPECT_EQ(ev["invalid_value"], 1);
  EXPECT_EQ(ev["repeated_time"], 1);
  EXPECT_EQ(ev["gap"], 1);
  EXPECT_EQ(ev["backward_time"], 0);
  EXPECT_EQ(ev["truncated_lines"], 1);
  EXPECT_EQ(ev["restarts"], 0);  // 3 samples are bridged
  const std::string first = ev["first"];
  EXPECT_NE(first.find("broken.csv:150: column 'tau_r_elbow': not a finite number"),
            std::string::npos)
      << first;
  const std::string out = test::readFile(dir + "/replay.log");
  EXPECT_NE(out.find("stream events: 1 invalid value, 1 repeated time, 0 backward time, 1 gap"),
            std::string::npos)
      << out;
  EXPECT_NE(out.find("last line cut short"), std::string::npos) << out;
  // Every complete sample was replayed: the original's samples, minus 3 lost and the cut one,
  // plus the repeated one (dropped by the observer but counted as a sample of the log).
  const int original = metrics(dir + "/run")["samples"];
  EXPECT_EQ(metrics(dir + "/replay")["samples"].get<int>(), original - 3 - 1 + 1);

  // --strict: the first event is an error naming the line and the column.
  EXPECT_EQ(cli(replay + dir + "/strict --strict", dir + "/strict.log"), 1);
  const std::string strict = test::readFile(dir + "/strict.log");
  EXPECT_NE(strict.find("proprio replay: error: " + dir +
                        "/broken.csv:150: column 'tau_r_elbow': not a finite number"),
            std::string::npos)
      << strict;
  // Only the cut line left: --strict names its line and column.
  std::vector<std::string> cut = lines(test::readFile(dir + "/run/sensors.csv"));
  std::string cut_text;
  for (const auto& l : cut) cut_text += l + "\n";
  cut_text.resize(cut_text.size() - 1 - cut.back().size() / 2);
  test::writeFile(dir + "/cut.csv", cut_text);
  EXPECT_EQ(cli("replay " + dir + "/cut.csv --robot " + test::ownModelUrdf() +
                    " --no-plots --no-progress --strict --out " + dir + "/cut",
                dir + "/cut.log"),
            1);
  const std::string cut_log = test::readFile(dir + "/cut.log");
  EXPECT_NE(cut_log.find("cut.csv:" + std::to_string(cut.size()) + ":"), std::string::npos)
      << cut_log;
  EXPECT_NE(cut_log.find("last line cut short"), std::string::npos) << cut_log;
  std::filesystem::remove_all(dir);
}

TEST(StreamEvents, RunCountsSaturatedForceSensors) {
  const std::string dir = test::makeTempDir("proprio-stream-saturated");
  // The feet carry about 196 N each: a 150 N range saturates fz on every sample.
  test::writeFile(dir + "/s.yaml", scenario("{preset: none, ft_force_range: 150}"));
  ASSERT_EQ(cli("run " + dir + "/s.yaml --out " + dir + "/run --no-plots --no-progress",
                dir + "/run.log"),
            0)
      << test::readFile(dir + "/run.log");
  const nlohmann::json m = metrics(dir + "/run");
  EXPECT_EQ(m["stream_events"]["saturated"], m["samples"]);
  EXPECT_NE(m["stream_events"]["first"].get<std::string>().find(
                "sensors.csv:6: column 'r_foot_ft_sensor_fz': reading at its range"),
            std::string::npos)
      << m["stream_events"]["first"];
  // The log holds the clipped reading.
  const std::vector<std::string> log = lines(test::readFile(dir + "/run/sensors.csv"));
  const int fz = column(log[4], "r_foot_ft_sensor_fz");
  std::istringstream row(log[5]);
  std::string v;
  for (int k = 0; k <= fz; ++k) std::getline(row, v, ',');
  EXPECT_EQ(std::stod(v), 150.0);
  EXPECT_EQ(cli("run " + dir + "/s.yaml --out " + dir + "/strict --no-plots --no-progress --strict",
                dir + "/strict.log"),
            1);
  EXPECT_NE(test::readFile(dir + "/strict.log")
                .find("sensors.csv:6: column 'r_foot_ft_sensor_fz': reading at its range"),
            std::string::npos)
      << test::readFile(dir + "/strict.log");
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace proprio
