#include "proprio/experiments/scenario.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

#include "proprio/core/mesh_query.h"
#include "proprio/solvers/registry.h"
#include "scenario_yaml.h"

namespace proprio {

namespace fs = std::filesystem;

namespace {

std::string num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

std::string vec(const Eigen::Vector3d& v) {
  std::ostringstream os;
  os << std::setprecision(4) << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]";
  return os.str();
}

size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

/// "did you mean 'x'?" when a candidate is close, else a few of the candidates.
std::string hint(const std::string& name, const std::vector<std::string>& candidates,
                 const std::string& what) {
  if (candidates.empty()) return "it has no " + what;
  const std::string* best = &candidates.front();
  size_t best_d = editDistance(name, *best);
  for (const auto& c : candidates) {
    const size_t d = editDistance(name, c);
    if (d < best_d) best = &c, best_d = d;
  }
  if (best_d <= std::max<size_t>(2, name.size() / 3)) return "did you mean '" + *best + "'?";
  const std::string* containing = nullptr;
  for (const auto& c : candidates)
    if (c.find(name) != std::string::npos && (!containing || c.size() < containing->size()))
      containing = &c;
  if (containing) return "did you mean '" + *containing + "'?";
  std::string list;
  for (size_t i = 0; i < candidates.size() && i < 8; ++i) list += (i ? ", " : "") + candidates[i];
  if (candidates.size() > 8) list += ", ...";
  return what + " are: " + list;
}

std::string describe(const YAML::Node& n) {
  if (!n.IsDefined() || n.IsNull()) return "nothing";
  if (n.IsSequence()) return "a list of " + std::to_string(n.size()) + " items";
  if (n.IsMap()) return "a mapping";
  return "'" + n.Scalar() + "'";
}

int lineOf(const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return m.line >= 0 ? m.line + 1 : 0;
}

/// Reads one YAML document into a Scenario, naming file, line and key path in every refusal.
class Parser {
 public:
  Parser(Scenario* sc, std::string base_dir) : sc_(sc), base_dir_(std::move(base_dir)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& msg) const {
    throw ScenarioError(sc_->where(path) + ": " + msg);
  }

  /// Refuses a non-mapping and unknown or repeated keys; records the line of every key.
  void checkKeys(const YAML::Node& map, const std::string& path,
                 const std::vector<std::string>& known) {
    if (!map.IsMap()) fail(path, "expected a mapping, got " + describe(map));
    std::set<std::string> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
      if (!it->first.IsScalar()) fail(path, "expected text keys, got " + describe(it->first));
      const std::string key = it->first.Scalar();
      const std::string sub = join(path, key);
      sc_->lines[sub] = lineOf(it->first);
      if (!seen.insert(key).second) fail(sub, "key given twice");
      if (std::find(known.begin(), known.end(), key) == known.end()) {
        std::string list;
        for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
        fail(sub, "unknown key (hint: " + hint(key, known, "known keys") + "; " + path +
                      (path.empty() ? "" : " ") + "takes " + list + ")");
      }
    }
  }

  /// Records the lines of the keys of a free-form mapping (names checked later).
  void recordKeys(const YAML::Node& map, const std::string& path) {
    if (!map.IsMap()) fail(path, "expected a mapping, got " + describe(map));
    std::set<std::string> seen;
    for (auto it = map.begin(); it != map.end(); ++it) {
      if (!it->first.IsScalar()) fail(path, "expected text keys, got " + describe(it->first));
      const std::string sub = join(path, it->first.Scalar());
      sc_->lines[sub] = lineOf(it->first);
      if (!seen.insert(it->first.Scalar()).second) fail(sub, "key given twice");
    }
  }

  static std::string join(const std::string& path, const std::string& key) {
    return path.empty() ? key : path + "." + key;
  }

  void requireKey(const YAML::Node& map, const std::string& path, const std::string& key) {
    if (!map[key]) fail(path, "missing required key '" + key + "'");
  }

  double number(const YAML::Node& n, const std::string& path, const std::string& unit) {
    if (!n.IsScalar()) fail(path, "expected a number" + unit + ", got " + describe(n));
    double v = 0.0;
    try {
      v = n.as<double>();
    } catch (const YAML::Exception&) {
      fail(path, "expected a number" + unit + ", got " + describe(n));
    }
    if (!std::isfinite(v)) fail(path, "expected a finite number" + unit + ", got " + describe(n));
    return v;
  }

  double positive(const YAML::Node& n, const std::string& path, const std::string& unit) {
    const double v = number(n, path, unit);
    if (!(v > 0.0)) fail(path, "expected a positive number" + unit + ", got " + describe(n));
    return v;
  }

  double nonNegative(const YAML::Node& n, const std::string& path, const std::string& unit) {
    const double v = number(n, path, unit);
    if (v < 0.0) fail(path, "expected a number >= 0" + unit + ", got " + describe(n));
    return v;
  }

