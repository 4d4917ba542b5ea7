// Faulty sensor streams (issue 11): a NaN or infinite channel, missing samples (short and long
// gaps), repeated and backwards time stamps, saturated channels. One plant run (realistic noise, a
// 30 N push held on the right elbow) gives the clean stream and the ground truth; each test breaks
// a copy of the stream and checks the status of the faulty sample, that no output is NaN, and that
// the force estimate is back to its accuracy within Observer::settlingTime() of the fault.

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "support/count_allocations.h"
#include "support/test_support.h"

namespace proprio {
namespace {

constexpr double kRate = 200.0;
constexpr int kFault = 400;  // the faults start at t = 2 s, 1.3 s into the steady push

struct Stream {
  RobotModel robot;
  SensorLayout layout;
  std::vector<SensorFrame> frames;
  std::vector<TruthFrame> truth;
};

// 3.5 s of the paper's arms-forward posture, realistic noise, a 30 N push on the right elbow from
// 0.5 s (0.2 s ramp) to the end.
const Stream& stream() {
  static const Stream s = [] {
    Stream out;
    out.robot = loadUrdf(test::ownModelUrdf());
    PlantConfig pc;
    pc.rate = kRate;
    pc.seed = 7;
    pc.noise = NoiseConfig::realistic();
    pc.posture = {{"r_hip_pitch", -0.3},
                  {"r_knee", 0.6},
                  {"r_ankle_pitch", -0.3},
                  {"l_hip_pitch", -0.3},
                  {"l_knee", 0.6},
                  {"l_ankle_pitch", -0.3},
                  {"r_shoulder_pitch", -0.5},
                  {"l_shoulder_pitch", -0.5},
                  {"r_elbow", -0.5},
                  {"l_elbow", -0.5}};
    ExternalForce push;
    push.link = "r_elbow_link";
    push.p_L = Eigen::Vector3d(0.0328, 0.0, -0.08);
    push.f = Eigen::Vector3d(-30.0, 0.0, 0.0);
    push.in_link_frame = true;
    push.start = 0.5;
    push.ramp = 0.2;
    pc.contacts = {push};
    Plant plant(out.robot, pc);
    out.layout = plant.layout();
    plant.run(3.5, &out.frames, &out.truth);
    return out;
  }();
  return s;
}

ObserverConfig config(ObserverConfig::Residual residual = ObserverConfig::Residual::kAcceleration) {
  ObserverConfig c;
  c.rate = kRate;
  c.residual = residual;
  c.isolation = ObserverConfig::Isolation::kRobust;
  c.selection = ObserverConfig::Selection::kPush;
  c.tare_time = 0.4;
  c.debounce = 0;
  return c;
}

bool finite(const Eigen::MatrixXd& m) { return m.allFinite(); }

// Every number the estimate carries is finite.
bool allFinite(const Estimate& e) {
  return std::isfinite(e.t) && finite(e.f_W) && finite(e.n_Bo_W) && finite(e.p_WL) &&
         finite(e.d_W) && finite(e.p_WC) && finite(e.p_BC) && std::isfinite(e.miss_distance) &&
         finite(e.residual);
}

double forceError(const Estimate& e, const TruthFrame& truth) {
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  for (const ContactTruth& c : truth.contacts) f += c.f_W;
  return (e.f_W - f).norm();
}

struct Replay {
  std::vector<Estimate> estimates;
  std::vector<int> source;  // index of the clean frame each input frame came from (-1: none)
};

Replay replay(const std::vector<SensorFrame>& frames, const std::vector<int>& source,
              const ObserverConfig& c) {
  Observer obs(stream().robot, stream().layout, c);
  Replay r;
  r.source = source;
  for (const SensorFrame& f : frames) {
    Estimate e = obs.update(f);
    r.estimates.push_back(e);
  }
  return r;
}

std::vector<int> identity(size_t n) {
  std::vector<int> s(n);
  for (size_t k = 0; k < n; ++k) s[k] = static_cast<int>(k);
  return s;
}

// The accuracy of the clean stream in the steady push (t >= 1.5 s): its worst force error.
double cleanAccuracy(const ObserverConfig& c) {
  const Replay r = replay(stream().frames, identity(stream().frames.size()), c);
  double worst = 0.0;
  for (size_t k = 0; k < r.estimates.size(); ++k)
    if (stream().frames[k].t >= 1.5)
      worst = std::max(worst, forceError(r.estimates[k], stream().truth[k]));
  return worst;
}

// Checks a faulty replay: no NaN anywhere, and from `recovered_from` (a time) on, every sample's
// force error within the clean stream's accuracy (plus 10 % for the noise of other samples).
// Also compares with the clean stream's estimates sample by sample: from `recovered_from` on they
// differ by less than `deviation` N.
void expectRecovered(const Replay& r, double recovered_from, double accuracy, const char* what,
                     const Replay* clean = nullptr, double deviation = 0.0) {
  double worst_after = 0.0, worst_deviation = 0.0;
  int nan_samples = 0;
  for (size_t k = 0; k < r.estimates.size(); ++k) {
    const Estimate& e = r.estimates[k];
    if (!allFinite(e)) ++nan_samples;
    if (r.source[k] < 0 || e.t < recovered_from) continue;
    worst_after = std::max(worst_after, forceError(e, stream().truth[r.source[k]]));
    if (clean)
      worst_deviation =
          std::max(worst_deviation, (e.f_W - clean->estimates[r.source[k]].f_W).norm());
  }
  std::printf(
      "%s: from %.3f s on, worst force error %.3f N (clean %.3f N), largest difference "
      "from the clean estimates %.3f N\n",
      what, recovered_from, worst_after, accuracy, worst_deviation);
  EXPECT_EQ(nan_samples, 0) << what;
  EXPECT_LE(worst_after, 1.1 * accuracy) << what;
  if (clean) {
    EXPECT_LE(worst_deviation, deviation) << what;
  }
}

TEST(ObserverFaults, SettlingTimeIsStated) {
  Observer acc(stream().robot, stream().layout, config());
  // Critically damped second order at 15 Hz: 5.83 / omega = 61.9 ms for the continuous filter;
  // the discrete one at 200 Hz is within 2 % of the step from 60 ms on (docs/sensors.md).
  EXPECT_NEAR(acc.settlingTime(), 5.834 / (2 * M_PI * 15.0), 0.0051);
  EXPECT_NEAR(acc.settlingTime(), 0.060, 1e-12);
  Observer mom(stream().robot, stream().layout, config(ObserverConfig::Residual::kMomentum));
  EXPECT_NEAR(mom.settlingTime(), std::log(50.0) / 50.0, 1e-12);
}

// A NaN or infinite channel: held at its last valid value, flagged with its channel.
void nonFiniteChannelIsHeldAndFlagged(ObserverConfig::Residual residual) {
  const Stream& s = stream();
  const ObserverConfig c = config(residual);
  const double accuracy = cleanAccuracy(c);
  const int nj = static_cast<int>(s.layout.joints.size());
  int elbow = 0;
  while (s.layout.joints[elbow] != "r_elbow") ++elbow;
  std::vector<SensorFrame> frames = s.frames;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  struct Bad {
    int sample, channel;
  };
  std::vector<Bad> bad;
  // 20 samples of a dead elbow torque, then single bad samples in other channels.
  for (int k = kFault; k < kFault + 20; ++k) {
    frames[k].tau[elbow] = nan;
    bad.push_back({k, 3 + 3 * elbow});
  }
  frames[kFault + 40].wrenches[1].f_S.z() = inf;
  bad.push_back({kFault + 40, 1 + 3 * nj + 6 + 2});
  frames[kFault + 60].imu.a_I.x() = -inf;
  bad.push_back({kFault + 60, 1 + 3 * nj + 12 + 7});
  frames[kFault + 80].imu.q_WI.coeffs().setZero();
  bad.push_back({kFault + 80, 1 + 3 * nj + 12});
  frames[kFault + 100].t = nan;
  bad.push_back({kFault + 100, 0});
  frames[kFault + 120].q[3] = nan;
  frames[kFault + 120].dq[3] = nan;  // two bad channels: the first is reported
  bad.push_back({kFault + 120, 1 + 3 * 3});

  const Replay r = replay(frames, identity(frames.size()), c);
  for (const Bad& b : bad) {
    const Estimate& e = r.estimates[b.sample];
    EXPECT_EQ(e.status, EstimateStatus::kInvalidInput) << b.sample;
    EXPECT_EQ(e.fault, InputFault::kInvalidValue) << b.sample;
    EXPECT_EQ(e.fault_channel, b.channel)
        << b.sample << ": " << sensorChannelName(s.layout, e.fault_channel);
    EXPECT_TRUE(e.detected) << "the push is still detected at " << b.sample;
  }
  EXPECT_EQ(sensorChannelName(s.layout, 3 + 3 * elbow), "tau_r_elbow");
  EXPECT_EQ(sensorChannelName(s.layout, 1 + 3 * nj + 6 + 2),
            s.layout.force_sensors[1].name + "_fz");
  EXPECT_EQ(sensorChannelName(s.layout, 1 + 3 * nj + 12 + 7), "imu_ax");
  EXPECT_EQ(r.estimates[kFault + 100].t, s.frames[kFault + 99].t + 1.0 / kRate);
  EXPECT_EQ(r.estimates[kFault - 1].faults, 0u);
  // A held channel is the previous sample's value, so the estimates never leave their accuracy:
  // checked from the first fault on.
  const Replay clean = replay(s.frames, identity(s.frames.size()), c);
  expectRecovered(r, s.frames[kFault].t, accuracy,
                  residual == ObserverConfig::Residual::kMomentum
                      ? "momentum, non-finite channels (held)"
                      : "acceleration, non-finite channels (held)",
                  &clean, 0.5);
}

TEST(ObserverFaults, NonFiniteChannelIsHeldAndFlagged) {
  for (auto residual :
       {ObserverConfig::Residual::kAcceleration, ObserverConfig::Residual::kMomentum})
    nonFiniteChannelIsHeldAndFlagged(residual);
}

// A first sample with a bad channel has nothing to hold: rejected, the next sample is the first.
TEST(ObserverFaults, BadFirstSampleIsRejected) {
  const Stream& s = stream();
  std::vector<SensorFrame> frames(s.frames.begin(), s.frames.begin() + 50);
  frames[0].dq[2] = std::numeric_limits<double>::quiet_NaN();
  Observer obs(s.robot, s.layout, config());
  const Estimate& e0 = obs.update(frames[0]);
  EXPECT_EQ(e0.status, EstimateStatus::kInvalidInput);
  EXPECT_EQ(e0.fault_channel, 2 + 3 * 2);
  EXPECT_FALSE(e0.detected);
  EXPECT_TRUE(allFinite(e0));
  for (size_t k = 1; k < frames.size(); ++k) {
    const Estimate& e = obs.update(frames[k]);
    EXPECT_EQ(e.faults, 0u) << k;  // sample 1 is the first: no gap from sample 0
    EXPECT_TRUE(allFinite(e));
  }
}

// Missing samples: up to max_bridged_gap the filters bridge the gap; above it they restart.
TEST(ObserverFaults, GapsAreBridgedOrRestartCleanly) {
  const Stream& s = stream();
  for (auto residual :
       {ObserverConfig::Residual::kAcceleration, ObserverConfig::Residual::kMomentum}) {
    const ObserverConfig c = config(residual);
    const double accuracy = cleanAccuracy(c);
    const double settling = Observer(s.robot, s.layout, c).settlingTime();
    const Replay clean = replay(s.frames, identity(s.frames.size()), c);
    for (int missing : {1, 4, 9, 60, 200}) {
      std::vector<SensorFrame> frames;
      std::vector<int> source;
      for (int k = 0; k < static_cast<int>(s.frames.size()); ++k) {
        if (k >= kFault && k < kFault + missing) continue;
        frames.push_back(s.frames[k]);
        source.push_back(k);
      }
      const Replay r = replay(frames, source, c);
      const Estimate& e = r.estimates[kFault];  // the first sample after the gap
      const bool bridged = (missing + 1) / kRate <= c.max_bridged_gap + 0.5 / kRate;
      EXPECT_EQ(e.status, EstimateStatus::kGap) << missing;
      EXPECT_EQ(e.fault, InputFault::kGap);
      EXPECT_EQ(e.fault_channel, 0);
      EXPECT_EQ(e.restarted, !bridged) << missing;
      EXPECT_EQ(r.estimates[kFault + 1].faults, 0u);
      char what[120];
      std::snprintf(what, sizeof what, "%s, %d missing samples (%s)",
                    residual == ObserverConfig::Residual::kMomentum ? "momentum" : "acceleration",
                    missing, bridged ? "bridged" : "restart");
      expectRecovered(r, e.t + settling, accuracy, what, &clean, 0.5);
    }
  }
}

// A repeated time stamp (the sample sent twice) and a slightly earlier one (out of order) are
// dropped: the estimate holds, and every later estimate is the clean stream's.
TEST(ObserverFaults, RepeatedAndBackwardStampsAreDropped) {
  const Stream& s = stream();
  const ObserverConfig c = config();
  const Replay clean = replay(s.frames, identity(s.frames.size()), c);
  std::vector<SensorFrame> frames;
  std::vector<int> source;
  for (int k = 0; k < static_cast<int>(s.frames.size()); ++k) {
    frames.push_back(s.frames[k]);
    source.push_back(k);
    if (k == kFault) {
      frames.push_back(s.frames[k]);  // repeated
      source.push_back(-1);
    }
    if (k == kFault + 10) {
      frames.push_back(s.frames[k - 3]);  // backwards by 3 samples
      source.push_back(-1);
    }
  }
  const Replay r = replay(frames, source, c);
  const Estimate& repeated = r.estimates[kFault + 1];
  EXPECT_EQ(repeated.status, EstimateStatus::kBadTimestamp);
  EXPECT_EQ(repeated.fault, InputFault::kRepeatedTime);
  EXPECT_EQ(repeated.f_W, clean.estimates[kFault].f_W);  // held
  const Estimate& backward = r.estimates[kFault + 12];
  EXPECT_EQ(backward.status, EstimateStatus::kBadTimestamp);
  EXPECT_EQ(backward.fault, InputFault::kBackwardTime);
  EXPECT_EQ(backward.t, s.frames[kFault + 7].t);
  EXPECT_FALSE(backward.restarted);
  EXPECT_EQ(backward.f_W, clean.estimates[kFault + 10].f_W);
  int nan_samples = 0, differing = 0;
  for (size_t k = 0; k < r.estimates.size(); ++k) {
    nan_samples += !allFinite(r.estimates[k]);
    if (source[k] >= 0)
      differing += r.estimates[k].f_W != clean.estimates[source[k]].f_W ||
                   r.estimates[k].body != clean.estimates[source[k]].body;
  }
  EXPECT_EQ(nan_samples, 0);
  EXPECT_EQ(differing, 0) << "a dropped sample must leave no trace";
}

// The clock jumps back by more than max_bridged_gap (the logger restarted): restart at once.
TEST(ObserverFaults, ClockRestartRestartsTheFilters) {
  const Stream& s = stream();
  const ObserverConfig c = config();
  const double accuracy = cleanAccuracy(c);
  std::vector<SensorFrame> frames = s.frames;
  for (size_t k = kFault; k < frames.size(); ++k) frames[k].t -= 1.0;  // back by 1 s
  const Replay r = replay(frames, identity(frames.size()), c);
  const Estimate& e = r.estimates[kFault];
  EXPECT_EQ(e.status, EstimateStatus::kBadTimestamp);
  EXPECT_EQ(e.fault, InputFault::kBackwardTime);
  EXPECT_TRUE(e.restarted);
  EXPECT_EQ(r.estimates[kFault + 1].faults, 0u);
  const double settling = Observer(s.robot, s.layout, c).settlingTime();
  // Times went back by 1 s: recovery is checked on the shifted clock.
  double worst = 0.0;
  for (size_t k = kFault; k < r.estimates.size(); ++k) {
    EXPECT_TRUE(allFinite(r.estimates[k]));
    if (r.estimates[k].t >= e.t + settling)
      worst = std::max(worst, forceError(r.estimates[k], s.truth[k]));
  }
  std::printf("clock restart: worst force error after %.3f s: %.3f N (clean %.3f N)\n", settling,
              worst, accuracy);
  EXPECT_LE(worst, 1.1 * accuracy);
}

// Saturated channels: a torque at its URDF effort limit leaves that joint's row out of the
// isolation and the line; a force/torque sensor at its range leaves the sample unisolated.
TEST(ObserverFaults, SaturatedChannelsAreNotTrusted) {
  const Stream& s = stream();
  int elbow = 0;
  while (s.layout.joints[elbow] != "r_elbow") ++elbow;
  const double effort = s.robot.joints[s.robot.jointIndex("r_elbow")].effort;
  ASSERT_TRUE(std::isfinite(effort));
  ObserverConfig c = config();
  c.ft_force_range = 400.0;
  const Replay clean = replay(s.frames, identity(s.frames.size()), c);
  ASSERT_EQ(clean.estimates[kFault].status, EstimateStatus::kContact);
  ASSERT_EQ(clean.estimates[kFault].faults, 0u);

  std::vector<SensorFrame> frames = s.frames;
  frames[kFault].tau[elbow] = effort;
  frames[kFault + 20].wrenches[0].f_S.z() = 400.0;
  const Replay r = replay(frames, identity(frames.size()), c);
  const Estimate& t = r.estimates[kFault];
  EXPECT_EQ(t.status, EstimateStatus::kSaturated);
  EXPECT_EQ(t.fault, InputFault::kSaturated);
  EXPECT_EQ(sensorChannelName(s.layout, t.fault_channel), "tau_r_elbow");
  EXPECT_TRUE(t.detected);
  EXPECT_GE(t.body, 0);
  // The clean search ends at the elbow joint's excess torque; with the elbow's reading not
  // trusted it cannot.
  const int elbow_body = s.robot.joints[s.robot.jointIndex("r_elbow")].child_body;
  EXPECT_EQ(clean.estimates[kFault].searched_body, elbow_body);
  EXPECT_NE(t.searched_body, elbow_body);
  EXPECT_TRUE(allFinite(t));

  const Estimate& w = r.estimates[kFault + 20];
  EXPECT_EQ(w.status, EstimateStatus::kSaturated);
  EXPECT_EQ(sensorChannelName(s.layout, w.fault_channel), s.layout.force_sensors[0].name + "_fz");
  EXPECT_TRUE(w.detected);
  EXPECT_EQ(w.body, -1) << "a saturated wrench corrupts every row: no isolation";
  EXPECT_FALSE(w.line_determined);
  EXPECT_TRUE(allFinite(w));
  EXPECT_EQ(r.estimates[kFault + 21].status, EstimateStatus::kContact);
}

// The fault paths keep the per-sample path allocation-free.
TEST(ObserverFaults, FaultPathsDoNotAllocate) {
  const Stream& s = stream();
  ObserverConfig c = config();
  c.ft_force_range = 400.0;
  Observer obs(s.robot, s.layout, c);
  std::vector<SensorFrame> frames(s.frames.begin(), s.frames.begin() + 600);
  frames[300].tau[1] = std::numeric_limits<double>::quiet_NaN();
  frames[310].wrenches[0].f_S.z() = 400.0;
  frames[320].t = frames[319].t;                                     // repeated
  frames[330].t = frames[328].t;                                     // backwards
  for (size_t k = 340; k < frames.size(); ++k) frames[k].t += 0.02;  // bridged gap
  for (size_t k = 400; k < frames.size(); ++k) frames[k].t += 0.5;   // restart
  for (size_t k = 500; k < frames.size(); ++k) frames[k].t -= 2.0;   // clock restart
  for (int k = 0; k < 250; ++k) obs.update(frames[k]);
  g_allocations = 0;
  g_count_allocations = true;
  std::uint32_t seen = 0;
  for (size_t k = 250; k < frames.size(); ++k) seen |= obs.update(frames[k]).faults;
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
  for (InputFault f : {InputFault::kInvalidValue, InputFault::kRepeatedTime,
                       InputFault::kBackwardTime, InputFault::kGap, InputFault::kSaturated})
    EXPECT_TRUE(seen & faultBit(f)) << toString(f);
}

}  // namespace
}  // namespace proprio
