#pragma once
// Internal to the experiments library: the scenario parser's checks and sections, for other YAML
// files that share its keys and its style of refusal (sweeps). Every refusal names sink->file,
// the line and the key path, exactly as a scenario's would.

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "proprio/experiments/scenario.h"

namespace proprio::detail {

class ScenarioYaml {
 public:
  /// `sink` receives the lines of the keys read (Scenario::where) and the robot and sensors
  /// sections; relative paths resolve against base_dir.
  ScenarioYaml(Scenario* sink, const std::string& base_dir);
  ~ScenarioYaml();

  [[noreturn]] void fail(const std::string& path, const std::string& msg) const;
  void checkKeys(const YAML::Node& map, const std::string& path,
                 const std::vector<std::string>& known);
  void recordKeys(const YAML::Node& map, const std::string& path);
  void requireKey(const YAML::Node& map, const std::string& path, const std::string& key);
  double number(const YAML::Node& n, const std::string& path, const std::string& unit);
  double positive(const YAML::Node& n, const std::string& path, const std::string& unit);
  double nonNegative(const YAML::Node& n, const std::string& path, const std::string& unit);
  std::uint64_t unsignedInteger(const YAML::Node& n, const std::string& path);
  bool boolean(const YAML::Node& n, const std::string& path);
  std::string text(const YAML::Node& n, const std::string& path);
  std::string choice(const YAML::Node& n, const std::string& path,
                     const std::vector<std::string>& choices);
  /// The `robot:` and `sensors:` sections into sink->robot and sink->sensors.
  void parseRobot(const YAML::Node& n);
  void parseSensors(const YAML::Node& n);
  /// An `observer:` section at `path`.
  ScenarioObserver parseObserver(const YAML::Node& n, const std::string& path);

  /// "did you mean 'x'?" or a few of the candidates.
  static std::string hint(const std::string& name, const std::vector<std::string>& candidates,
                          const std::string& what);
  static std::string describe(const YAML::Node& n);
  static int lineOf(const YAML::Node& n);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace proprio::detail