  std::uint64_t unsignedInteger(const YAML::Node& n, const std::string& path) {
    const std::string what = "expected a non-negative integer, got " + describe(n);
    if (!n.IsScalar()) fail(path, what);
    const std::string s = n.Scalar();
    if (s.empty() || s.size() > 19 ||
        !std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; }))
      fail(path, what);
    return std::stoull(s);
  }

  bool boolean(const YAML::Node& n, const std::string& path) {
    if (n.IsScalar()) {
      const std::string& v = n.Scalar();
      if (v == "true") return true;
      if (v == "false") return false;
    }
    fail(path, "expected true or false, got " + describe(n));
  }

  std::string text(const YAML::Node& n, const std::string& path) {
    if (!n.IsScalar() || n.Scalar().empty()) fail(path, "expected a name, got " + describe(n));
    return n.Scalar();
  }

  std::string choice(const YAML::Node& n, const std::string& path,
                     const std::vector<std::string>& choices) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    if (!n.IsScalar()) fail(path, "expected one of " + list + ", got " + describe(n));
    const std::string v = n.Scalar();
    if (std::find(choices.begin(), choices.end(), v) == choices.end())
      fail(path, "expected one of " + list + ", got '" + v +
                     "' (hint: " + hint(v, choices, "choices") + ")");
    return v;
  }

  Eigen::Vector3d vec3(const YAML::Node& n, const std::string& path, const std::string& unit) {
    if (!n.IsSequence() || n.size() != 3)
      fail(path, "expected a list of 3 numbers [x, y, z]" + unit + ", got " + describe(n));
    Eigen::Vector3d v;
    for (int i = 0; i < 3; ++i) v[i] = number(n[i], path + "[" + std::to_string(i) + "]", unit);
    return v;
  }

  std::string resolvePath(const std::string& p) const {
    fs::path path(p);
    if (path.is_relative()) path = fs::path(base_dir_) / path;
    return path.lexically_normal().string();
  }

  void parse(const YAML::Node& root) {
    if (!root.IsDefined() || root.IsNull()) fail("", "the scenario is empty");
    checkKeys(root, "",
              {"description", "robot", "simulation", "sensors", "contacts", "observer",
               "observer_variants", "estimators", "multicontact"});
    if (root["description"] && !root["description"].IsScalar())
      fail("description", "expected text, got " + describe(root["description"]));
    requireKey(root, "", "robot");
    requireKey(root, "", "simulation");
    parseRobot(root["robot"]);
    parseSimulation(root["simulation"]);
    if (root["sensors"]) parseSensors(root["sensors"]);
    if (root["contacts"]) parseContacts(root["contacts"]);
    if (root["observer"]) sc_->observer = parseObserver(root["observer"], "observer", false);
    sc_->observer.midpoint = modelAtMidpoint(sc_->sensors.period_means, sc_->observer.midpoint);
    if (root["observer_variants"]) {
      parseVariants(root["observer_variants"]);
    } else {
      sc_->variants.push_back({"", sc_->observer});
    }
    if (root["estimators"]) parseEstimators(root["estimators"]);
    if (root["multicontact"]) parseMultiContact(root["multicontact"]);
  }

  void parseEstimators(const YAML::Node& n) {
    const std::string what = "expected a non-empty list of single, multi, got ";
    if (!n.IsSequence() || n.size() == 0) fail("estimators", what + describe(n));
    ScenarioEstimators e{false, false};
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = "estimators[" + std::to_string(i) + "]";
      sc_->lines[path] = lineOf(n[i]);
      const std::string v = choice(n[i], path, {"single", "multi"});
      bool& on = v == "single" ? e.single : e.multi;
      if (on) fail(path, "'" + v + "' listed twice");
      on = true;
    }
    sc_->estimators = e;
  }

  void parseMultiContact(const YAML::Node& n) {
    const std::string path = "multicontact";
    const std::vector<std::string> solvers = solvers::registeredSolvers();
    std::vector<std::string> known{
        "solver",         "max_contacts",     "friction_cone",  "mu",
        "direction",      "regularization",   "max_iterations", "tolerance",
        "time_budget_ms", "torque_gain_error"};
    known.insert(known.end(), solvers.begin(), solvers.end());
    checkKeys(n, path, known);
    ScenarioMultiContact& m = sc_->multicontact;
    if (n["solver"]) {
      const std::string name = text(n["solver"], path + ".solver");
      if (std::find(solvers.begin(), solvers.end(), name) == solvers.end()) {
        std::string list;
        for (const auto& s : solvers) list += (list.empty() ? "" : ", ") + s;
        fail(path + ".solver", "unknown solver '" + name + "' (registered solvers: " +
                                   (list.empty() ? "none" : list) + ")");
      }
      m.solver = name;
    }
    auto count = [&](const char* key, int lo, int hi) {
      const std::uint64_t v = unsignedInteger(n[key], path + "." + key);
      if (v < static_cast<std::uint64_t>(lo) || v > static_cast<std::uint64_t>(hi))
        fail(path + "." + key, "expected an integer in [" + std::to_string(lo) + ", " +
                                   std::to_string(hi) + "], got " + describe(n[key]));
      return static_cast<int>(v);
    };
    if (n["max_contacts"]) m.max_contacts = count("max_contacts", 1, mc::kMaxContacts);
    if (n["friction_cone"]) m.friction_cone = boolean(n["friction_cone"], path + ".friction_cone");
    if (n["mu"]) m.mu = positive(n["mu"], path + ".mu", " (friction coefficient)");
    if (n["direction"])
      m.direction = choice(n["direction"], path + ".direction", {"push", "pull", "either"});
    if (n["regularization"])
      m.regularization = nonNegative(n["regularization"], path + ".regularization", "");
    if (n["torque_gain_error"]) {
      m.torque_gain_error = nonNegative(n["torque_gain_error"], path + ".torque_gain_error",
                                        " (a fraction of the torque)");
      if (*m.torque_gain_error >= 1.0)
        fail(path + ".torque_gain_error",
             "expected a fraction in [0, 1), got " + describe(n["torque_gain_error"]));
    }
    if (n["max_iterations"]) m.max_iterations = count("max_iterations", 1, 100000);
    if (n["tolerance"]) m.tolerance = positive(n["tolerance"], path + ".tolerance", "");
    if (n["time_budget_ms"])
      m.time_budget_ms =
          nonNegative(n["time_budget_ms"], path + ".time_budget_ms", " (ms per sample, 0: none)");
    for (const auto& s : solvers) {
      const YAML::Node o = n[s];
      if (!o) continue;
      const std::string sub = path + "." + s;
      recordKeys(o, sub);
      std::map<std::string, std::string>& options = m.solver_options[s];
      for (auto it = o.begin(); it != o.end(); ++it) {
        const std::string key = sub + "." + it->first.Scalar();
        if (!it->second.IsScalar())
          fail(key, "expected a value (number, name or true/false), got " + describe(it->second));
        options[it->first.Scalar()] = it->second.Scalar();
      }
    }
  }

  void parseRobot(const YAML::Node& n) {
    checkKeys(n, "robot", {"urdf", "packages", "posture", "force_sensors", "imu_link"});
    requireKey(n, "robot", "urdf");
    ScenarioRobot& r = sc_->robot;
    r.urdf = resolvePath(text(n["urdf"], "robot.urdf"));
    if (const YAML::Node p = n["packages"]) {
      recordKeys(p, "robot.packages");
      for (auto it = p.begin(); it != p.end(); ++it)
        r.packages[it->first.Scalar()] =
            resolvePath(text(it->second, "robot.packages." + it->first.Scalar()));
    }
    if (const YAML::Node p = n["posture"]) {
      recordKeys(p, "robot.posture");
      for (auto it = p.begin(); it != p.end(); ++it)
        r.posture[it->first.Scalar()] =
            number(it->second, "robot.posture." + it->first.Scalar(), " (rad)");
    }
    if (const YAML::Node s = n["force_sensors"]) {
      if (!s.IsSequence() || s.size() == 0)
        fail("robot.force_sensors", "expected a list of {name, link}, got " + describe(s));
      std::set<std::string> names;
      for (size_t i = 0; i < s.size(); ++i) {
        const std::string path = "robot.force_sensors[" + std::to_string(i) + "]";
        sc_->lines[path] = lineOf(s[i]);
        checkKeys(s[i], path, {"name", "link"});
        requireKey(s[i], path, "name");
        requireKey(s[i], path, "link");
        ScenarioForceSensor f{text(s[i]["name"], path + ".name"),
                              text(s[i]["link"], path + ".link")};
        if (!names.insert(f.name).second)
          fail(path + ".name", "sensor '" + f.name + "' is listed twice");
        r.force_sensors.push_back(f);
      }
    }
    if (n["imu_link"]) r.imu_link = text(n["imu_link"], "robot.imu_link");
  }

  void parseSimulation(const YAML::Node& n) {
    checkKeys(n, "simulation",
              {"duration", "rate", "seed", "feet", "joint_friction", "model_error", "stabilizer",
               "soles"});
    requireKey(n, "simulation", "duration");
    ScenarioSimulation& s = sc_->simulation;
    s.duration = positive(n["duration"], "simulation.duration", " (s)");
    if (n["rate"]) s.rate = positive(n["rate"], "simulation.rate", " (Hz)");
    if (n["seed"]) s.seed = unsignedInteger(n["seed"], "simulation.seed");
    if (n["feet"])
      s.feet = choice(n["feet"], "simulation.feet", {"compliant", "welded"}) == "welded"
                   ? ScenarioSimulation::Feet::kWelded
                   : ScenarioSimulation::Feet::kCompliant;
    if (const YAML::Node f = n["joint_friction"]) {
      recordKeys(f, "simulation.joint_friction");
      for (auto it = f.begin(); it != f.end(); ++it) {
        const std::string path = "simulation.joint_friction." + it->first.Scalar();
        checkKeys(it->second, path, {"coulomb", "viscous", "static", "stiffness"});
        JointFriction fr;
        if (it->second["coulomb"])
          fr.coulomb = nonNegative(it->second["coulomb"], path + ".coulomb", " (N m)");
        if (it->second["viscous"])
          fr.viscous = nonNegative(it->second["viscous"], path + ".viscous", " (N m s/rad)");
        if (it->second["static"])
          fr.static_friction = nonNegative(it->second["static"], path + ".static", " (N m)");
        if (it->second["stiffness"])
          fr.stiffness = nonNegative(it->second["stiffness"], path + ".stiffness", " (N m/rad)");
        if (fr.static_friction > 0.0 && fr.static_friction < fr.coulomb)
          fail(path + ".static", "static friction (" + num(fr.static_friction) +
                                     " N m) must be at least the coulomb friction (" +
                                     num(fr.coulomb) + " N m)");
        s.joint_friction[it->first.Scalar()] = fr;
      }
    }
    if (n["stabilizer"]) s.stabilizer = boolean(n["stabilizer"], "simulation.stabilizer");
    if (n["soles"])
      s.soles = choice(n["soles"], "simulation.soles", {"sink", "rubber"}) == "rubber"
                    ? ScenarioSimulation::Soles::kRubber
                    : ScenarioSimulation::Soles::kSink;
    if (n["model_error"]) {
      s.model_error = nonNegative(n["model_error"], "simulation.model_error", " (percent)");
      if (s.model_error >= 100.0)
        fail("simulation.model_error",
             "expected a percentage below 100, got " + describe(n["model_error"]));
    }
  }

  void parseSensors(const YAML::Node& n) {
    checkKeys(n, "sensors", {"noise", "period_means"});
    if (n["period_means"])
      sc_->sensors.period_means = boolean(n["period_means"], "sensors.period_means");
    const YAML::Node noise = n["noise"];
    if (!noise) return;
    const std::vector<std::string> presets{"none", "realistic"};
    auto preset = [](const std::string& v) {
      return v == "realistic" ? ScenarioSensors::Noise::kRealistic : ScenarioSensors::Noise::kNone;
    };
    if (noise.IsScalar()) {
      sc_->sensors.noise = preset(choice(noise, "sensors.noise", presets));
      return;
    }
    std::vector<std::string> known{"preset"};
    for (const auto& c : noiseChannels()) known.push_back(c);
    checkKeys(noise, "sensors.noise", known);
    if (noise["preset"])
      sc_->sensors.noise = preset(choice(noise["preset"], "sensors.noise.preset", presets));
    for (const auto& c : noiseChannels())
      if (noise[c])
        sc_->sensors.noise_overrides[c] =
            nonNegative(noise[c], "sensors.noise." + c, " (standard deviation)");
  }

  void parseContacts(const YAML::Node& n) {
    if (!n.IsSequence()) fail("contacts", "expected a list of contacts, got " + describe(n));
    const double duration = sc_->simulation.duration;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = "contacts[" + std::to_string(i) + "]";
      const YAML::Node c = n[i];
      sc_->lines[path] = lineOf(c);
      checkKeys(c, path,
                {"name", "link", "point", "force", "frame", "start", "end", "ramp", "turn_to"});
      for (const char* key : {"link", "point", "force", "start", "end"}) requireKey(c, path, key);
      ScenarioContact k;
      k.link = text(c["link"], path + ".link");
      k.name = c["name"] ? text(c["name"], path + ".name") : k.link;
      k.p_L = vec3(c["point"], path + ".point", " (m, in the link frame)");
      k.f = vec3(c["force"], path + ".force", " (N)");
      if (c["frame"])
        k.in_link_frame = choice(c["frame"], path + ".frame", {"world", "link"}) == "link";
      k.start = nonNegative(c["start"], path + ".start", " (s)");
      k.end = number(c["end"], path + ".end", " (s)");
      if (!(k.end > k.start))
        fail(path + ".end",
             "expected an end after start (" + num(k.start) + " s), got " + describe(c["end"]));
      if (k.end > duration)
        fail(path + ".end", "the contact ends at " + num(k.end) +
                                " s, after simulation.duration (" + num(duration) + " s)");
      if (c["ramp"]) {
        k.ramp = nonNegative(c["ramp"], path + ".ramp", " (s)");
        if (2.0 * k.ramp > k.end - k.start)
          fail(path + ".ramp", "a ramp of " + num(k.ramp) + " s up and down does not fit in [" +
                                   num(k.start) + ", " + num(k.end) + "] s");
      }
      if (c["turn_to"]) k.turn_to = vec3(c["turn_to"], path + ".turn_to", " (N)");
      sc_->contacts.push_back(k);
    }
  }

  ScenarioObserver parseObserver(const YAML::Node& n, const std::string& path, bool variant) {
    std::vector<std::string> known{"threshold",
                                   "residual",
                                   "isolation",
                                   "rows",
                                   "surface",
                                   "selection",
                                   "release_ratio",
                                   "debounce",
                                   "filter_cutoff",
                                   "filter_damping",
                                   "delay_matching",
                                   "momentum_gain",
                                   "midpoint",
                                   "joint_threshold",
                                   "joint_thresholds",
                                   "joint_friction",
                                   "friction_margin",
                                   "joint_stiffness",
                                   "stiffness_deflection",
                                   "tare"};
    if (variant) known.insert(known.begin(), "name");
    checkKeys(n, path, known);
    ScenarioObserver o;
    if (const YAML::Node t = n["threshold"]) {
      const std::string key = path + ".threshold";
      if (t.IsScalar() && !t.Scalar().empty() && t.Scalar().back() == '%') {
        YAML::Node pct(t.Scalar().substr(0, t.Scalar().size() - 1));
        double v = 0.0;
        try {
          v = pct.as<double>();
        } catch (const YAML::Exception&) {
          fail(key, "expected a force (N) or a percentage of the robot's weight ('1.5%'), got " +
                        describe(t));
        }
        if (!(v > 0.0) || !std::isfinite(v))
          fail(key, "expected a positive percentage, got " + describe(t));
        o.threshold_ratio = v / 100.0;
      } else {
        o.threshold_abs = positive(t, key, " (N, or a percentage of the weight such as '1.5%')");
      }
    }
    auto opt = [&](const char* key, std::optional<std::string>* out,
                   const std::vector<std::string>& choices) {
      if (n[key]) *out = choice(n[key], path + "." + key, choices);
    };
    opt("residual", &o.residual, {"acceleration", "momentum"});
    opt("isolation", &o.isolation, {"paper", "robust"});
    opt("rows", &o.rows, {"chain", "all"});
    opt("surface", &o.surface, {"mesh", "hull", "subtree"});
    opt("selection", &o.selection, {"push", "pull", "nearest"});
    if (n["release_ratio"]) {
      o.release_ratio = positive(n["release_ratio"], path + ".release_ratio", "");
      if (*o.release_ratio > 1.0)
        fail(path + ".release_ratio",
             "expected a ratio in (0, 1], got " + describe(n["release_ratio"]));
    }
    if (n["debounce"]) {
      const std::uint64_t d = unsignedInteger(n["debounce"], path + ".debounce");
      if (d > 1000000) fail(path + ".debounce", "expected at most 1000000 samples");
      o.debounce = static_cast<int>(d);
    }
    if (n["filter_cutoff"])
      o.filter_cutoff = positive(n["filter_cutoff"], path + ".filter_cutoff", " (Hz)");
    if (n["filter_damping"])
      o.filter_damping = positive(n["filter_damping"], path + ".filter_damping", "");
    if (n["delay_matching"])
      o.delay_matching = boolean(n["delay_matching"], path + ".delay_matching");
    if (n["midpoint"]) o.midpoint = boolean(n["midpoint"], path + ".midpoint");
    if (n["friction_margin"])
      o.friction_margin = positive(n["friction_margin"], path + ".friction_margin", "");
    for (const char* key : {"joint_thresholds", "joint_friction", "joint_stiffness"}) {
      const YAML::Node m = n[key];
      if (!m) continue;
      const std::string sub = path + "." + key;
      recordKeys(m, sub);
      const bool stiffness = std::string(key) == "joint_stiffness";
      std::map<std::string, double> values;
      for (auto it = m.begin(); it != m.end(); ++it)
        values[it->first.Scalar()] = nonNegative(it->second, sub + "." + it->first.Scalar(),
                                                 stiffness ? " (N m/rad)" : " (N m)");
      (stiffness                                ? o.joint_stiffness
       : std::string(key) == "joint_thresholds" ? o.joint_thresholds
                                                : o.joint_friction) = values;
    }
    if (n["stiffness_deflection"])
      o.stiffness_deflection =
          nonNegative(n["stiffness_deflection"], path + ".stiffness_deflection", " (rad)");
    if (n["momentum_gain"])
      o.momentum_gain = positive(n["momentum_gain"], path + ".momentum_gain", " (1/s)");
    if (n["tare"]) o.tare = nonNegative(n["tare"], path + ".tare", " (s)");
    if (n["joint_threshold"])
      o.joint_threshold = positive(n["joint_threshold"], path + ".joint_threshold", " (N m)");
    return o;
  }

  void parseVariants(const YAML::Node& n) {
    if (!n.IsSequence() || n.size() == 0)
      fail("observer_variants", "expected a list of {name, observer keys...}, got " + describe(n));
    std::set<std::string> names;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = "observer_variants[" + std::to_string(i) + "]";
      sc_->lines[path] = lineOf(n[i]);
      const ScenarioObserver over = parseObserver(n[i], path, true);
      requireKey(n[i], path, "name");
      const std::string name = text(n[i]["name"], path + ".name");
      if (!std::all_of(name.begin(), name.end(), [](char c) {
            return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
          }))
        fail(path + ".name",
             "expected letters, digits, '_' or '-' (it names output files), got '" + name + "'");
      if (!names.insert(name).second) fail(path + ".name", "variant '" + name + "' given twice");
      sc_->variants.push_back({name, sc_->observer.mergedWith(over)});
    }
  }

 private:
  Scenario* sc_;
  std::string base_dir_;
};

