// The `multi` sweep estimator: the core observer's residual distributed over several contacts by
// the multi-contact estimator, with a solver from the registry (`solver: NAME`).

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "proprio/experiments/csv.h"
#include "proprio/multicontact/estimator.h"
#include "proprio/solvers/registry.h"
#include "sweep_internal.h"

namespace proprio::detail {

namespace {

class MultiEstimator : public SweepEstimator {
 public:
  MultiEstimator(const SweepEstimatorSpec& spec, const SweepEstimatorContext& ctx,
                 const mc::MultiContactConfig& config)
      : observer_(*ctx.model, *ctx.layout, sweepObserverConfig(spec, ctx)),
        estimator_(observer_, config, solvers::makeSolver(spec.solver)) {}

  void reset() override {
    observer_.reset();
    estimator_.reset();
  }

  void update(const SensorFrame& frame, SweepOutput* out) override {
    const auto t0 = std::chrono::steady_clock::now();
    const Estimate& e = observer_.update(frame);
    const mc::MultiEstimate& m = estimator_.update(e);
    out->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    out->detected = m.detected;
    out->stance_lost = e.status == EstimateStatus::kStanceLost;
    out->iterations = m.iterations;
    out->contacts.clear();
    for (int i = 0; i < m.count; ++i) {
      const mc::ContactEstimate& c = m.contacts[i];
      SweepContactGuess g;
      g.body = c.body;
      g.f_W = c.f_W;
      g.p_BC = c.p_BC;
      g.point_found = c.point_on_mesh;
      g.identifiable = c.identifiable;
      out->contacts.push_back(g);
    }
  }

 private:
  Observer observer_;
  mc::MultiContactEstimator estimator_;
};

double number(const std::string& key, const std::string& v) {
  size_t used = 0;
  double x = 0.0;
  try {
    x = std::stod(v, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(x))
    throw std::invalid_argument("multicontact." + key + ": expected a number, got '" + v + "'");
  return x;
}

}  // namespace

}  // namespace proprio::detail

namespace proprio {

mc::MultiContactConfig sweepMultiContactConfig(const SweepEstimatorSpec& spec,
                                               const SweepEstimatorContext& ctx) {
  mc::MultiContactConfig c;
  // A time budget makes a solve depend on the machine's speed; a sweep is reproducible without.
  c.solver.time_budget_ms = 0.0;
  bool gain_given = false;
  for (const auto& [key, v] : spec.options) {
    if (key == "max_contacts") {
      c.max_contacts = static_cast<int>(detail::number(key, v));
    } else if (key == "direction") {
      if (v != "push" && v != "pull" && v != "either")
        throw std::invalid_argument("multicontact.direction: expected push, pull or either, got '" +
                                    v + "'");
      c.direction = v == "push"   ? mc::MultiContactConfig::Direction::kPush
                    : v == "pull" ? mc::MultiContactConfig::Direction::kPull
                                  : mc::MultiContactConfig::Direction::kEither;
    } else if (key == "friction_cone") {
      if (v != "true" && v != "false")
        throw std::invalid_argument("multicontact.friction_cone: expected true or false, got '" +
                                    v + "'");
      c.friction_cone = v == "true";
    } else if (key == "mu") {
      c.mu = detail::number(key, v);
    } else if (key == "regularization") {
      c.regularization = detail::number(key, v);
    } else if (key == "rank_tolerance") {
      c.rank_tolerance = detail::number(key, v);
    } else if (key == "base_moment_arm") {
      c.base_moment_arm = detail::number(key, v);
    } else if (key == "surface_rounds") {
      c.surface_rounds = static_cast<int>(detail::number(key, v));
    } else if (key == "max_iterations") {
      c.solver.max_iterations = static_cast<int>(detail::number(key, v));
    } else if (key == "tolerance") {
      c.solver.tolerance = detail::number(key, v);
    } else if (key == "time_budget_ms") {
      c.solver.time_budget_ms = detail::number(key, v);
    } else if (key == "torque_gain_error") {
      c.torque_gain_error = detail::number(key, v);
      if (c.torque_gain_error < 0.0 || c.torque_gain_error >= 1.0)
        throw std::invalid_argument(
            "multicontact.torque_gain_error: expected a fraction in [0, 1), got " + v);
      gain_given = true;
    } else {
      throw std::invalid_argument(
          "multicontact." + key +
          ": unknown key (multicontact takes max_contacts, direction, friction_cone, mu, "
          "regularization, rank_tolerance, base_moment_arm, surface_rounds, max_iterations, "
          "tolerance, time_budget_ms, torque_gain_error)");
    }
  }
  if (!gain_given) c.torque_gain_error = defaultTorqueGainBound(ctx.torque_gain_error);
  return c;
}

}  // namespace proprio

namespace proprio::detail {

std::unique_ptr<SweepEstimator> makeMultiSweepEstimator(const SweepEstimatorSpec& spec,
                                                        const SweepEstimatorContext& ctx) {
  if (spec.solver.empty())
    throw std::invalid_argument(
        "the multi-contact estimator needs a solver (solver: NAME; "
        "registered: " +
        [] {
          std::string l;
          for (const auto& s : solvers::registeredSolvers()) l += (l.empty() ? "" : ", ") + s;
          return l;
        }() +
        ")");
  return std::make_unique<MultiEstimator>(spec, ctx, sweepMultiContactConfig(spec, ctx));
}

}  // namespace proprio::detail
