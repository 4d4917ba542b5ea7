// `proprio sweep`: the trials (draws, static sensor frames or a plant run), the estimators behind
// the SweepEstimator interface, the scoring, and the worker threads.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <iostream>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "proprio/core/mesh_query.h"
#include "proprio/core/model_error.h"
#include "proprio/core/multibody.h"
#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/csv.h"
#include "proprio/experiments/push_table.h"
#include "proprio/experiments/sweep.h"
#include "scenario_yaml.h"
#include "sweep_internal.h"

namespace proprio {

ObserverConfig sweepObserverConfig(const SweepEstimatorSpec& spec,
                                   const SweepEstimatorContext& ctx) {
  ObserverConfig c = toObserverConfig(spec.observer, ctx.rate);
  if (ctx.held) c.stance_check = false;
  c.model_at_midpoint = modelAtMidpoint(ctx.period_mean_sensors, spec.observer.midpoint);
  return c;
}

PlantConfig sweepPlantConfig(const Sweep& sw) {
  PlantConfig pc;
  pc.rate = sw.rate;
  pc.settle_time = sw.settle;
  if (sw.soles) {
    // As a scenario's defaults: rubber soles come with period-mean sensors (docs/scenario.md).
    pc.contact.sole_modulus = soleModulus(*sw.soles);
    pc.period_mean_sensors = *sw.soles == ScenarioSimulation::Soles::kRubber;
  }
  return pc;
}

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

/// splitmix64: portable, so a trial's draws are the same on every machine and standard library.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9e3779b97f4a7c15ULL);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double a, double b) { return a + (b - a) * uniform(); }
  double normal() {
    const double u1 = 1.0 - uniform(), u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * M_PI * u2);
  }

 private:
  std::uint64_t s_;
};

bool globMatch(const char* p, const char* s) {
  if (*p == '\0') return *s == '\0';
  if (*p == '*') return globMatch(p + 1, s) || (*s != '\0' && globMatch(p, s + 1));
  if (*s == '\0') return false;
  return (*p == '?' || *p == *s) && globMatch(p + 1, s + 1);
}

bool isGlob(const std::string& s) { return s.find_first_of("*?") != std::string::npos; }

// ------------------------------------------------------------------------------------------------
// Estimators.

std::mutex g_registry_mutex;

std::map<std::string, SweepEstimatorFactory>& registry();

/// The single-contact observer (core) with the sweep file's observer keys.
class SingleEstimator : public SweepEstimator {
 public:
  SingleEstimator(const SweepEstimatorSpec& spec, const SweepEstimatorContext& ctx)
      : observer_(*ctx.model, *ctx.layout, sweepObserverConfig(spec, ctx)) {}
  void reset() override { observer_.reset(); }
  void update(const SensorFrame& frame, SweepOutput* out) override {
    const Estimate& e = observer_.update(frame);
    out->detected = e.detected;
    out->stance_lost = e.status == EstimateStatus::kStanceLost;
    out->contacts.clear();
    out->iterations = 0;
    out->seconds = e.update_seconds;
    if (!e.detected) return;
    SweepContactGuess g;
    g.body = e.body;
    g.f_W = e.f_W;
    g.p_BC = e.p_BC;
    g.point_found = e.point_found;
    g.identifiable = e.status != EstimateStatus::kLineUndetermined;
    out->contacts.push_back(g);
  }

 private:
  Observer observer_;
};

std::map<std::string, SweepEstimatorFactory>& registry() {
  static std::map<std::string, SweepEstimatorFactory> r{
      {"single",
       [](const SweepEstimatorSpec& spec, const SweepEstimatorContext& ctx) {
         return std::unique_ptr<SweepEstimator>(new SingleEstimator(spec, ctx));
       }},
      {"multi", detail::makeMultiSweepEstimator}};
  return r;
}

// ------------------------------------------------------------------------------------------------
// What every worker shares: the robot, the candidates and their surfaces, the postures.

struct TrueContact {
  int body = -1;
  Eigen::Vector3d p_BC = Eigen::Vector3d::Zero();
  Eigen::Vector3d n_B = Eigen::Vector3d::Zero();  // outward normal
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();
};

struct Trial {
  int index = 0, count = 0;
  std::string posture;
  Eigen::VectorXd q;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
  std::vector<TrueContact> contacts;
  std::string invalid;  // why no valid trial could be drawn
  // Dynamic mode: what the plant really did over the hold, from the run's start (PlantMotion).
  double plant_tilt_deg = kNaN, plant_lift_mm = kNaN, plant_slip_mm = kNaN;
};

class World {
 public:
  explicit World(const Sweep& sweep) : sw(sweep), sc(sweep.base) {
    LoadOptions load;
    load.packages = sc.robot.packages;
    try {
      robot = loadUrdf(sc.robot.urdf, load);
    } catch (const LoadError& e) {
      throw LoadError(sc.where("robot.urdf") + ": " + e.what());
    }
    validateScenario(&sc, robot);
    observer_model = sw.model_error > 0.0 ? perturbModel(robot, sw.model_error, sw.seed) : robot;
    mb = std::make_unique<Multibody>(robot);
    layout.joints.resize(robot.dof());
    for (const Joint& j : robot.joints)
      if (!j.isMimic()) layout.joints[j.coordinate] = j.name;
    for (const auto& s : sc.robot.force_sensors) layout.force_sensors.push_back({s.name, s.link});
    layout.imu_frame = sc.robot.imu_link;
    for (const auto& s : layout.force_sensors) foot_bodies.push_back(robot.frame(s.frame).body);
    noise_config = scenarioNoise(sc.sensors);
    noise = noise_config.figures();
    setupCandidates();
    setupPostures();
    setupFriction();
  }

  const Sweep& sw;
  Scenario sc;
  RobotModel robot, observer_model;
  std::unique_ptr<Multibody> mb;
  SensorLayout layout;
  NoiseConfig noise_config;  ///< the plant's (sensors.noise: preset and overrides)
  NoiseFigures noise;        ///< its figures (the static frames' noise)
  std::vector<int> foot_bodies;
  std::vector<int> candidates;
  std::vector<double> candidate_area;        // by candidate
  std::vector<std::vector<double>> tri_cdf;  // by body
  std::vector<MeshQuery> queries;            // by body
  std::vector<Eigen::AlignedBox3d> box_B;    // by body
  std::vector<std::string> posture_names;
  std::vector<Eigen::VectorXd> posture_q;
  Eigen::VectorXd base_q;
  std::vector<int> random_coords;
  Eigen::VectorXd hidden_friction;  // static mode: stiction the motor torque does not see, N m
  std::map<std::string, JointFriction> plant_friction;