std::vector<std::string> frameNames(const RobotModel& robot) {
  std::vector<std::string> names;
  for (const auto& f : robot.frames) names.push_back(f.name);
  return names;
}

std::vector<std::string> jointNames(const RobotModel& robot) {
  std::vector<std::string> names;
  for (const auto& j : robot.joints) names.push_back(j.name);
  return names;
}

}  // namespace

ScenarioObserver ScenarioObserver::mergedWith(const ScenarioObserver& over) const {
  ScenarioObserver o = *this;
  auto take = [](auto& dst, const auto& src) {
    if (src) dst = src;
  };
  if (over.threshold_abs || over.threshold_ratio) {
    o.threshold_abs = over.threshold_abs;
    o.threshold_ratio = over.threshold_ratio;
  }
  take(o.residual, over.residual);
  take(o.midpoint, over.midpoint);
  take(o.isolation, over.isolation);
  take(o.rows, over.rows);
  take(o.surface, over.surface);
  take(o.selection, over.selection);
  take(o.release_ratio, over.release_ratio);
  take(o.debounce, over.debounce);
  take(o.filter_cutoff, over.filter_cutoff);
  take(o.filter_damping, over.filter_damping);
  take(o.delay_matching, over.delay_matching);
  take(o.momentum_gain, over.momentum_gain);
  take(o.tare, over.tare);
  take(o.joint_threshold, over.joint_threshold);
  take(o.joint_thresholds, over.joint_thresholds);
  take(o.joint_friction, over.joint_friction);
  take(o.joint_stiffness, over.joint_stiffness);
  take(o.stiffness_deflection, over.stiffness_deflection);
  take(o.friction_margin, over.friction_margin);
  return o;
}

