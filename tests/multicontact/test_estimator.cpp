// The multi-contact estimator's contract: configuration errors, a failing solver (the fallback,
// never a NaN), no heap allocation per sample after construction (with an allocation-free test
// solver, so that only the estimator and the observer are counted), reset.

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include "gauss_newton_solver.h"
#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/multicontact/estimator.h"
#include "proprio/solvers/registry.h"
#include "support/count_allocations.h"
#include "support/test_support.h"

namespace proprio {
namespace {

using test::ownRobot;

ExternalForce push(const std::string& link, const Eigen::Vector3d& dir_L,
                   const Eigen::Vector3d& frac, double start) {
  const RobotModel& robot = ownRobot();
  Eigen::Vector3d p, n;
  test::surfacePoint(robot, robot.bodyIndex(link), dir_L, frac, &p, &n);
  ExternalForce f;
  f.link = link;
  f.p_L = p;
  f.f = -25.0 * n + 8.0 * n.unitOrthogonal();
  f.in_link_frame = true;
  f.start = start;
  f.ramp = 0.2;
  return f;
}

// 1.5 s of a welded robot, noise-free, both elbows pushed from 0.2 s.
struct Stream {
  SensorLayout layout;
  std::vector<SensorFrame> frames;
  std::vector<TruthFrame> truth;
};

const Stream& twoElbows() {
  static const Stream s = [] {
    PlantConfig pc;
    pc.noise = NoiseConfig::none();
    pc.feet = PlantConfig::Feet::kWelded;
    pc.contacts = {push("l_elbow_link", {-1, 0, 0}, {-1, 0, -0.6}, 0.2),
                   push("r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, 0.2)};
    Plant plant(ownRobot(), pc);
    Stream out;
    out.layout = plant.layout();
    plant.run(1.5, &out.frames, &out.truth);
    return out;
  }();
  return s;
}

ObserverConfig exactObserver() {
  ObserverConfig oc;
  oc.isolation = ObserverConfig::Isolation::kRobust;
  oc.selection = ObserverConfig::Selection::kPush;
  oc.joint_threshold = 0.05;
  oc.filter_cutoff = 40.0;
  return oc;
}

TEST(MultiContactEstimator, RefusesBadConfigurations) {
  const Stream& s = twoElbows();
  Observer obs(ownRobot(), s.layout, exactObserver());
  mc::MultiContactConfig c;
  EXPECT_THROW(mc::MultiContactEstimator(obs, c, nullptr), std::invalid_argument);
  for (int bad : {0, -1, mc::kMaxContacts + 1}) {
    c.max_contacts = bad;
    try {
      mc::MultiContactEstimator est(obs, c, std::make_unique<test::GaussNewtonSolver>());
      ADD_FAILURE() << "max_contacts " << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("max_contacts"), std::string::npos) << e.what();
    }
  }
  c = mc::MultiContactConfig();
  c.rank_tolerance = 0.0;
  EXPECT_THROW(mc::MultiContactEstimator(obs, c, std::make_unique<test::GaussNewtonSolver>()),
               std::invalid_argument);
  c = mc::MultiContactConfig();
  c.mu = -1.0;
  EXPECT_THROW(mc::MultiContactEstimator(obs, c, std::make_unique<test::GaussNewtonSolver>()),
               std::invalid_argument);
  // An option the solver does not know is refused when the estimator is built.
  c = mc::MultiContactConfig();
  c.solver.extra["no_such_option"] = "1";
  EXPECT_THROW(mc::MultiContactEstimator(obs, c, solvers::makeSolver("ceres")),
               std::invalid_argument);
}

// A residual of the wrong size or with a NaN is rejected, not processed.
TEST(MultiContactEstimator, RejectsABadResidual) {
  const Stream& s = twoElbows();
  Observer obs(ownRobot(), s.layout, exactObserver());
  mc::MultiContactEstimator est(obs, {}, std::make_unique<test::GaussNewtonSolver>());
  Estimate e = obs.update(s.frames.back());
  e.residual[7] = std::nan("");
  EXPECT_EQ(est.update(e).status, mc::MultiStatus::kInputRejected);
  EXPECT_EQ(est.update(e).count, 0);
  e.residual.resize(3);
  EXPECT_EQ(est.update(e).status, mc::MultiStatus::kInputRejected);
}

// A solver that fails on every sample (and writes a NaN): every sample with contacts falls back
// to the linear guess, nothing is NaN, and the guess still finds both elbows.
TEST(MultiContactEstimator, FailingSolverFallsBackToTheLinearGuess) {
  const Stream& s = twoElbows();
  Observer obs(ownRobot(), s.layout, exactObserver());
  mc::MultiContactEstimator est(obs, {}, std::make_unique<test::FailingSolver>());
  int steady = 0, fallback = 0, both = 0, finite = 0;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    const mc::MultiEstimate& m = est.update(obs.update(s.frames[i]));
    bool ok = std::isfinite(m.leftover_norm);
    for (const mc::ContactEstimate& c : m.contacts)
      ok = ok && c.f_W.allFinite() && c.p_WC.allFinite() && c.p_BC.allFinite() && c.n_W.allFinite();
    finite += ok;
    if (s.truth[i].t < 0.7) continue;
    ++steady;
    fallback += m.status == mc::MultiStatus::kFallback;
    bool l = false, r = false;
    for (const mc::ContactEstimate& c : m.contacts) {
      l = l || c.body == s.truth[i].contacts[0].body;
      r = r || c.body == s.truth[i].contacts[1].body;
    }
    both += l && r;
  }
  std::printf("failing solver: %d steady samples, %d fallback, both elbows on %d\n", steady,
              fallback, both);
  EXPECT_EQ(finite, static_cast<int>(s.frames.size()));
  EXPECT_EQ(fallback, steady);
  EXPECT_GE(both, 0.95 * steady);
}

// No heap allocation per sample once the contacts are tracked: observer and estimator together,
// with the allocation-free test solver (Ceres and Ipopt allocate inside their own libraries).
TEST(MultiContactEstimator, UpdateDoesNotAllocate) {
  const Stream& s = twoElbows();
  Observer obs(ownRobot(), s.layout, exactObserver());
  mc::MultiContactEstimator est(obs, {}, std::make_unique<test::GaussNewtonSolver>());
  const size_t warm = s.frames.size() - 100;
  for (size_t i = 0; i < warm; ++i) est.update(obs.update(s.frames[i]));
  g_allocations = 0;
  g_count_allocations = true;
  int two = 0;
  for (size_t i = warm; i < s.frames.size(); ++i)
    two += est.update(obs.update(s.frames[i])).count == 2;
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_EQ(two, 100);
}

// Arrivals and departures take the paths a steady sample does not (a weak contact kept for the
// next sample, a candidate beside its ancestor, a contact moved up its chain, growth and pruning):
// after one pass over the stream has set every shape up, a second pass (after reset()) allocates
// nothing in the estimator either.
TEST(MultiContactEstimator, ArrivalsAndDeparturesDoNotAllocate) {
  PlantConfig pc;
  pc.noise = NoiseConfig::none();
  pc.feet = PlantConfig::Feet::kWelded;
  pc.contacts = {push("l_elbow_link", {-1, 0, 0}, {-1, 0, -0.6}, 0.1),
                 push("r_elbow_link", {1, 0, 0}, {1, 0, -0.6}, 0.4),
                 push("head_link", {1, 0, 0}, {1, 0, 0.3}, 0.7)};
  pc.contacts[0].end = 1.3;
  pc.contacts[1].end = 1.0;
  pc.contacts[2].end = 1.2;
  Plant plant(ownRobot(), pc);
  std::vector<SensorFrame> frames;
  plant.run(1.6, &frames, nullptr);
  Observer obs(ownRobot(), plant.layout(), exactObserver());
  mc::MultiContactEstimator est(obs, {}, std::make_unique<test::GaussNewtonSolver>());
  for (const SensorFrame& f : frames) est.update(obs.update(f));
  est.reset();
  obs.reset();
  g_allocations = 0;
  int changes = 0, most = 0, last = 0;
  for (const SensorFrame& f : frames) {
    const Estimate& e = obs.update(f);
    g_count_allocations = true;
    const int count = est.update(e).count;
    g_count_allocations = false;
    changes += count != last;
    most = std::max(most, count);
    last = count;
  }
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_EQ(most, 3);
  EXPECT_GE(changes, 6);  // three arrivals, three departures
}

// Ids are stable while contacts last and restart after reset().
TEST(MultiContactEstimator, StableIdsAndReset) {
  const Stream& s = twoElbows();
  Observer obs(ownRobot(), s.layout, exactObserver());
  mc::MultiContactEstimator est(obs, {}, std::make_unique<test::GaussNewtonSolver>());
  std::vector<int> first_ids;
  int changes = 0;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    const mc::MultiEstimate& m = est.update(obs.update(s.frames[i]));
    if (s.truth[i].t < 0.7) continue;
    std::vector<int> ids;
    for (const mc::ContactEstimate& c : m.contacts) ids.push_back(c.id);
    std::sort(ids.begin(), ids.end());
    if (first_ids.empty()) first_ids = ids;
    changes += ids != first_ids;
  }
  EXPECT_EQ(first_ids.size(), 2u);
  EXPECT_EQ(changes, 0);
  // The same stream after reset() gives the same ids (they restart).
  est.reset();
  obs.reset();
  std::vector<int> again;
  for (size_t i = 0; i < s.frames.size(); ++i) {
    const mc::MultiEstimate& m = est.update(obs.update(s.frames[i]));
    if (i + 1 < s.frames.size()) continue;
    for (const mc::ContactEstimate& c : m.contacts) again.push_back(c.id);
  }
  std::sort(again.begin(), again.end());
  EXPECT_EQ(again, first_ids);
}

// The stream's faults (issue 11), on the two-elbow stream: the observer's Estimate::faults come
// through, a dropped sample is held and leaves no trace, a saturated torque reading's row is not
// used, a saturated force/torque reading rejects its sample and keeps the tracks.
std::vector<mc::MultiEstimate> runEstimator(const std::vector<SensorFrame>& frames,
                                            const ObserverConfig& oc) {
  Observer obs(ownRobot(), twoElbows().layout, oc);
  mc::MultiContactEstimator est(obs, {}, std::make_unique<test::GaussNewtonSolver>());
  std::vector<mc::MultiEstimate> out;
  for (const SensorFrame& f : frames) out.push_back(est.update(obs.update(f)));
  return out;
}

bool sameContacts(const mc::MultiEstimate& a, const mc::MultiEstimate& b) {
  if (a.count != b.count || a.detected != b.detected) return false;
  for (int k = 0; k < a.count; ++k)
    if (a.contacts[k].id != b.contacts[k].id || a.contacts[k].body != b.contacts[k].body ||
        a.contacts[k].f_W != b.contacts[k].f_W || a.contacts[k].p_BC != b.contacts[k].p_BC)
      return false;
  return true;
}

bool allFinite(const mc::MultiEstimate& m) {
  bool ok = std::isfinite(m.leftover_norm);
  for (const mc::ContactEstimate& c : m.contacts)
    ok = ok && c.f_W.allFinite() && c.p_WC.allFinite() && c.p_BC.allFinite() && c.n_W.allFinite();
  return ok;
}

TEST(MultiContactEstimator, DroppedSamplesAreHeldAndLeaveNoTrace) {
  const Stream& s = twoElbows();
  const std::vector<mc::MultiEstimate> clean = runEstimator(s.frames, exactObserver());
  std::vector<SensorFrame> frames;
  std::vector<int> source;
  for (int k = 0; k < static_cast<int>(s.frames.size()); ++k) {
    frames.push_back(s.frames[k]);
    source.push_back(k);
    if (k == 150) {
      frames.push_back(s.frames[k]);  // repeated
      source.push_back(-1);
    }
    if (k == 200) {
      frames.push_back(s.frames[k - 3]);  // backwards by 3 samples
      source.push_back(-1);
    }
  }
  const std::vector<mc::MultiEstimate> r = runEstimator(frames, exactObserver());
  const mc::MultiEstimate& repeated = r[151];
  EXPECT_EQ(repeated.status, mc::MultiStatus::kHeld);
  EXPECT_TRUE(repeated.faults & faultBit(InputFault::kRepeatedTime));
  ASSERT_EQ(clean[150].count, 2);
  EXPECT_TRUE(sameContacts(repeated, clean[150]));
  const mc::MultiEstimate& backward = r[202];
  EXPECT_EQ(backward.status, mc::MultiStatus::kHeld);
  EXPECT_TRUE(backward.faults & faultBit(InputFault::kBackwardTime));
  EXPECT_TRUE(sameContacts(backward, clean[200]));
  int differing = 0;
  for (size_t k = 0; k < r.size(); ++k)
    if (source[k] >= 0) differing += !sameContacts(r[k], clean[source[k]]) || r[k].faults != 0;
  EXPECT_EQ(differing, 0) << "a dropped sample must leave no trace";
}

// A held non-finite channel, a bridged gap and a restart (a gap over max_bridged_gap): no NaN, and
// from the observer's settling time after each on, the contacts of the stream without the fault.
TEST(MultiContactEstimator, NonFiniteChannelsAndGapsRecoverWithinTheSettlingTime) {
  const Stream& s = twoElbows();
  const ObserverConfig oc = exactObserver();
  const double settling = Observer(ownRobot(), s.layout, oc).settlingTime();
  const std::vector<mc::MultiEstimate> clean = runEstimator(s.frames, oc);
  int elbow = 0;
  while (s.layout.joints[elbow] != "r_elbow") ++elbow;
  std::vector<SensorFrame> frames;
  std::vector<int> source;
  for (int k = 0; k < static_cast<int>(s.frames.size()); ++k) {
    if ((k >= 160 && k < 164) || (k >= 200 && k < 220)) continue;  // 4 lost: bridged; 20: restart
    frames.push_back(s.frames[k]);
    source.push_back(k);
    if (k >= 120 && k < 125) frames.back().tau[elbow] = std::nan("");
  }
  const std::vector<mc::MultiEstimate> r = runEstimator(frames, oc);
  const auto index = [&](int k) {
    return static_cast<int>(std::find(source.begin(), source.end(), k) - source.begin());
  };
  EXPECT_TRUE(r[index(120)].faults & faultBit(InputFault::kInvalidValue));
  EXPECT_TRUE(r[index(164)].faults & faultBit(InputFault::kGap));
  EXPECT_TRUE(r[index(220)].faults & faultBit(InputFault::kGap));
  double worst = 0.0;
  int nan = 0, checked = 0, wrong = 0;
  for (size_t i = 0; i < r.size(); ++i) {
    nan += !allFinite(r[i]);
    const double t = r[i].t;
    const bool settled = (t < s.frames[120].t || t >= s.frames[124].t + settling) &&
                         (t < s.frames[164].t || t >= s.frames[164].t + settling) &&
                         (t < s.frames[220].t || t >= s.frames[220].t + settling);
    if (!settled || t < 0.7) continue;
    ++checked;
    const mc::MultiEstimate& c = clean[source[i]];
    if (r[i].count != c.count) {
      ++wrong;
      continue;
    }
    for (int k = 0; k < c.count; ++k) {
      wrong += r[i].contacts[k].body != c.contacts[k].body;
      worst = std::max(worst, (r[i].contacts[k].f_W - c.contacts[k].f_W).norm());
    }
  }
  std::printf(
      "non-finite channel, bridged gap, restart: settling %.3f s, %d samples checked, "
      "largest force difference from the clean stream %.4f N\n",
      settling, checked, worst);
  EXPECT_EQ(nan, 0);
  EXPECT_GT(checked, 100);
  EXPECT_EQ(wrong, 0);
  EXPECT_LT(worst, 0.5);
}

TEST(MultiContactEstimator, SaturatedTorqueRowIsNotUsed) {
  const Stream& s = twoElbows();
  int elbow = 0;
  while (s.layout.joints[elbow] != "r_elbow") ++elbow;
  const double effort = ownRobot().joints[ownRobot().jointIndex("r_elbow")].effort;
  ASSERT_TRUE(std::isfinite(effort));
  const int k = 250;  // both elbows pushed, steady
  // The same sample read at +effort and at -effort: with the row left out the estimates and what
  // they leave of the residual are the same; with the check off (the reading trusted) they are not.
  const auto at = [&](double tau, bool check) {
    std::vector<SensorFrame> frames(s.frames.begin(), s.frames.begin() + k + 1);
    frames[k].tau[elbow] = tau;
    ObserverConfig oc = exactObserver();
    oc.effort_saturation = check;
    return runEstimator(frames, oc).back();
  };
  const mc::MultiEstimate up = at(effort, true), down = at(-effort, true);
  EXPECT_TRUE(up.faults & faultBit(InputFault::kSaturated));
  EXPECT_GT(up.count, 0);
  EXPECT_TRUE(allFinite(up));
  EXPECT_TRUE(allFinite(down));
  ASSERT_EQ(up.count, down.count);
  for (int c = 0; c < up.count; ++c) {
    EXPECT_EQ(up.contacts[c].body, down.contacts[c].body) << c;
    EXPECT_EQ(up.contacts[c].f_W, down.contacts[c].f_W) << c;
  }
  EXPECT_EQ(up.leftover_norm, down.leftover_norm);
  // Trusted, the reading is in the fit: what it leaves differs (the test solver falls back to
  // the previous sample's contacts on this spike, so the contacts themselves do not tell).
  const mc::MultiEstimate up_trusted = at(effort, false), down_trusted = at(-effort, false);
  EXPECT_EQ(up_trusted.faults, 0u);
  EXPECT_NE(up_trusted.leftover_norm, down_trusted.leftover_norm)
      << "the reading matters when trusted";
  // The next sample uses the row again.
  std::vector<SensorFrame> frames = s.frames;
  frames[k].tau[elbow] = effort;
  const std::vector<mc::MultiEstimate> r = runEstimator(frames, exactObserver());
  EXPECT_EQ(r[k + 1].faults, 0u);
  EXPECT_GT(r[k + 1].count, 0);
}

TEST(MultiContactEstimator, SaturatedWrenchRejectsTheSampleAndKeepsTheTracks) {
  const Stream& s = twoElbows();
  ObserverConfig oc = exactObserver();
  oc.ft_force_range = 400.0;
  const std::vector<mc::MultiEstimate> clean = runEstimator(s.frames, oc);
  const int k = 250;
  ASSERT_EQ(clean[k].count, 2);
  ASSERT_EQ(clean[k].faults, 0u);
  std::vector<SensorFrame> frames = s.frames;
  frames[k].wrenches[0].f_S.z() = 400.0;
  const std::vector<mc::MultiEstimate> r = runEstimator(frames, oc);
  EXPECT_EQ(r[k].status, mc::MultiStatus::kInputRejected);
  EXPECT_TRUE(r[k].faults & faultBit(InputFault::kSaturated));
  EXPECT_EQ(r[k].count, 0);
  EXPECT_FALSE(r[k].detected);
  std::vector<int> ids_before, ids_after;
  for (const mc::ContactEstimate& c : r[k - 1].contacts) ids_before.push_back(c.id);
  for (const mc::ContactEstimate& c : r[k + 1].contacts) ids_after.push_back(c.id);
  std::sort(ids_before.begin(), ids_before.end());
  std::sort(ids_after.begin(), ids_after.end());
  EXPECT_EQ(ids_after, ids_before) << "the tracked contacts carry on after the rejected sample";
  int nan = 0;
  for (const mc::MultiEstimate& m : r) nan += !allFinite(m);
  EXPECT_EQ(nan, 0);
}

}  // namespace
}  // namespace proprio
