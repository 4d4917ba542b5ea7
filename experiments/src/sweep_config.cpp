// The sweep file (docs/sweep.md): parsing with the scenario parser's checks, the trial seeds,
// shard specs.

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "proprio/experiments/csv.h"
#include "proprio/experiments/sweep.h"
#include "scenario_yaml.h"

namespace proprio {

namespace fs = std::filesystem;

namespace {

bool validName(const std::string& name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
  });
}

class SweepParser {
 public:
  SweepParser(Sweep* sw, const std::string& base_dir) : sw_(sw), y_(&sw->base, base_dir) {}

  void parse(const YAML::Node& root) {
    if (!root.IsDefined() || root.IsNull()) y_.fail("", "the sweep is empty");
    y_.checkKeys(root, "",
                 {"description", "robot", "trials", "seed", "mode", "contacts", "postures",
                  "sensors", "model_error", "friction", "static", "dynamic", "estimators"});
    for (const char* key : {"robot", "trials", "estimators"}) y_.requireKey(root, "", key);
    if (root["description"]) {
      if (!root["description"].IsScalar())
        y_.fail("description", "expected text, got " + detail::ScenarioYaml::describe(root));
      sw_->description = root["description"].Scalar();
    }
    y_.parseRobot(root["robot"]);
    const std::uint64_t trials = y_.unsignedInteger(root["trials"], "trials");
    if (trials < 1 || trials > 100000000) y_.fail("trials", "expected 1 to 100000000 trials");
    sw_->trials = static_cast<int>(trials);
    if (root["seed"]) sw_->seed = y_.unsignedInteger(root["seed"], "seed");
    if (root["mode"])
      sw_->mode = y_.choice(root["mode"], "mode", {"static", "dynamic"}) == "dynamic"
                      ? Sweep::Mode::kDynamic
                      : Sweep::Mode::kStatic;
    if (root["contacts"]) parseContacts(root["contacts"]);
    if (root["postures"]) parsePostures(root["postures"]);
    if (root["sensors"]) y_.parseSensors(root["sensors"]);
    if (root["model_error"]) {
      sw_->model_error = y_.nonNegative(root["model_error"], "model_error", " (percent)");
      if (sw_->model_error >= 100.0) y_.fail("model_error", "expected a percentage below 100");
    }
    if (root["friction"]) parseFriction(root["friction"]);
    if (root["static"]) {
      const YAML::Node s = root["static"];
      y_.checkKeys(s, "static", {"window", "rate"});
      if (s["window"]) {
        const std::uint64_t w = y_.unsignedInteger(s["window"], "static.window");
        if (w < 1 || w > 10000) y_.fail("static.window", "expected 1 to 10000 samples");
        sw_->window = static_cast<int>(w);
      }
      if (s["rate"]) sw_->rate = y_.positive(s["rate"], "static.rate", " (Hz)");
    }
    if (root["dynamic"]) {
      const YAML::Node d = root["dynamic"];
      y_.checkKeys(d, "dynamic", {"rate", "settle", "quiet", "ramp", "hold", "soles"});
      if (d["rate"]) sw_->rate = y_.positive(d["rate"], "dynamic.rate", " (Hz)");
      if (d["settle"]) sw_->settle = y_.nonNegative(d["settle"], "dynamic.settle", " (s)");
      if (d["quiet"]) sw_->quiet = y_.nonNegative(d["quiet"], "dynamic.quiet", " (s)");
      if (d["ramp"]) sw_->ramp = y_.nonNegative(d["ramp"], "dynamic.ramp", " (s)");
      if (d["hold"]) sw_->hold = y_.positive(d["hold"], "dynamic.hold", " (s)");
      if (d["soles"])
        sw_->soles = y_.choice(d["soles"], "dynamic.soles", {"sink", "rubber"}) == "rubber"
                         ? ScenarioSimulation::Soles::kRubber
                         : ScenarioSimulation::Soles::kSink;
    }
    parseEstimators(root["estimators"]);
  }