std::string Scenario::where(const std::string& key) const {
  std::string k = key;
  int line = 0;
  while (true) {
    auto it = lines.find(k);
    if (it != lines.end() && it->second > 0) {
      line = it->second;
      break;
    }
    const size_t cut = k.find_last_of(".[");
    if (cut == std::string::npos || cut == 0) break;
    k = k.substr(0, cut);
  }
  // A key without a line of its own (or the whole document: a missing top-level key, an empty
  // or non-mapping document) points at the document's first line.
  std::string out = file + ":" + std::to_string(line > 0 ? line : 1);
  if (!key.empty()) out += ": " + key;
  return out;
}

const std::vector<std::string>& noiseChannels() {
  static const std::vector<std::string> channels{
      "encoder_resolution", "encoder_noise", "velocity_noise", "torque_noise", "torque_bias",
      "ft_force_noise", "ft_torque_noise", "gyro_noise", "accel_noise", "orientation_noise",
      // The sensor models of docs/sensors.md (NoiseFigures).
      "velocity_cutoff", "torque_gain_error", "ft_force_offset", "ft_torque_offset",
      "ft_force_drift", "ft_torque_drift", "gyro_bias", "gyro_bias_walk", "accel_bias",
      "accel_bias_walk", "ft_force_range", "ft_torque_range"};
  return channels;
}