 private:
  void setupCandidates() {
    const int nb = static_cast<int>(robot.bodies.size());
    tri_cdf.resize(nb);
    box_B.resize(nb);
    queries.resize(nb);
    std::vector<std::string> with_mesh;
    for (int b = 0; b < nb; ++b) {
      const TriangleMesh& m = robot.bodies[b].mesh_B;
      if (m.empty()) continue;
      with_mesh.push_back(robot.bodies[b].name);
      queries[b] = MeshQuery(m);
      double total = 0.0;
      for (const auto& t : m.triangles) {
        const Eigen::Vector3d &a = m.vertices[t[0]], &c = m.vertices[t[1]], &d = m.vertices[t[2]];
        total += 0.5 * (c - a).cross(d - a).norm();
        tri_cdf[b].push_back(total);
      }
      for (const auto& v : m.vertices) box_B[b].extend(v);
    }
    std::set<int> chosen;
    for (size_t i = 0; i < sw.links.size(); ++i) {
      const std::string& pat = sw.links[i];
      const std::string key = "contacts.links[" + std::to_string(i) + "]";
      const std::string where = sc.where(key);
      bool any = false;
      for (int b = 0; b < nb; ++b)
        if (!robot.bodies[b].mesh_B.empty() && globMatch(pat.c_str(), robot.bodies[b].name.c_str()))
          chosen.insert(b), any = true;
      if (!any && !isGlob(pat) && robot.hasFrame(pat)) {
        const int b = robot.frame(pat).body;
        if (robot.bodies[b].mesh_B.empty())
          throw SweepError(where + ": link '" + pat + "' has no cover to put a contact on");
        chosen.insert(b), any = true;
      }
      if (!any)
        throw SweepError(
            where + ": no link of robot '" + robot.name + "' with a cover matches '" + pat + "'" +
            (isGlob(pat)
                 ? std::string()
                 : " (hint: " + detail::ScenarioYaml::hint(pat, with_mesh, "links with a cover") +
                       ")"));
    }
    if (sw.links.empty())
      for (int b = 0; b < nb; ++b)
        if (!robot.bodies[b].mesh_B.empty()) chosen.insert(b);
    candidates.assign(chosen.begin(), chosen.end());
    for (int b : candidates) candidate_area.push_back(tri_cdf[b].back());
    const int most = sw.counts.rbegin()->first;
    if (sw.different_links && most > static_cast<int>(candidates.size()))
      throw SweepError(sc.where("contacts.counts") + ": " + std::to_string(most) +
                       " contacts on different links, but only " +
                       std::to_string(candidates.size()) + " links are candidates");
  }

  void setupPostures() {
    base_q = Eigen::VectorXd::Zero(robot.dof());
    const auto setJoint = [&](Eigen::VectorXd* q, const std::string& key, const std::string& name,
                              double v) {
      const auto bad = [&](const std::string& msg) {
        throw SweepError(sc.where(key) + ": " + msg);
      };
      int j = -1;
      for (size_t i = 0; i < robot.joints.size(); ++i)
        if (robot.joints[i].name == name) j = static_cast<int>(i);
      if (j < 0) {
        std::vector<std::string> names;
        for (const auto& jt : robot.joints) names.push_back(jt.name);
        bad("robot '" + robot.name + "' has no joint '" + name +
            "' (hint: " + detail::ScenarioYaml::hint(name, names, "its joints") + ")");
      }
      const Joint& jt = robot.joints[j];
      if (jt.isMimic()) bad("joint '" + name + "' is a mimic joint (hint: set its master)");
      if (v < jt.lower - 1e-12 || v > jt.upper + 1e-12)
        bad(formatNumber(v) + " rad is outside the limits of joint '" + name + "' [" +
            formatNumber(jt.lower) + ", " + formatNumber(jt.upper) + "]");
      (*q)[jt.coordinate] = v;
    };
    for (const auto& [name, v] : sc.robot.posture)
      setJoint(&base_q, "robot.posture." + name, name, v);
    for (const auto& p : sw.postures) {
      Eigen::VectorXd q = base_q;
      for (const auto& [name, v] : p.joints)
        setJoint(&q, "postures.named." + p.name + "." + name, name, v);
      posture_names.push_back(p.name);
      posture_q.push_back(q);
    }
    if (sw.random_share > 0.0) {
      std::set<int> leg;
      for (int f : foot_bodies)
        for (int j : robot.chainTo(f)) leg.insert(j);
      for (size_t i = 0; i < robot.joints.size(); ++i) {
        const Joint& j = robot.joints[i];
        if (j.isMimic()) continue;
        bool take = false;
        if (sw.random_joints.empty()) {
          take = !leg.count(static_cast<int>(i));
        } else {
          for (const auto& pat : sw.random_joints) take |= globMatch(pat.c_str(), j.name.c_str());
        }
        if (take) random_coords.push_back(j.coordinate);
      }
      if (random_coords.empty())
        throw SweepError(sc.where("postures.random") + ": no joint of robot '" + robot.name +
                         "' matches postures.random.joints");
    }
  }

  void setupFriction() {
    hidden_friction = Eigen::VectorXd::Zero(robot.dof());
    for (const auto& [name, fr] : sw.friction) {
      if (name == "*") continue;
      bool known = false;
      for (const auto& j : robot.joints) known |= j.name == name && !j.isMimic();
      if (!known)
        throw SweepError(sc.where("friction." + name) + ": robot '" + robot.name +
                         "' has no moving joint '" + name + "'");
    }
    for (const auto& j : robot.joints) {
      if (j.isMimic()) continue;
      auto it = sw.friction.find(j.name);
      if (it == sw.friction.end()) it = sw.friction.find("*");
      if (it == sw.friction.end()) continue;
      plant_friction[j.name] = it->second;
      hidden_friction[j.coordinate] = std::max(it->second.static_friction, it->second.coulomb);
    }
  }
};

/// This thread's CPU time, s.
double threadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// ------------------------------------------------------------------------------------------------
// One worker: draws trials, makes their sensor frames (static) or runs the plant (dynamic), feeds
// every estimator and scores it.

/// The score of one true contact against one estimator output.
struct Score {
  int est_body = -1;
  double force_error = kNaN, point_error = kNaN;
  bool isolated = false, found = false, identifiable = false;
  const char* cause = "not_detected";
};

