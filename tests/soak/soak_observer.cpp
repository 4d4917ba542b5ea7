// Soak (issue 11): one hour of simulated time at 200 Hz (720,000 samples) on the project's
// humanoid with the realistic sensor preset (biases walking, force/torque offsets drifting) and
// a seeded random push on an arm every few seconds. Checks: no NaN in any estimate; the peak
// resident set (VmHWM, /proc/self/status) grows by less than 5 MB after the first minute; the
// per-contact accuracy (force error, link, contact point) of the last ten minutes matches the
// first ten. A ctest labelled `soak` (not part of the default suite's budget):
//   ctest --test-dir build -L soak --output-on-failure
// PROPRIO_SOAK_SECONDS shortens the run for a local check (the accuracy windows shrink with it).

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>
#include <vector>

// gcc defines __SANITIZE_ADDRESS__ under -fsanitize=address; clang 14 answers __has_feature.
#if defined(__SANITIZE_ADDRESS__)
#define PROPRIO_SOAK_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define PROPRIO_SOAK_UNDER_ASAN 1
#endif
#endif
#ifndef PROPRIO_SOAK_UNDER_ASAN
#define PROPRIO_SOAK_UNDER_ASAN 0
#endif

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/postures.h"
#include "support/test_support.h"

namespace proprio {
namespace {

// kB of a /proc/self/status field (VmRSS, VmHWM).
long statusKb(const char* field) {
  std::ifstream in("/proc/self/status");
  for (std::string line; std::getline(in, line);)
    if (line.rfind(field, 0) == 0) return std::atol(line.c_str() + std::string(field).size() + 1);
  return -1;
}

double median(std::vector<double> v) {
  if (v.empty()) return NAN;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

// Accuracy over the steady part of the pushes in one time window.
struct Window {
  double from = 0, to = 0;
  std::vector<double> force_error, point_error;
  long samples = 0, link_correct = 0, detected = 0;
  void reserve(size_t n) {
    force_error.reserve(n);
    point_error.reserve(n);
  }
};

TEST(Soak, OneHourOfPushesWithRealisticSensors) {
  const double duration =
      std::getenv("PROPRIO_SOAK_SECONDS") ? std::atof(std::getenv("PROPRIO_SOAK_SECONDS")) : 3600;
  const double window = std::min(600.0, duration / 6.0);
  const RobotModel robot = loadUrdf(test::ownModelUrdf());
  PlantConfig pc;
  pc.seed = 2026;
  pc.noise = NoiseConfig::realistic();
  pc.posture = paperPosture(robot);
  // A push every 4 to 6 s (seeded): 1.5 s long, 0.25 s ramps, 20 to 35 N normal to the front of
  // an elbow or upper-arm link (the points of paper_hrp4_arms.yaml).
  struct Site {
    const char* link;
    Eigen::Vector3d p_L;
  };
  const std::vector<Site> sites{{"r_elbow_link", {0.0328, 0.0, -0.08}},
                                {"l_elbow_link", {0.0328, 0.0, -0.08}},
                                {"r_shoulder_yaw_link", {0.0389, 0.0, -0.10}},
                                {"l_shoulder_yaw_link", {0.0389, 0.0, -0.10}}};
  std::mt19937_64 rng(pc.seed);
  std::uniform_real_distribution<double> gap(2.5, 4.5), magnitude(20.0, 35.0);
  std::uniform_int_distribution<int> site(0, static_cast<int>(sites.size()) - 1);
  for (double t = 2.0 + gap(rng); t + 1.5 < duration; t += 1.5 + gap(rng)) {
    const Site& s = sites[site(rng)];
    ExternalForce f;
    f.link = s.link;
    f.p_L = s.p_L;
    f.f = Eigen::Vector3d(-magnitude(rng), 0.0, 0.0);
    f.in_link_frame = true;
    f.start = t;
    f.end = t + 1.5;
    f.ramp = 0.25;
    pc.contacts.push_back(f);
  }
  Plant plant(robot, pc);
  ObserverConfig oc;
  oc.rate = pc.rate;
  oc.isolation = ObserverConfig::Isolation::kRobust;
  oc.selection = ObserverConfig::Selection::kPush;
  oc.release_ratio = 0.8;
  oc.debounce = 2;
  oc.joint_threshold = 0.8;
  oc.tare_time = 1.0;
  Observer observer(robot, plant.layout(), oc);

  Window first, last;
  first.from = 0.0;
  first.to = window;
  last.from = duration - window;
  last.to = duration;
  first.reserve(static_cast<size_t>(window * pc.rate));
  last.reserve(static_cast<size_t>(window * pc.rate));
  std::vector<long> rss_per_minute;
  rss_per_minute.reserve(static_cast<size_t>(duration / 60.0) + 2);
  long hwm_after_first_minute = -1;
  long nan_samples = 0, samples = 0;
  SensorFrame frame;
  TruthFrame truth;
  const auto begin = std::chrono::steady_clock::now();
  const long n = std::lround(duration * pc.rate);
  for (long k = 0; k < n; ++k) {
    plant.step(&frame, &truth);
    const Estimate& e = observer.update(frame);
    ++samples;
    if (!(e.f_W.allFinite() && e.residual.allFinite() && e.p_WC.allFinite() && e.p_WL.allFinite() &&
          e.d_W.allFinite() && std::isfinite(e.miss_distance)))
      ++nan_samples;
    if (k % std::lround(60.0 * pc.rate) == 0) {
      rss_per_minute.push_back(statusKb("VmRSS:"));
      if (k == std::lround(60.0 * pc.rate)) hwm_after_first_minute = statusKb("VmHWM:");
    }
    Window* w = frame.t < first.to ? &first : frame.t >= last.from ? &last : nullptr;
    if (!w || truth.contacts.size() != 1) continue;
    // The steady part of a push: full force, past the filter's delay.
    const ExternalForce& spec = pc.contacts[truth.contacts[0].contact];
    if (frame.t < spec.start + spec.ramp + 0.1 || frame.t > spec.end - spec.ramp) continue;
    const ContactTruth& c = truth.contacts[0];
    ++w->samples;
    if (!e.detected) continue;
    ++w->detected;
    w->force_error.push_back((e.f_W - c.f_W).norm());
    if (e.body != c.body) continue;
    ++w->link_correct;
    if (e.point_found) w->point_error.push_back((e.p_BC - c.p_BC).norm());
  }
  const double wall =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count();
  const long hwm_end = statusKb("VmHWM:");

  std::printf("soak: %ld samples (%.0f s simulated) in %.0f s wall (%.1fx real time), %zu pushes\n",
              samples, duration, wall, duration / wall, pc.contacts.size());
  std::printf("RSS by minute (MB):");
  for (size_t i = 0; i < rss_per_minute.size(); ++i)
    if (i < 3 || i + 3 >= rss_per_minute.size())
      std::printf(" [%zu] %.1f", i, rss_per_minute[i] / 1024.0);
  std::printf("\npeak RSS after the first minute %.1f MB, at the end %.1f MB (growth %.2f MB)\n",
              hwm_after_first_minute / 1024.0, hwm_end / 1024.0,
              (hwm_end - hwm_after_first_minute) / 1024.0);
  for (const Window* w : {&first, &last})
    std::printf(
        "%s %.0f-%.0f s: %ld steady samples, detected %.1f %%, link %.1f %%, force error "
        "median %.3f N, point error median %.1f mm\n",
        w == &first ? "first" : "last ", w->from, w->to, w->samples,
        100.0 * w->detected / std::max(1L, w->samples),
        100.0 * w->link_correct / std::max(1L, w->detected), median(w->force_error),
        1e3 * median(w->point_error));

  EXPECT_EQ(nan_samples, 0);
  ASSERT_GT(hwm_after_first_minute, 0);
#if PROPRIO_SOAK_UNDER_ASAN
  // Under AddressSanitizer freed blocks wait in its quarantine (256 MB) and the peak RSS grows by
  // design (23 MB over 600 s measured); LeakSanitizer's check at exit stands in for the bound.
  std::printf("RSS bound not checked under AddressSanitizer (LeakSanitizer checks at exit)\n");
#else
  EXPECT_LT(hwm_end - hwm_after_first_minute, 5 * 1024) << "kB";
#endif
  ASSERT_GT(first.samples, 500);
  ASSERT_GT(last.samples, 500);
  // The last ten minutes match the first ten: detection and link rates within 2 points, median
  // force error within 25 % (+0.1 N), median point error within 25 % (+2 mm).
  const auto rate = [](long a, long b) { return double(a) / double(std::max(1L, b)); };
  EXPECT_GE(rate(last.detected, last.samples), rate(first.detected, first.samples) - 0.02);
  EXPECT_GE(rate(last.link_correct, last.detected),
            rate(first.link_correct, first.detected) - 0.02);
  EXPECT_LE(median(last.force_error), 1.25 * median(first.force_error) + 0.1);
  EXPECT_LE(median(last.point_error), 1.25 * median(first.point_error) + 2e-3);
}

}  // namespace
}  // namespace proprio