 private:
  void parseContacts(const YAML::Node& n) {
    y_.checkKeys(n, "contacts", {"counts", "links", "different_links", "force"});
    if (const YAML::Node c = n["counts"]) {
      sw_->counts.clear();
      if (c.IsSequence()) {
        if (c.size() == 0) y_.fail("contacts.counts", "expected at least one contact count");
        for (size_t i = 0; i < c.size(); ++i) {
          const std::string path = "contacts.counts[" + std::to_string(i) + "]";
          const int k = count(c[i], path);
          if (sw_->counts.count(k)) y_.fail(path, "count " + std::to_string(k) + " given twice");
          sw_->counts[k] = 1.0;
        }
      } else {
        y_.recordKeys(c, "contacts.counts");
        if (c.size() == 0) y_.fail("contacts.counts", "expected at least one contact count");
        for (auto it = c.begin(); it != c.end(); ++it) {
          const std::string path = "contacts.counts." + it->first.Scalar();
          const int k = count(it->first, path);
          sw_->counts[k] = y_.nonNegative(it->second, path, " (share of the trials)");
        }
      }
      double total = 0.0;
      for (const auto& [k, s] : sw_->counts) total += s;
      if (!(total > 0.0)) y_.fail("contacts.counts", "the shares add up to 0");
      for (auto& [k, s] : sw_->counts) s /= total;
    }
    if (const YAML::Node l = n["links"]) {
      if (l.IsScalar() && l.Scalar() == "all") {
        sw_->links.clear();
      } else if (l.IsScalar()) {
        sw_->links = {y_.text(l, "contacts.links")};
      } else if (l.IsSequence() && l.size() > 0) {
        for (size_t i = 0; i < l.size(); ++i)
          sw_->links.push_back(y_.text(l[i], "contacts.links[" + std::to_string(i) + "]"));
      } else {
        y_.fail("contacts.links", "expected 'all', a link name or glob, or a list of them, got " +
                                      detail::ScenarioYaml::describe(l));
      }
    }
    if (n["different_links"])
      sw_->different_links = y_.boolean(n["different_links"], "contacts.different_links");
    if (const YAML::Node f = n["force"]) {
      y_.checkKeys(f, "contacts.force", {"min", "max", "direction", "cone"});
      if (f["min"]) sw_->force_min = y_.positive(f["min"], "contacts.force.min", " (N)");
      if (f["max"]) sw_->force_max = y_.positive(f["max"], "contacts.force.max", " (N)");
      if (sw_->force_max < sw_->force_min)
        y_.fail("contacts.force.max",
                "the largest force is below the smallest (" + formatNumber(sw_->force_min) + " N)");
      if (f["direction"])
        sw_->direction =
            y_.choice(f["direction"], "contacts.force.direction", {"push", "pull"}) == "pull"
                ? Sweep::Direction::kPull
                : Sweep::Direction::kPush;
      if (f["cone"]) {
        sw_->cone_deg = y_.nonNegative(f["cone"], "contacts.force.cone", " (degrees)");
        if (sw_->cone_deg >= 90.0)
          y_.fail("contacts.force.cone",
                  "expected a half-angle below 90 degrees (a push must point into the body)");
      }
    }
  }

  int count(const YAML::Node& n, const std::string& path) {
    const std::uint64_t k = y_.unsignedInteger(n, path);
    if (k < 1 || k > 8) y_.fail(path, "expected a contact count from 1 to 8");
    return static_cast<int>(k);
  }