void scoreSample(const std::vector<TrueContact>& truth, const SweepOutput& out,
                 std::vector<Score>* scores, std::vector<char>* used) {
  const size_t n = truth.size(), m = out.detected ? out.contacts.size() : 0;
  scores->assign(n, Score{});
  used->assign(m, 0);
  std::vector<int> match(n, -1);
  for (size_t c = 0; c < n; ++c) {  // same body first, nearest point
    double best = std::numeric_limits<double>::infinity();
    for (size_t g = 0; g < m; ++g) {
      if ((*used)[g] || out.contacts[g].body != truth[c].body) continue;
      const double d = (out.contacts[g].p_BC - truth[c].p_BC).norm();
      if (d < best) best = d, match[c] = static_cast<int>(g);
    }
    if (match[c] >= 0) (*used)[match[c]] = 1;
  }
  for (size_t c = 0; c < n; ++c) {  // then any guess left, in order
    if (match[c] >= 0) continue;
    for (size_t g = 0; g < m && match[c] < 0; ++g)
      if (!(*used)[g]) match[c] = static_cast<int>(g), (*used)[g] = 1;
  }
  for (size_t c = 0; c < n; ++c) {
    Score& s = (*scores)[c];
    if (out.stance_lost) {  // the robot is not standing: no estimate is scored against it
      s.cause = "stance_lost";
      continue;
    }
    if (match[c] < 0) continue;
    const SweepContactGuess& g = out.contacts[match[c]];
    s.est_body = g.body;
    s.force_error = (g.f_W - truth[c].f_W).norm();
    s.identifiable = g.identifiable;
    s.isolated = g.body == truth[c].body;
    s.found = s.isolated && g.identifiable && g.point_found;
    if (s.found) s.point_error = (g.p_BC - truth[c].p_BC).norm();
    s.cause = !g.identifiable ? "not_identifiable"
              : !s.isolated   ? "wrong_link"
              : !s.found      ? "line_missed"
                              : "ok";
  }
}

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

std::string cleanNote(std::string s) {
  for (char& c : s)
    if (c == ',' || c == '\n' || c == '\r') c = c == ',' ? ';' : ' ';
  return s.size() > 200 ? s.substr(0, 200) : s;
}

/// Scores of one estimator over the samples it is scored on (one in static mode, the hold in
/// dynamic mode), reduced to one row per contact.
struct Tally {
  std::vector<std::vector<Score>> samples;  // by sample, by contact
  std::vector<double> seconds;
  std::vector<int> iterations;
  std::string error;
};

class Worker {
 public:
  Worker(const World& world, const std::vector<SweepEstimatorSpec>& specs)
      : w_(world), sw_(world.sw), ws_(*world.mb) {
    SweepEstimatorContext ctx;
    ctx.model = &w_.observer_model;
    ctx.layout = &w_.layout;
    ctx.rate = sw_.rate;
    ctx.held = sw_.mode == Sweep::Mode::kStatic;
    // The plant simulates the motor torques' gain error; the static frames carry none.
    ctx.torque_gain_error = ctx.held ? 0.0 : w_.noise.torque_gain_error;
    ctx.period_mean_sensors = !ctx.held && sweepPlantConfig(sw_).period_mean_sensors;
    for (const auto& spec : specs) estimators_.push_back(makeSweepEstimator(spec, ctx));
    outputs_.resize(specs.size());
    for (auto& o : outputs_) o.contacts.reserve(16);
    quiet_samples_ = 0;
    for (const auto& spec : specs)
      if (spec.observer.tare)
        quiet_samples_ = std::max(quiet_samples_,
                                  static_cast<int>(std::ceil(*spec.observer.tare * sw_.rate)) + 2);
  }

  /// Runs trial k and appends its rows (contact-major, then estimator) and timings.
  void run(int k, std::vector<detail::SweepRow>* rows, std::vector<detail::SweepTiming>* timing) {
    Rng rng(trialSeed(sw_.seed, static_cast<std::uint64_t>(k)));
    Trial trial;
    drawTrial(k, &rng, &trial);
    std::vector<Tally> tallies(estimators_.size());
    if (trial.invalid.empty()) {
      if (sw_.mode == Sweep::Mode::kStatic) {
        runStatic(trial, &rng, &tallies);
      } else {
        runDynamic(&trial, &tallies);
      }
    }
    emit(trial, tallies, rows, timing);
  }

  /// Seconds the plants simulated (the settling of each new plant, then every trial's run).
  double simulated() const { return simulated_; }
  /// This worker's CPU seconds inside the plants (construction with its settling, restarts,
  /// steps): what the plants cost without the estimators, the scoring and the output.
  double plantCpu() const { return plant_cpu_; }

  int countOf(int k) const {
    double cum = 0.0;
    int last = sw_.counts.begin()->first;
    for (const auto& [count, share] : sw_.counts) {
      cum += share;
      last = count;
      if (k < static_cast<int>(std::llround(cum * sw_.trials))) return count;
    }
    return last;
  }

 private:
  void drawPosture(Rng* rng, Trial* t) {
    const bool random = w_.posture_q.empty()
                            ? sw_.random_share > 0.0
                            : sw_.random_share > 0.0 && rng->uniform() < sw_.random_share;
    if (random) {
      t->posture = "random";
      t->q = w_.base_q;
      for (int c : w_.random_coords) {
        const Joint& j = w_.robot.joints[w_.robot.jointOfCoordinate(c)];
        double lo = j.lower, hi = j.upper;
        if (!std::isfinite(lo) || !std::isfinite(hi)) lo = -M_PI, hi = M_PI;
        const double mid = 0.5 * (lo + hi), half = 0.5 * (hi - lo) * sw_.random_fraction;
        t->q[c] = mid + half * (2.0 * rng->uniform() - 1.0);
      }
    } else if (!w_.posture_q.empty()) {
      const size_t i = std::min(w_.posture_q.size() - 1,
                                static_cast<size_t>(rng->uniform() * w_.posture_q.size()));
      t->posture = w_.posture_names[i];
      t->q = w_.posture_q[i];
    } else {
      t->posture = "default";
      t->q = w_.base_q;
    }
  }