Scenario parseScenarioString(const std::string& yaml, const std::string& file,
                             const std::string& base_dir) {
  Scenario sc;
  sc.file = file;
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    throw ScenarioError(file + ":" + std::to_string(e.mark.line + 1) +
                        ": malformed YAML: " + e.msg);
  }
  Parser parser(&sc, base_dir);
  parser.parse(root);
  return sc;
}

Scenario parseScenarioFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot read the scenario file");
  std::stringstream ss;
  ss << in.rdbuf();
  const fs::path dir = fs::absolute(fs::path(path)).parent_path();
  return parseScenarioString(ss.str(), path, dir.string());
}

namespace {

// Each contact's point must be where something can touch the robot: on its link's surface (within
// kSurfaceTolerance of the link's mesh) and, at the scenario's posture, not inside another link's
// cover. Skipped for a robot without any mesh (nothing to check against; point errors are then not
// measured either).
void checkContactPoints(const Scenario& sc, const RobotModel& robot) {
  if (sc.contacts.empty()) return;
  bool any_mesh = false;
  for (const Body& b : robot.bodies) any_mesh = any_mesh || !b.mesh_B.empty();
  if (!any_mesh) return;
  Eigen::VectorXd q = Eigen::VectorXd::Zero(robot.dof());
  for (const auto& [name, value] : sc.robot.posture)
    q[robot.joints[robot.jointIndex(name)].coordinate] = value;
  const std::vector<Eigen::Isometry3d> X_RB = robot.bodyPosesInRoot(q);
  std::vector<LineCrossing> scratch;
  for (size_t i = 0; i < sc.contacts.size(); ++i) {
    const ScenarioContact& c = sc.contacts[i];
    const std::string key = "contacts[" + std::to_string(i) + "].point";
    const Frame& f = robot.frame(c.link);
    const Body& body = robot.bodies[f.body];
    const std::string which =
        "link '" + c.link + "'" + (body.name == c.link ? "" : " (body '" + body.name + "')");
    if (body.mesh_B.empty())
      throw ScenarioError(sc.where(key) + ": " + which +
                          " has no mesh: nothing can touch it (hint: put the contact on a link "
                          "with a surface; `proprio inspect` lists each link's triangles)");
    const Eigen::Vector3d p_B = f.X_BF * c.p_L;
    const PointNearest near = nearestPointOnMesh(body.mesh_B, p_B);
    // Not valid: no finite distance (a point so far off that the arithmetic overflows).
    if (!near.valid)
      throw ScenarioError(sc.where(key) + ": " + vec(c.p_L) + " is far from the surface of " +
                          which + " (hint: a point on the link's mesh, in the link frame, m)");
    if (near.distance > kSurfaceTolerance)
      throw ScenarioError(sc.where(key) + ": " + vec(c.p_L) + " is " +
                          num(std::round(near.distance * 1e4) / 10) + " mm from the surface of " +
                          which + " (hint: its nearest surface point is " +
                          vec(f.X_BF.inverse() * near.p) + " in the link frame, outward normal " +
                          vec(f.X_BF.linear().transpose() * near.n) + ")");
    // Just outside the surface, at the scenario's posture.
    const Eigen::Vector3d p_R = X_RB[f.body] * (near.p + 1e-3 * near.n);
    for (size_t b = 0; b < robot.bodies.size(); ++b) {
      const TriangleMesh& m = robot.bodies[b].mesh_B;
      if (static_cast<int>(b) == f.body || m.empty()) continue;
      const Eigen::Vector3d p_b = X_RB[b].inverse() * p_R;
      Eigen::AlignedBox3d box;
      for (const auto& v : m.vertices) box.extend(v);
      if (!box.contains(p_b) || !MeshQuery(m).contains(p_b, &scratch)) continue;
      throw ScenarioError(sc.where(key) + ": " + vec(c.p_L) + " on " + which +
                          " lies inside link '" + robot.bodies[b].name +
                          "' at the scenario's posture: nothing can touch it there (hint: a point "
                          "of the link's surface outside the other links' covers)");
    }
  }
}

}  // namespace