  void parsePostures(const YAML::Node& n) {
    y_.checkKeys(n, "postures", {"named", "random"});
    if (const YAML::Node named = n["named"]) {
      y_.recordKeys(named, "postures.named");
      for (auto it = named.begin(); it != named.end(); ++it) {
        const std::string path = "postures.named." + it->first.Scalar();
        SweepPosture p;
        p.name = it->first.Scalar();
        if (!validName(p.name))
          y_.fail(path, "expected letters, digits, '_' or '-' in a posture's name");
        if (!it->second.IsNull()) {
          y_.recordKeys(it->second, path);
          for (auto j = it->second.begin(); j != it->second.end(); ++j)
            p.joints[j->first.Scalar()] =
                y_.number(j->second, path + "." + j->first.Scalar(), " (rad)");
        }
        sw_->postures.push_back(p);
      }
    }
    if (const YAML::Node r = n["random"]) {
      y_.checkKeys(r, "postures.random", {"share", "fraction", "joints"});
      sw_->random_share = 1.0;
      if (r["share"]) {
        sw_->random_share = y_.nonNegative(r["share"], "postures.random.share", "");
        if (sw_->random_share > 1.0) y_.fail("postures.random.share", "expected a share in [0, 1]");
      }
      if (r["fraction"]) {
        sw_->random_fraction = y_.nonNegative(r["fraction"], "postures.random.fraction", "");
        if (sw_->random_fraction > 1.0)
          y_.fail("postures.random.fraction", "expected a fraction of the joint range in [0, 1]");
      }
      if (const YAML::Node j = r["joints"]) {
        if (j.IsScalar()) {
          sw_->random_joints = {y_.text(j, "postures.random.joints")};
        } else if (j.IsSequence() && j.size() > 0) {
          for (size_t i = 0; i < j.size(); ++i)
            sw_->random_joints.push_back(
                y_.text(j[i], "postures.random.joints[" + std::to_string(i) + "]"));
        } else {
          y_.fail("postures.random.joints", "expected a joint name or glob, or a list of them");
        }
      }
    }
    if (sw_->postures.empty() && sw_->random_share < 1.0 && n["random"] && !n["named"])
      y_.fail("postures.random.share",
              "a share below 1 needs named postures for the other trials (postures.named)");
  }

  void parseFriction(const YAML::Node& f) {
    y_.recordKeys(f, "friction");
    for (auto it = f.begin(); it != f.end(); ++it) {
      const std::string path = "friction." + it->first.Scalar();
      y_.checkKeys(it->second, path, {"coulomb", "viscous", "static", "stiffness"});
      JointFriction fr;
      const YAML::Node v = it->second;
      if (v["coulomb"]) fr.coulomb = y_.nonNegative(v["coulomb"], path + ".coulomb", " (N m)");
      if (v["viscous"])
        fr.viscous = y_.nonNegative(v["viscous"], path + ".viscous", " (N m s/rad)");
      if (v["static"]) fr.static_friction = y_.nonNegative(v["static"], path + ".static", " (N m)");
      if (v["stiffness"])
        fr.stiffness = y_.nonNegative(v["stiffness"], path + ".stiffness", " (N m/rad)");
      if (fr.static_friction > 0.0 && fr.static_friction < fr.coulomb)
        y_.fail(path + ".static", "static friction must be at least the coulomb friction (" +
                                      formatNumber(fr.coulomb) + " N m)");
      sw_->friction[it->first.Scalar()] = fr;
    }
  }