  /// Sets the workspace to the trial's posture (root at the origin, level: the residual and the
  /// wrenches' moments about the base origin do not depend on where the base is) and caches the
  /// body poses in W, where the soles are on z = 0 and the origin is midway between the feet.
  void place(Trial* t) {
    RobotState x = RobotState::zero(w_.robot);
    x.q = t->q;
    setState(*w_.mb, ws_, x);
    poses_.resize(w_.robot.bodies.size());
    for (size_t b = 0; b < poses_.size(); ++b) poses_[b] = calcBodyPose(*w_.mb, ws_, b);
    double zmin = std::numeric_limits<double>::infinity();
    Eigen::Vector3d mid = Eigen::Vector3d::Zero();
    for (int f : w_.foot_bodies) {
      for (const auto& v : w_.robot.bodies[f].hull_B.vertices)
        zmin = std::min(zmin, (poses_[f] * v).z());
      mid += poses_[f].translation();
    }
    mid /= std::max<size_t>(1, w_.foot_bodies.size());
    if (!std::isfinite(zmin)) zmin = mid.z();
    t->X_WB = Eigen::Isometry3d::Identity();
    t->X_WB.translation() = Eigen::Vector3d(-mid.x(), -mid.y(), -zmin);
    for (auto& X : poses_) X = t->X_WB * X;
  }

  /// Not inside another body's cover (crossing parity along a fixed skew ray) and above the floor.
  bool exposed(int body, const Eigen::Vector3d& p_W) {
    if (p_W.z() < 0.005) return false;
    for (size_t b = 0; b < poses_.size(); ++b) {
      if (static_cast<int>(b) == body || w_.queries[b].empty()) continue;
      const Eigen::Vector3d p_B = poses_[b].inverse() * p_W;
      if (w_.box_B[b].contains(p_B) && w_.queries[b].contains(p_B, &crossings_)) return false;
    }
    return true;
  }