void validateScenario(Scenario* scenario, const RobotModel& robot) {
  Scenario& sc = *scenario;
  const std::vector<std::string> links = frameNames(robot);
  const std::vector<std::string> joints = jointNames(robot);
  const std::string who = "robot '" + robot.name + "'";
  auto fail = [&](const std::string& key, const std::string& msg) {
    throw ScenarioError(sc.where(key) + ": " + msg);
  };
  auto checkLink = [&](const std::string& key, const std::string& link) {
    if (!robot.hasFrame(link))
      fail(key, who + " has no link '" + link + "' (hint: " + hint(link, links, "its links") + ")");
  };
  auto checkJoint = [&](const std::string& key, const std::string& name) -> const Joint& {
    for (const auto& j : robot.joints) {
      if (j.name != name) continue;
      if (j.isMimic())
        fail(key, "joint '" + name + "' of " + who + " is a mimic of '" +
                      robot.joints[j.mimic.master].name + "' (hint: set its master instead)");
      return j;
    }
    for (const auto& f : robot.fixed_joints)
      if (f.name == name)
        fail(key, "joint '" + name + "' of " + who +
                      " is fixed (hint: " + hint(name, joints, "its moving joints") + ")");
    throw ScenarioError(sc.where(key) + ": " + who + " has no joint '" + name +
                        "' (hint: " + hint(name, joints, "its joints") + ")");
  };
  for (const auto& [name, q] : sc.robot.posture) {
    const std::string key = "robot.posture." + name;
    const Joint& j = checkJoint(key, name);
    if (q < j.lower - 1e-12 || q > j.upper + 1e-12)
      fail(key, num(q) + " rad is outside the limits of joint '" + name + "' [" + num(j.lower) +
                    ", " + num(j.upper) + "]");
  }
  for (const auto& entry : sc.simulation.joint_friction)
    if (entry.first != "*") checkJoint("simulation.joint_friction." + entry.first, entry.first);
  for (size_t v = 0; v < sc.variants.size(); ++v) {
    const ScenarioObserver& o = sc.variants[v].observer;
    // A variant's maps come from the variant when it sets them, else from `observer:`.
    const std::string base = sc.variants[v].name.empty()
                                 ? std::string("observer")
                                 : "observer_variants[" + std::to_string(v) + "]";
    for (const auto* m : {&o.joint_thresholds, &o.joint_friction, &o.joint_stiffness}) {
      if (!*m) continue;
      const std::string key = m == &o.joint_thresholds ? "joint_thresholds"
                              : m == &o.joint_friction ? "joint_friction"
                                                       : "joint_stiffness";
      const std::string prefix =
          sc.lines.count(base + "." + key) ? base + "." + key : "observer." + key;
      for (const auto& entry : **m) checkJoint(prefix + "." + entry.first, entry.first);
    }
  }
  for (size_t i = 0; i < sc.contacts.size(); ++i)
    checkLink("contacts[" + std::to_string(i) + "].link", sc.contacts[i].link);
  checkContactPoints(sc, robot);
  if (sc.robot.force_sensors.empty()) {
    for (const ForceSensorSpec& f : defaultForceSensors(robot, sc.robot.posture))
      sc.robot.force_sensors.push_back({f.name, f.frame});
    if (sc.robot.force_sensors.empty())
      fail("robot", "no robot.force_sensors given and none found on " + who +
                        " (no r_foot_ft_sensor/l_foot_ft_sensor frames, no foot body; hint: list "
                        "the foot sensors as force_sensors: [{name: ..., link: ...}])");
  } else {
    for (size_t i = 0; i < sc.robot.force_sensors.size(); ++i)
      checkLink("robot.force_sensors[" + std::to_string(i) + "].link",
                sc.robot.force_sensors[i].link);
  }
  if (sc.robot.imu_link.empty()) {
    sc.robot.imu_link = robot.hasFrame("imu_link") ? "imu_link" : robot.bodies.front().name;
  } else {
    checkLink("robot.imu_link", sc.robot.imu_link);
  }
}