  void parseEstimators(const YAML::Node& n) {
    if (!n.IsSequence() || n.size() == 0)
      y_.fail("estimators",
              "expected a list of {name, type, ...}, got " + detail::ScenarioYaml::describe(n));
    std::set<std::string> names;
    for (size_t i = 0; i < n.size(); ++i) {
      const std::string path = "estimators[" + std::to_string(i) + "]";
      sw_->base.lines[path] = detail::ScenarioYaml::lineOf(n[i]);
      y_.checkKeys(n[i], path, {"name", "type", "observer", "solver", "multicontact"});
      y_.requireKey(n[i], path, "type");
      SweepEstimatorSpec e;
      e.line = detail::ScenarioYaml::lineOf(n[i]);
      e.type = y_.text(n[i]["type"], path + ".type");
      const std::vector<std::string> types = sweepEstimatorTypes();
      if (std::find(types.begin(), types.end(), e.type) == types.end()) {
        std::string list;
        for (const auto& t : types) list += (list.empty() ? "" : ", ") + t;
        y_.fail(path + ".type", "unknown estimator '" + e.type + "' (hint: " +
                                    detail::ScenarioYaml::hint(e.type, types, "known estimators") +
                                    "; this build has " + list + ")");
      }
      e.name = n[i]["name"] ? y_.text(n[i]["name"], path + ".name") : e.type;
      if (!validName(e.name))
        y_.fail(path + ".name",
                "expected letters, digits, '_' or '-' (it names columns), got '" + e.name + "'");
      if (!names.insert(e.name).second)
        y_.fail(path + ".name", "estimator '" + e.name + "' given twice (hint: name them)");
      if (n[i]["observer"]) e.observer = y_.parseObserver(n[i]["observer"], path + ".observer");
      if (n[i]["solver"]) {
        if (e.type == "single")
          y_.fail(path + ".solver", "the single-contact observer takes no solver");
        e.solver = y_.text(n[i]["solver"], path + ".solver");
      }
      if (const YAML::Node m = n[i]["multicontact"]) {
        if (e.type == "single")
          y_.fail(path + ".multicontact", "the single-contact observer takes no multicontact keys");
        y_.recordKeys(m, path + ".multicontact");
        for (auto it = m.begin(); it != m.end(); ++it) {
          if (!it->second.IsScalar())
            y_.fail(path + ".multicontact." + it->first.Scalar(), "expected a value");
          e.options[it->first.Scalar()] = it->second.Scalar();
        }
      }
      sw_->estimators.push_back(e);
    }
  }

  Sweep* sw_;
  detail::ScenarioYaml y_;
};

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

}  // namespace

std::uint64_t trialSeed(std::uint64_t sweep_seed, std::uint64_t trial) {
  return splitmix64(splitmix64(sweep_seed) ^ (trial * 0xd1b54a32d192ed03ULL));
}

Sweep parseSweepString(const std::string& yaml, const std::string& file,
                       const std::string& base_dir) {
  Sweep sw;
  sw.file = file;
  sw.text = yaml;
  sw.base.file = file;
  YAML::Node root;
  try {
    root = YAML::Load(yaml);
  } catch (const YAML::ParserException& e) {
    throw SweepError(file + ":" + std::to_string(e.mark.line + 1) + ": malformed YAML: " + e.msg);
  }
  try {
    SweepParser(&sw, base_dir).parse(root);
  } catch (const SweepError&) {
    throw;
  } catch (const ScenarioError& e) {
    throw SweepError(e.what());
  }
  return sw;
}

Sweep parseSweepFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw SweepError(path + ": cannot read the sweep file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parseSweepString(ss.str(), path, fs::absolute(fs::path(path)).parent_path().string());
}

Shard parseShard(const std::string& text) {
  const auto bad = [&](const std::string& why) {
    return SweepError("--shard '" + text + "': " + why + " (expected K/N with 0 <= K < N)");
  };
  const size_t slash = text.find('/');
  if (slash == std::string::npos || slash == 0 || slash + 1 == text.size())
    throw bad("not of the form K/N");
  const std::string k = text.substr(0, slash), n = text.substr(slash + 1);
  const auto digits = [](const std::string& s) {
    return s.size() <= 9 &&
           std::all_of(s.begin(), s.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (!digits(k) || !digits(n)) throw bad("K and N must be whole numbers");
  Shard shard{std::stoi(k), std::stoi(n)};
  if (shard.count < 1) throw bad("N must be at least 1");
  if (shard.index >= shard.count)
    throw bad("shard " + k + " does not exist among " + n + " (they are numbered 0 to " +
              std::to_string(shard.count - 1) + ")");
  return shard;
}

}  // namespace proprio