  bool drawPoint(int body, Rng* rng, TrueContact* c) {
    const TriangleMesh& m = w_.robot.bodies[body].mesh_B;
    const std::vector<double>& cdf = w_.tri_cdf[body];
    for (int attempt = 0; attempt < 64; ++attempt) {
      const double u = rng->uniform() * cdf.back();
      const size_t i =
          std::min(cdf.size() - 1,
                   static_cast<size_t>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin()));
      const Eigen::Vector3i& tri = m.triangles[i];
      const Eigen::Vector3d &a = m.vertices[tri[0]], &b = m.vertices[tri[1]],
                            &e = m.vertices[tri[2]];
      double r1 = rng->uniform(), r2 = rng->uniform();
      if (r1 + r2 > 1.0) r1 = 1.0 - r1, r2 = 1.0 - r2;
      const Eigen::Vector3d p = a + r1 * (b - a) + r2 * (e - a);
      const Eigen::Vector3d n = (b - a).cross(e - a);
      if (!(n.norm() > 0.0)) continue;
      c->p_BC = p;
      c->n_B = n.normalized();
      if (exposed(body, poses_[body] * (p + 1e-3 * c->n_B))) {
        c->body = body;
        return true;
      }
    }
    return false;
  }

  void drawForce(Rng* rng, const Trial& t, TrueContact* c) {
    const Eigen::Vector3d n_W = poses_[c->body].linear() * c->n_B;
    const Eigen::Vector3d axis = sw_.direction == Sweep::Direction::kPush ? -n_W : n_W;
    const double cos_max = std::cos(sw_.cone_deg * M_PI / 180.0);
    const double ct = 1.0 - rng->uniform() * (1.0 - cos_max), st = std::sqrt(1.0 - ct * ct);
    const double phi = 2.0 * M_PI * rng->uniform();
    const Eigen::Vector3d u = axis.unitOrthogonal(), v = axis.cross(u);
    const Eigen::Vector3d dir = ct * axis + st * (std::cos(phi) * u + std::sin(phi) * v);
    c->f_W = rng->uniform(sw_.force_min, sw_.force_max) * dir;
    (void)t;
  }

  void drawTrial(int k, Rng* rng, Trial* t) {
    t->index = k;
    t->count = countOf(k);
    drawPosture(rng, t);
    place(t);
    std::vector<char> taken(w_.candidates.size(), 0);
    for (int c = 0; c < t->count; ++c) {
      TrueContact contact;
      bool ok = false;
      for (int attempt = 0; attempt < 32 && !ok; ++attempt) {
        double total = 0.0;
        for (size_t i = 0; i < w_.candidates.size(); ++i)
          if (!taken[i]) total += w_.candidate_area[i];
        if (!(total > 0.0)) break;
        double u = rng->uniform() * total;
        size_t i = 0;
        for (; i + 1 < w_.candidates.size(); ++i) {
          if (taken[i]) continue;
          if (u < w_.candidate_area[i]) break;
          u -= w_.candidate_area[i];
        }
        while (taken[i] && i > 0) --i;
        ok = drawPoint(w_.candidates[i], rng, &contact);
        if (ok && sw_.different_links) taken[i] = 1;
      }
      if (!ok) {
        t->invalid = "no exposed surface point found for contact " + std::to_string(c);
        return;
      }
      t->contacts.push_back(contact);
    }
    // The robot must keep standing: redraw the forces until the feet can carry them.
    for (int attempt = 0; attempt < 20; ++attempt) {
      for (auto& c : t->contacts) drawForce(rng, *t, &c);
      if (balance(*t)) return;
    }
    t->invalid = "no force draw that the feet can carry (the robot would tip or lift off)";
  }

  /// The foot wrenches that hold the trial's contacts (equal shares on every foot, torques about
  /// each sensor), true when the total vertical load is positive and the centre of pressure lies
  /// inside the feet's footprint.
  bool balance(const Trial& t) {
    const int nv = w_.robot.nv(), dof = w_.robot.dof();
    wrenches_.clear();
    for (const auto& c : t.contacts)
      wrenches_.push_back(AppliedWrench{c.body, c.p_BC, c.f_W, Eigen::Vector3d::Zero()});
    nu_dot_ = Eigen::VectorXd::Zero(nv);
    r1_.resize(nv);
    calcResidual(*w_.mb, ws_, nu_dot_, Eigen::VectorXd::Zero(dof), wrenches_, &r1_);
    const Eigen::Vector3d p_B = t.X_WB.translation();
    const Eigen::Vector3d F = r1_.segment<3>(3), N = r1_.head<3>();  // about the base origin
    if (!(F.z() > 0.0)) return false;
    const Eigen::Vector3d N_O = N + p_B.cross(F);
    const Eigen::Vector2d cop(-N_O.y() / F.z(), N_O.x() / F.z());
    Eigen::AlignedBox2d footprint;
    for (int f : w_.foot_bodies)
      for (const auto& v : w_.robot.bodies[f].hull_B.vertices) {
        const Eigen::Vector3d p = poses_[f] * v;
        if (p.z() < 0.005) footprint.extend(Eigen::Vector2d(p.x(), p.y()));
      }
    if (footprint.isEmpty() || !footprint.contains(cop)) return false;
    const size_t nf = w_.layout.force_sensors.size();
    feet_.resize(nf);
    Eigen::Vector3d M = N;
    for (size_t i = 0; i < nf; ++i) {
      const Frame& fs = w_.robot.frame(w_.layout.force_sensors[i].frame);
      feet_[i].X_WS = poses_[fs.body] * fs.X_BF;
      M -= (feet_[i].X_WS.translation() - p_B).cross(F / nf);
    }
    for (size_t i = 0; i < nf; ++i) {
      const Frame& fs = w_.robot.frame(w_.layout.force_sensors[i].frame);
      feet_[i].f_W = F / nf;
      feet_[i].tau_W = M / nf;
      wrenches_.push_back(
          AppliedWrench{fs.body, fs.X_BF.translation(), feet_[i].f_W, feet_[i].tau_W});
    }
    return true;
  }

  /// Motor torques and foot wrenches that hold the posture with (or without) the contacts.
  void holdingFrame(const Trial& t, bool with_contacts, SensorFrame* clean) {
    const int nv = w_.robot.nv(), dof = w_.robot.dof();
    std::vector<AppliedWrench> w;
    if (with_contacts) {
      w = wrenches_;
      for (size_t i = 0; i < feet_.size(); ++i) feet_contact_[i] = feet_[i];
    } else {
      Eigen::VectorXd r(nv);
      calcResidual(*w_.mb, ws_, nu_dot_, Eigen::VectorXd::Zero(dof), {}, &r);
      const size_t nf = feet_.size();
      Eigen::Vector3d M = r.head<3>();
      for (size_t i = 0; i < nf; ++i)
        M -= (feet_[i].X_WS.translation() - t.X_WB.translation()).cross(r.segment<3>(3) / nf);
      for (size_t i = 0; i < nf; ++i) {
        const Frame& fs = w_.robot.frame(w_.layout.force_sensors[i].frame);
        feet_contact_[i].X_WS = feet_[i].X_WS;
        feet_contact_[i].f_W = r.segment<3>(3) / nf;
        feet_contact_[i].tau_W = M / nf;
        w.push_back(AppliedWrench{fs.body, fs.X_BF.translation(), feet_contact_[i].f_W,
                                  feet_contact_[i].tau_W});
      }
    }
    Eigen::VectorXd r2(nv);
    calcResidual(*w_.mb, ws_, nu_dot_, Eigen::VectorXd::Zero(dof), w, &r2);
    clean->resize(w_.layout);
    clean->q = t.q;
    clean->dq.setZero();
    clean->tau = r2.tail(dof);
    for (size_t i = 0; i < feet_.size(); ++i) {
      const Eigen::Matrix3d R_SW = feet_contact_[i].X_WS.linear().transpose();
      clean->wrenches[i].f_S = R_SW * feet_contact_[i].f_W;
      clean->wrenches[i].tau_S = R_SW * feet_contact_[i].tau_W;
    }
    const Frame& imu = w_.robot.frame(w_.layout.imu_frame);
    const Eigen::Matrix3d R_WI = t.X_WB.linear() * imu.X_BF.linear();
    clean->imu.q_WI = Eigen::Quaterniond(R_WI);
    clean->imu.w_WI_I.setZero();
    clean->imu.a_I = R_WI.transpose() * Eigen::Vector3d(0, 0, w_.mb->gravity());
  }

  void addNoise(const SensorFrame& clean, const Eigen::VectorXd& bias, Rng* rng, SensorFrame* f) {
    const NoiseFigures& n = w_.noise;
    *f = clean;
    for (Eigen::Index i = 0; i < f->q.size(); ++i) {
      double q = f->q[i] + n.encoder_noise * rng->normal();
      if (n.encoder_resolution > 0.0)
        q = std::round(q / n.encoder_resolution) * n.encoder_resolution;
      f->q[i] = q;
      f->dq[i] = n.velocity_noise * rng->normal();
      f->tau[i] += bias[i] + n.torque_noise * rng->normal();
    }
    for (auto& wr : f->wrenches)
      for (int a = 0; a < 3; ++a) {
        wr.f_S[a] += n.ft_force_noise * rng->normal();
        wr.tau_S[a] += n.ft_torque_noise * rng->normal();
      }
    const Eigen::Vector3d rot(rng->normal(), rng->normal(), rng->normal());
    if (n.orientation_noise > 0.0) {
      const Eigen::Vector3d r = n.orientation_noise * rot;
      f->imu.q_WI = Eigen::Quaterniond(Eigen::AngleAxisd(r.norm(), r.normalized())) * f->imu.q_WI;
      f->imu.q_WI.normalize();
    }
    for (int a = 0; a < 3; ++a) {
      f->imu.w_WI_I[a] += n.gyro_noise * rng->normal();
      f->imu.a_I[a] += n.accel_noise * rng->normal();
    }
  }

  void runStatic(const Trial& t, Rng* rng, std::vector<Tally>* tallies) {
    feet_contact_.resize(feet_.size());
    SensorFrame with, without;
    holdingFrame(t, true, &with);
    if (quiet_samples_ > 0) holdingFrame(t, false, &without);
    // Per-trial torque bias and the part of the load that stiction holds (unseen by the motor).
    Eigen::VectorXd bias(w_.robot.dof());
    for (Eigen::Index i = 0; i < bias.size(); ++i)
      bias[i] = w_.noise.torque_bias * rng->normal() +
                w_.hidden_friction[i] * (2.0 * rng->uniform() - 1.0);
    const int n = quiet_samples_ + sw_.window;
    frames_.resize(n);
    for (int s = 0; s < n; ++s) {
      addNoise(s < quiet_samples_ ? without : with, bias, rng, &frames_[s]);
      frames_[s].t = s / sw_.rate;
    }
    for (size_t e = 0; e < estimators_.size(); ++e) {
      Tally& tally = (*tallies)[e];
      try {
        estimators_[e]->reset();
        double seconds = 0.0;
        for (int s = 0; s < n; ++s) {
          estimators_[e]->update(frames_[s], &outputs_[e]);
          seconds = outputs_[e].seconds;
        }
        tally.samples.emplace_back();
        scoreSample(t.contacts, outputs_[e], &tally.samples.back(), &used_);
        tally.seconds.push_back(seconds);
        tally.iterations.push_back(outputs_[e].iterations);
      } catch (const std::exception& ex) {
        tally.error = ex.what();
      }
    }
  }

  void runDynamic(Trial* trial, std::vector<Tally>* tallies) {
    const Trial& t = *trial;
    PlantConfig pc = sweepPlantConfig(sw_);
    pc.seed = trialSeed(sw_.seed, static_cast<std::uint64_t>(t.index)) ^ 0x5bd1e995ULL;
    for (Eigen::Index i = 0; i < t.q.size(); ++i)
      if (t.q[i] != 0.0) pc.posture[w_.robot.joints[w_.robot.jointOfCoordinate(i)].name] = t.q[i];
    pc.joint_friction = w_.plant_friction;
    pc.noise = w_.noise_config;
    pc.force_sensors = w_.layout.force_sensors;
    pc.imu_frame = w_.layout.imu_frame;
    const double hold_start = sw_.quiet + sw_.ramp, hold_end = hold_start + sw_.hold;
    for (const auto& c : t.contacts) {
      ExternalForce f;
      f.link = w_.robot.bodies[c.body].name;
      f.p_L = c.p_BC;
      f.f = c.f_W;
      f.start = sw_.quiet;
      f.ramp = sw_.ramp;
      f.end = hold_end + sw_.ramp + 1.0;
      pc.contacts.push_back(f);
    }
    // One settled plant per named posture, restarted for each trial on it (the same bits as a new
    // plant: Plant::restart); a random posture settles a plant of its own.
    std::unique_ptr<Plant> own;
    Plant* plant_ptr = nullptr;
    const double plant_c0 = threadCpuSeconds();
    if (t.posture != "random") {
      if (auto it = plants_.find(t.posture); it != plants_.end()) {
        it->second->restart(pc.seed, pc.contacts);
        plant_ptr = it->second.get();
      }
    }
    if (!plant_ptr) {
      own = std::make_unique<Plant>(w_.robot, pc);
      simulated_ += sw_.settle;
      plant_ptr = own.get();
      if (t.posture != "random" && plants_.size() < kMaxPlants)
        plant_ptr = plants_.emplace(t.posture, std::move(own)).first->second.get();
    }
    Plant& plant = *plant_ptr;
    plant_cpu_ += threadCpuSeconds() - plant_c0;
    PlantMotion motion;
    motion.start(plant);
    for (auto& e : estimators_) e->reset();
    std::vector<char> failed(estimators_.size(), 0);
    const int n = static_cast<int>(std::llround(hold_end * sw_.rate));
    SensorFrame frame;
    TruthFrame truth;
    double z0 = kNaN;
    for (int k = 0; k < n; ++k) {
      const double step_c0 = threadCpuSeconds();
      plant.step(&frame, &truth);
      plant_cpu_ += threadCpuSeconds() - step_c0;
      if (k == 0) z0 = truth.X_WB.translation().z();
      const bool scored = frame.t >= hold_start - 1e-9;
      if (scored) motion.sample(plant);
      for (size_t e = 0; e < estimators_.size(); ++e) {
        if (failed[e]) continue;
        Tally& tally = (*tallies)[e];
        try {
          estimators_[e]->update(frame, &outputs_[e]);
        } catch (const std::exception& ex) {
          tally.error = ex.what();
          failed[e] = 1;
          continue;
        }
        if (!scored) continue;
        tally.samples.emplace_back();
        scoreSample(t.contacts, outputs_[e], &tally.samples.back(), &used_);
        tally.seconds.push_back(outputs_[e].seconds);
        tally.iterations.push_back(outputs_[e].iterations);
      }
    }
    simulated_ += n / sw_.rate;
    trial->plant_tilt_deg = motion.max_tilt_rad * 180.0 / M_PI;
    trial->plant_lift_mm = 1e3 * motion.max_sole_lift_m;
    trial->plant_slip_mm = 1e3 * motion.max_sole_slip_m;
    if (std::abs(truth.X_WB.translation().z() - z0) > 0.05)
      throw std::runtime_error("the robot fell (its base moved " +
                               formatNumber(truth.X_WB.translation().z() - z0) + " m)");
  }

  void emit(const Trial& t, const std::vector<Tally>& tallies, std::vector<detail::SweepRow>* rows,
            std::vector<detail::SweepTiming>* timing) const {
    const auto base = [&](int c) {
      detail::SweepRow r;
      r.trial = t.index;
      r.robot = w_.robot.name;
      r.mode = sw_.mode == Sweep::Mode::kStatic ? "static" : "dynamic";
      r.count = t.count;
      r.contact = c;
      r.posture = t.posture;
      r.plant_tilt_deg = t.plant_tilt_deg;
      r.plant_lift_mm = t.plant_lift_mm;
      r.plant_slip_mm = t.plant_slip_mm;
      if (c < static_cast<int>(t.contacts.size())) {
        r.link = w_.robot.bodies[t.contacts[c].body].name;
        r.p_L = t.contacts[c].p_BC;
        r.f_W = t.contacts[c].f_W;
      }
      return r;
    };
    if (!t.invalid.empty()) {
      for (const auto& spec : sw_.estimators) {
        detail::SweepRow r = base(0);
        r.estimator = spec.name;
        r.force_error = r.point_error = kNaN;
        r.cause = "invalid_trial";
        r.note = cleanNote(t.invalid);
        rows->push_back(r);
      }
      return;
    }
    for (int c = 0; c < t.count; ++c)
      for (size_t e = 0; e < tallies.size(); ++e) {
        const Tally& tally = tallies[e];
        detail::SweepRow r = base(c);
        r.estimator = sw_.estimators[e].name;
        r.force_error = r.point_error = kNaN;
        if (!tally.error.empty()) {
          r.cause = "error";
          r.note = cleanNote(tally.error);
          rows->push_back(r);
          continue;
        }
        // The most frequent estimated link and cause over the scored samples; medians of errors.
        std::map<int, int> links;
        std::map<std::string, int> causes;
        std::vector<double> fe, pe;
        int isolated = 0, found = 0, identifiable = 0;
        for (const auto& s : tally.samples) {
          const Score& sc = s[c];
          ++links[sc.est_body];
          ++causes[sc.cause];
          if (std::isfinite(sc.force_error)) fe.push_back(sc.force_error);
          if (std::isfinite(sc.point_error)) pe.push_back(sc.point_error);
          isolated += sc.isolated, found += sc.found, identifiable += sc.identifiable;
        }
        const int ns = static_cast<int>(tally.samples.size());
        int best_link = -1, best_n = -1;
        for (const auto& [b, k] : links)
          if (k > best_n) best_link = b, best_n = k;
        std::string cause = "not_detected";
        int cause_n = -1;
        for (const auto& [name, k] : causes)
          if (k > cause_n) cause = name, cause_n = k;
        r.est_link = best_link >= 0 ? w_.robot.bodies[best_link].name : "";
        r.force_error = median(fe);
        r.point_error = median(pe);
        r.isolated = 2 * isolated > ns;
        r.found = 2 * found > ns;
        r.identifiable = 2 * identifiable > ns;
        r.cause = cause;
        std::vector<double> its(tally.iterations.begin(), tally.iterations.end());
        r.iterations = its.empty() ? 0 : static_cast<int>(std::llround(median(its)));
        rows->push_back(r);
      }
    for (size_t e = 0; e < tallies.size(); ++e)
      if (tallies[e].error.empty() && !tallies[e].seconds.empty())
        timing->push_back({t.index, sw_.estimators[e].name, median(tallies[e].seconds)});
  }

  struct FootWrench {
    Eigen::Isometry3d X_WS = Eigen::Isometry3d::Identity();
    Eigen::Vector3d f_W = Eigen::Vector3d::Zero(), tau_W = Eigen::Vector3d::Zero();
  };

  const World& w_;
  const Sweep& sw_;
  MultibodyWorkspace ws_;
  std::vector<std::unique_ptr<SweepEstimator>> estimators_;
  std::vector<SweepOutput> outputs_;
  int quiet_samples_ = 0;
  std::vector<Eigen::Isometry3d> poses_;
  std::vector<LineCrossing> crossings_;
  std::vector<AppliedWrench> wrenches_;
  std::vector<FootWrench> feet_, feet_contact_;
  Eigen::VectorXd nu_dot_, r1_;
  std::vector<SensorFrame> frames_;
  std::vector<char> used_;
  static constexpr size_t kMaxPlants = 16;
  std::map<std::string, std::unique_ptr<Plant>> plants_;  ///< settled, by named posture
  double simulated_ = 0.0;
  double plant_cpu_ = 0.0;
};