double defaultTorqueGainBound(double simulated_gain_error) {
  const double bound = 2.0 * simulated_gain_error;
  if (!(bound < 1.0))
    throw std::invalid_argument(
        "the default of multicontact.torque_gain_error, two standard deviations of the simulated "
        "torque gain error (sensors.noise.torque_gain_error), is " +
        num(bound) + ", expected below 1 (hint: set multicontact.torque_gain_error)");
  return bound;
}

double soleModulus(ScenarioSimulation::Soles soles) {
  return soles == ScenarioSimulation::Soles::kRubber ? PlantContact::kRubberModulus : 0.0;
}

NoiseConfig scenarioNoise(const ScenarioSensors& sensors) {
  NoiseConfig noise;
  noise.preset = sensors.noise == ScenarioSensors::Noise::kRealistic
                     ? NoiseConfig::Preset::kRealistic
                     : NoiseConfig::Preset::kNone;
  const std::map<std::string, std::optional<double>*> channels{
      {"encoder_resolution", &noise.encoder_resolution},
      {"encoder_noise", &noise.encoder_noise},
      {"velocity_noise", &noise.velocity_noise},
      {"torque_noise", &noise.torque_noise},
      {"torque_bias", &noise.torque_bias},
      {"ft_force_noise", &noise.ft_force_noise},
      {"ft_torque_noise", &noise.ft_torque_noise},
      {"gyro_noise", &noise.gyro_noise},
      {"accel_noise", &noise.accel_noise},
      {"orientation_noise", &noise.orientation_noise},
      {"velocity_cutoff", &noise.velocity_cutoff},
      {"torque_gain_error", &noise.torque_gain_error},
      {"ft_force_offset", &noise.ft_force_offset},
      {"ft_torque_offset", &noise.ft_torque_offset},
      {"ft_force_drift", &noise.ft_force_drift},
      {"ft_torque_drift", &noise.ft_torque_drift},
      {"gyro_bias", &noise.gyro_bias},
      {"gyro_bias_walk", &noise.gyro_bias_walk},
      {"accel_bias", &noise.accel_bias},
      {"accel_bias_walk", &noise.accel_bias_walk},
      {"ft_force_range", &noise.ft_force_range},
      {"ft_torque_range", &noise.ft_torque_range}};
  for (const auto& [name, value] : sensors.noise_overrides) *channels.at(name) = value;
  return noise;
}

PlantConfig toPlantConfig(const Scenario& sc, const RobotModel& robot) {
  PlantConfig config;
  config.rate = sc.simulation.rate;
  config.seed = sc.simulation.seed;
  config.feet = sc.simulation.feet == ScenarioSimulation::Feet::kWelded
                    ? PlantConfig::Feet::kWelded
                    : PlantConfig::Feet::kCompliant;
  config.posture = sc.robot.posture;
  config.stabilizer.enabled = sc.simulation.stabilizer;
  config.contact.sole_modulus = soleModulus(sc.simulation.soles);
  config.period_mean_sensors = sc.sensors.period_means;
  config.joint_friction = sc.simulation.joint_friction;
  config.joint_friction.erase("*");
  if (auto all = sc.simulation.joint_friction.find("*"); all != sc.simulation.joint_friction.end())
    for (const auto& j : robot.joints)
      if (!j.isMimic() && !config.joint_friction.count(j.name))
        config.joint_friction[j.name] = all->second;
  for (const auto& c : sc.contacts) {
    ExternalForce f;
    f.link = c.link;
    f.p_L = c.p_L;
    f.f = c.f;
    f.in_link_frame = c.in_link_frame;
    f.start = c.start;
    f.end = c.end;
    f.ramp = c.ramp;
    f.turns = c.turn_to.has_value();
    if (c.turn_to) f.turn_to = *c.turn_to;
    config.contacts.push_back(f);
  }
  config.noise = scenarioNoise(sc.sensors);
  for (const auto& s : sc.robot.force_sensors) config.force_sensors.push_back({s.name, s.link});
  config.imu_frame = sc.robot.imu_link;
  return config;
}

mc::MultiContactConfig toMultiContactConfig(const Scenario& sc) {
  using Direction = mc::MultiContactConfig::Direction;
  const ScenarioMultiContact& m = sc.multicontact;
  mc::MultiContactConfig c;
  if (m.direction) {
    c.direction = *m.direction == "pull"     ? Direction::kPull
                  : *m.direction == "either" ? Direction::kEither
                                             : Direction::kPush;
  } else {
    // The observer's point selection, as the observer resolves it (its default included).
    const ScenarioObserver& o = sc.variants.empty() ? sc.observer : sc.variants.front().observer;
    const ObserverConfig::Selection selection = toObserverConfig(o, sc.simulation.rate).selection;
    c.direction = selection == ObserverConfig::Selection::kPush   ? Direction::kPush
                  : selection == ObserverConfig::Selection::kPull ? Direction::kPull
                                                                  : Direction::kEither;
  }
  if (m.max_contacts) c.max_contacts = *m.max_contacts;
  if (m.friction_cone) c.friction_cone = *m.friction_cone;
  if (m.mu) c.mu = *m.mu;
  if (m.regularization) c.regularization = *m.regularization;
  if (m.torque_gain_error) {
    c.torque_gain_error = *m.torque_gain_error;
  } else {
    try {
      c.torque_gain_error =
          defaultTorqueGainBound(scenarioNoise(sc.sensors).figures().torque_gain_error);
    } catch (const std::invalid_argument& e) {
      // A run without the estimator never uses its config.
      if (sc.estimators.multi)
        throw ScenarioError(sc.where("sensors.noise.torque_gain_error") + ": " + e.what());
    }
  }
  if (m.max_iterations) c.solver.max_iterations = *m.max_iterations;
  if (m.tolerance) c.solver.tolerance = *m.tolerance;
  if (m.time_budget_ms) c.solver.time_budget_ms = *m.time_budget_ms;
  if (auto it = m.solver_options.find(m.solver); it != m.solver_options.end())
    c.solver.extra = it->second;
  return c;
}

bool modelAtMidpoint(bool period_mean_sensors, const std::optional<bool>& midpoint) {
  return midpoint.value_or(period_mean_sensors);
}

ObserverConfig toObserverConfig(const ScenarioObserver& o, double rate) {
  ObserverConfig c;
  c.rate = rate;
  // A scenario's defaults fit a new user's robot and contacts, not the paper's (docs/scenario.md):
  // the robust isolation, and the entry crossing of a force pushing on the robot.
  c.isolation = ObserverConfig::Isolation::kRobust;
  c.selection = ObserverConfig::Selection::kPush;
  c.stance_check = true;
  if (o.threshold_abs) c.threshold_abs = *o.threshold_abs;
  if (o.threshold_ratio) c.threshold_ratio = *o.threshold_ratio;
  if (o.residual)
    c.residual = *o.residual == "momentum" ? ObserverConfig::Residual::kMomentum
                                           : ObserverConfig::Residual::kAcceleration;
  if (o.isolation)
    c.isolation = *o.isolation == "robust" ? ObserverConfig::Isolation::kRobust
                                           : ObserverConfig::Isolation::kPaper;
  if (o.rows) c.rows = *o.rows == "all" ? ObserverConfig::Rows::kAll : ObserverConfig::Rows::kChain;
  if (o.surface)
    c.surface = *o.surface == "hull"      ? ObserverConfig::Surface::kHull
                : *o.surface == "subtree" ? ObserverConfig::Surface::kSubtree
                                          : ObserverConfig::Surface::kMesh;
  if (o.selection)
    c.selection = *o.selection == "push"      ? ObserverConfig::Selection::kPush
                  : *o.selection == "nearest" ? ObserverConfig::Selection::kNearest
                                              : ObserverConfig::Selection::kPull;
  if (o.release_ratio) c.release_ratio = *o.release_ratio;
  if (o.debounce) c.debounce = *o.debounce;
  if (o.filter_cutoff) c.filter_cutoff = *o.filter_cutoff;
  if (o.filter_damping) c.filter_damping = *o.filter_damping;
  if (o.delay_matching) c.delay_matching = *o.delay_matching;
  if (o.momentum_gain) c.momentum_gain = *o.momentum_gain;
  if (o.midpoint) c.model_at_midpoint = *o.midpoint;
  if (o.tare) c.tare_time = *o.tare;
  if (o.joint_threshold) c.joint_threshold = *o.joint_threshold;
  if (o.joint_thresholds) c.joint_thresholds = *o.joint_thresholds;
  if (o.joint_friction) c.joint_friction = *o.joint_friction;
  if (o.joint_stiffness) c.joint_stiffness = *o.joint_stiffness;
  if (o.stiffness_deflection) c.stiffness_deflection = *o.stiffness_deflection;
  if (o.friction_margin) c.friction_margin = *o.friction_margin;
  return c;
}

}  // namespace proprio

// The parser's checks for other YAML files (experiments/src/scenario_yaml.h: sweeps).
namespace proprio::detail {

struct ScenarioYaml::Impl {
  Parser parser;
};

ScenarioYaml::ScenarioYaml(Scenario* sink, const std::string& base_dir)
    : impl_(new Impl{Parser(sink, base_dir)}) {}
ScenarioYaml::~ScenarioYaml() = default;
void ScenarioYaml::fail(const std::string& path, const std::string& msg) const {
  impl_->parser.fail(path, msg);
}
void ScenarioYaml::checkKeys(const YAML::Node& map, const std::string& path,
                             const std::vector<std::string>& known) {
  impl_->parser.checkKeys(map, path, known);
}
void ScenarioYaml::recordKeys(const YAML::Node& map, const std::string& path) {
  impl_->parser.recordKeys(map, path);
}
void ScenarioYaml::requireKey(const YAML::Node& map, const std::string& path,
                              const std::string& key) {
  impl_->parser.requireKey(map, path, key);
}
double ScenarioYaml::number(const YAML::Node& n, const std::string& path, const std::string& u) {
  return impl_->parser.number(n, path, u);
}
double ScenarioYaml::positive(const YAML::Node& n, const std::string& path, const std::string& u) {
  return impl_->parser.positive(n, path, u);
}
double ScenarioYaml::nonNegative(const YAML::Node& n, const std::string& path,
                                 const std::string& u) {
  return impl_->parser.nonNegative(n, path, u);
}
std::uint64_t ScenarioYaml::unsignedInteger(const YAML::Node& n, const std::string& path) {
  return impl_->parser.unsignedInteger(n, path);
}
bool ScenarioYaml::boolean(const YAML::Node& n, const std::string& path) {
  return impl_->parser.boolean(n, path);
}
std::string ScenarioYaml::text(const YAML::Node& n, const std::string& path) {
  return impl_->parser.text(n, path);
}
std::string ScenarioYaml::choice(const YAML::Node& n, const std::string& path,
                                 const std::vector<std::string>& choices) {
  return impl_->parser.choice(n, path, choices);
}
void ScenarioYaml::parseRobot(const YAML::Node& n) { impl_->parser.parseRobot(n); }
void ScenarioYaml::parseSensors(const YAML::Node& n) { impl_->parser.parseSensors(n); }
ScenarioObserver ScenarioYaml::parseObserver(const YAML::Node& n, const std::string& path) {
  return impl_->parser.parseObserver(n, path, false);
}
std::string ScenarioYaml::hint(const std::string& name, const std::vector<std::string>& candidates,
                               const std::string& what) {
  return proprio::hint(name, candidates, what);
}
std::string ScenarioYaml::describe(const YAML::Node& n) { return proprio::describe(n); }
int ScenarioYaml::lineOf(const YAML::Node& n) { return proprio::lineOf(n); }

}  // namespace proprio::detail