std::string hms(double s) {
  if (!std::isfinite(s) || s < 0) return "-";
  const long t = std::lround(s);
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return buf;
}

double cpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

}  // namespace

void registerSweepEstimator(const std::string& type, SweepEstimatorFactory factory) {
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  if (type.empty()) throw std::invalid_argument("registerSweepEstimator: empty type");
  if (!factory) throw std::invalid_argument("registerSweepEstimator: no factory for " + type);
  if (!registry().emplace(type, std::move(factory)).second)
    throw std::invalid_argument("registerSweepEstimator: '" + type + "' is already registered");
}

std::vector<std::string> sweepEstimatorTypes() {
  std::lock_guard<std::mutex> lock(g_registry_mutex);
  std::vector<std::string> types;
  for (const auto& [name, f] : registry()) types.push_back(name);
  return types;
}

std::unique_ptr<SweepEstimator> makeSweepEstimator(const SweepEstimatorSpec& spec,
                                                   const SweepEstimatorContext& context) {
  SweepEstimatorFactory factory;
  {
    std::lock_guard<std::mutex> lock(g_registry_mutex);
    const auto it = registry().find(spec.type);
    if (it == registry().end()) {
      std::string list;
      for (const auto& [name, f] : registry()) list += (list.empty() ? "" : ", ") + name;
      throw SweepError("estimator '" + spec.name + "': unknown type '" + spec.type +
                       "' (registered: " + list + ")");
    }
    factory = it->second;
  }
  try {
    return factory(spec, context);
  } catch (const SweepError&) {
    throw;
  } catch (const std::exception& e) {
    throw SweepError("estimator '" + spec.name + "' (line " + std::to_string(spec.line) +
                     "): " + e.what());
  }
}

SweepResult runSweepFile(const std::string& path, const SweepOptions& options) {
  return runSweep(parseSweepFile(path), options);
}

SweepResult runSweep(const Sweep& sweep, const SweepOptions& options) {
  if (options.out_dir.empty()) throw SweepError("no output folder given (--out)");
  if (options.jobs < 1 || options.jobs > 1024)
    throw SweepError("--jobs " + std::to_string(options.jobs) + ": expected 1 to 1024 jobs");
  if (options.shard.count < 1 || options.shard.index < 0 ||
      options.shard.index >= options.shard.count)
    throw SweepError("--shard " + std::to_string(options.shard.index) + "/" +
                     std::to_string(options.shard.count) + ": no such shard");
  const World world(sweep);
  const long long T = sweep.trials;
  const int first = static_cast<int>(T * options.shard.index / options.shard.count);
  int last = static_cast<int>(T * (options.shard.index + 1) / options.shard.count);
  const int planned = last - first;
  if (options.max_trials > 0) last = std::min(last, first + options.max_trials);
  const int n = last - first;
  std::vector<std::unique_ptr<Worker>> workers;
  const int jobs = std::max(1, std::min(options.jobs, std::max(1, n)));
  for (int j = 0; j < jobs; ++j)
    workers.push_back(std::make_unique<Worker>(world, sweep.estimators));

  struct Slot {
    std::vector<detail::SweepRow> rows;
    std::vector<detail::SweepTiming> timing;
    std::atomic<bool> done{false};
  };
  std::vector<Slot> slots(n);
  std::atomic<int> next{0}, finished{0};
  std::atomic<bool> stopped{false};
  const int chunk = sweep.mode == Sweep::Mode::kStatic ? 8 : 1;
  std::string fatal;
  std::mutex fatal_mutex;
  const auto t0 = std::chrono::steady_clock::now();
  const double c0 = cpuSeconds();
  std::vector<int> worker_trials(jobs, 0);
  std::vector<double> worker_cpu(jobs, 0.0);
  auto trials = [&](Worker* w, int j) {
    while (!stopped) {
      const int begin = next.fetch_add(chunk);
      if (begin >= n) return;
      for (int i = begin; i < std::min(n, begin + chunk); ++i) {
        if (options.stop && *options.stop) {
          stopped = true;
          return;
        }
        try {
          w->run(first + i, &slots[i].rows, &slots[i].timing);
        } catch (const std::exception& e) {
          // A trial that cannot be set up at all (the plant) is recorded as invalid.
          slots[i].rows.clear();
          slots[i].timing.clear();
          for (const auto& spec : sweep.estimators) {
            detail::SweepRow r;
            r.trial = first + i;
            r.count = w->countOf(first + i);
            r.robot = world.robot.name;
            r.mode = sweep.mode == Sweep::Mode::kStatic ? "static" : "dynamic";
            r.estimator = spec.name;
            r.force_error = r.point_error = kNaN;
            r.cause = "invalid_trial";
            r.note = cleanNote(e.what());
            slots[i].rows.push_back(r);
          }
        }
        slots[i].done = true;
        ++worker_trials[j];
        ++finished;
      }
    }
  };
  auto work = [&](Worker* w, int j) {
    const double c_start = threadCpuSeconds();
    trials(w, j);
    worker_cpu[j] = threadCpuSeconds() - c_start;
  };
  std::vector<std::thread> threads;
  for (int j = 1; j < jobs; ++j) threads.emplace_back(work, workers[j].get(), j);
  std::thread main_worker(work, workers[0].get(), 0);
  size_t width = 0;
  auto progress = [&](bool final_line) {
    if (!options.progress) return;
    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const int k = finished;
    const double rate = wall > 0 ? k / wall : 0.0;
    const int bar_w = 30;
    const int filled = n > 0 ? static_cast<int>(static_cast<long long>(bar_w) * k / n) : bar_w;
    char buf[256];
    std::snprintf(buf, sizeof(buf), "\rproprio sweep [%s%s] %d/%d trials  %.0f trials/s  left %s",
                  std::string(filled, '#').c_str(), std::string(bar_w - filled, '.').c_str(), k, n,
                  rate, rate > 0 ? hms((n - k) / rate).c_str() : "-");
    std::string line = buf;
    if (line.size() < width) line += std::string(width - line.size(), ' ');
    width = std::max(width, line.size());
    std::cerr << line << (final_line ? "\n" : "") << std::flush;
  };
  while (finished < n && !stopped) {
    progress(false);
    for (int i = 0; i < 10 && finished < n && !stopped; ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  main_worker.join();
  for (auto& t : threads) t.join();
  progress(true);
  (void)fatal_mutex;
  SweepResult result;
  result.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  result.cpu_seconds = cpuSeconds() - c0;
  result.trials_planned = planned;

  detail::SweepMeta meta;
  meta.file = sweep.file;
  meta.hash = detail::hashText(sweep.text);
  meta.robot_name = world.robot.name;
  meta.urdf = world.sc.robot.urdf;
  for (const auto& [k, v] : world.sc.robot.packages) meta.packages.emplace_back(k, v);
  meta.mode = sweep.mode == Sweep::Mode::kStatic ? "static" : "dynamic";
  meta.description = sweep.description;
  for (const auto& e : sweep.estimators) meta.estimators.push_back(e.name);
  meta.trials = sweep.trials;
  meta.shard = options.shard;
  meta.first = first;
  meta.last = first + planned;
  meta.force_min = sweep.force_min;
  meta.force_max = sweep.force_max;
  meta.jobs = jobs;
  std::vector<detail::SweepRow> rows;
  std::vector<detail::SweepTiming> timing;
  int done = 0;
  for (int i = 0; i < n; ++i) {
    if (!slots[i].done) continue;
    ++done;
    rows.insert(rows.end(), slots[i].rows.begin(), slots[i].rows.end());
    timing.insert(timing.end(), slots[i].timing.begin(), slots[i].timing.end());
    if (!meta.done.empty() && meta.done.back().second == first + i) {
      ++meta.done.back().second;
    } else {
      meta.done.emplace_back(first + i, first + i + 1);
    }
  }
  result.trials_done = done;
  result.complete = done == planned;
  meta.complete = result.complete;
  meta.wall_seconds = result.wall_seconds;
  meta.cpu_seconds = result.cpu_seconds;
  result.trials_per_second = result.cpu_seconds > 0 ? done / result.cpu_seconds : 0.0;
  if (sweep.mode == Sweep::Mode::kDynamic && result.cpu_seconds > 0)
    result.realtime_factor =
        done * (sweep.settle + sweep.quiet + sweep.ramp + sweep.hold) / result.cpu_seconds;
  for (const auto& w : workers) {
    result.plant_seconds += w->simulated();
    result.plant_cpu_seconds += w->plantCpu();
  }
  if (result.cpu_seconds > 0)
    result.plant_realtime_factor = result.plant_seconds / result.cpu_seconds;
  if (result.plant_cpu_seconds > 0)
    result.plant_own_realtime_factor = result.plant_seconds / result.plant_cpu_seconds;
  result.worker_trials = worker_trials;
  result.worker_cpu_seconds = worker_cpu;
  result.summary =
      detail::writeSweepOutputs(options.out_dir, meta, rows, timing, world.robot, options.plots);
  std::ostream& out = options.summary_stream ? *options.summary_stream : std::cout;
  char buf[300];
  std::snprintf(buf, sizeof(buf),
                "%s%d of %d trials (shard %d/%d) in %.2f s wall, %.2f s CPU with %d job(s): "
                "%.0f trials per CPU second, %.0f trials/s wall\n",
                result.complete ? "" : "PARTIAL: ", done, planned, options.shard.index,
                options.shard.count, result.wall_seconds, result.cpu_seconds, jobs,
                result.trials_per_second,
                result.wall_seconds > 0 ? done / result.wall_seconds : 0.0);
  std::string speed = buf;
  if (sweep.mode == Sweep::Mode::kDynamic) {
    std::snprintf(
        buf, sizeof(buf),
        "trials of %.2f s (settle to the end of the hold) at %.1fx real time per CPU "
        "second; the plants simulated %.1f s at %.1fx (one settling per named posture "
        "and job), %.1fx per CPU second spent in them (%.0f %% of the CPU)\n",
        sweep.settle + sweep.quiet + sweep.ramp + sweep.hold, result.realtime_factor,
        result.plant_seconds, result.plant_realtime_factor, result.plant_own_realtime_factor,
        result.cpu_seconds > 0 ? 100.0 * result.plant_cpu_seconds / result.cpu_seconds : 0.0);
    speed += buf;
  }
  if (jobs > 1) {
    speed += "per worker (trials, thread CPU s):";
    for (int j = 0; j < jobs; ++j) {
      std::snprintf(buf, sizeof(buf), " %d/%.2f", worker_trials[j], worker_cpu[j]);
      speed += buf;
    }
    speed += "\n";
  }
  out << result.summary << "\n" << speed << std::flush;
  return result;
}

}  // namespace proprio
