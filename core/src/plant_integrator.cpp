#include "plant_integrator.h"

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "cpodes_layout.h"

namespace proprio::detail {

namespace {

class SimbodyIntegrator final : public PlantIntegrator {
 public:
  SimbodyIntegrator(const SimTK::MultibodySystem& system, PlantConfig::Integrator kind,
                    double accuracy, double max_step, bool every_step) {
    switch (kind) {
      case PlantConfig::Integrator::kRungeKutta3:
        integ_ = std::make_unique<SimTK::RungeKutta3Integrator>(system);
        break;
      case PlantConfig::Integrator::kSemiExplicitEuler2:
        integ_ = std::make_unique<SimTK::SemiExplicitEuler2Integrator>(system);
        break;
      case PlantConfig::Integrator::kCPodes:
        integ_ = std::make_unique<SimTK::CPodesIntegrator>(system, SimTK::CPodes::BDF,
                                                           SimTK::CPodes::Newton);
        break;
      default:
        integ_ = std::make_unique<SimTK::RungeKuttaMersonIntegrator>(system);
    }
    integ_->setAccuracy(accuracy);
    integ_->setAllowInterpolation(false);
    integ_->setMaximumStepSize(max_step);
    integ_->setReturnEveryInternalStep(every_step);
  }
  void initialize(const SimTK::State& s) override { integ_->initialize(s); }
  void reinitialize() override { integ_->reinitialize(SimTK::Stage::Dynamics, false); }
  void stepTo(double t) override { integ_->stepTo(t, t); }
  const SimTK::State& getState() const override { return integ_->getState(); }
  SimTK::State& updAdvancedState() override { return integ_->updAdvancedState(); }
  PlantIntegratorStats totals() const override {
    PlantIntegratorStats x;
    x.steps = integ_->getNumStepsTaken();
    x.attempts = integ_->getNumStepsAttempted();
    x.error_failures = integ_->getNumErrorTestFailures();
    x.convergence_failures = integ_->getNumConvergenceTestFailures();
    x.realizations = integ_->getNumRealizations();
    x.iterations = integ_->getNumIterations();
    return x;
  }

 private:
  std::unique_ptr<SimTK::Integrator> integ_;
};

// CPodes' dense Jacobian callback hands over a DlsMat and N_Vectors (cpodes_layout.h); they are
// checked on every call against the sizes the driver knows.
class CPodesDriver final : public PlantIntegrator, private SimTK::CPodesSystem {
 public:
  CPodesDriver(const SimTK::MultibodySystem& system, double accuracy, double max_step, bool halve,
               bool every_step, PlantJacobian jacobian, std::vector<int> quaternions)
      : system_(system),
        cpodes_(SimTK::CPodes::ExplicitODE, SimTK::CPodes::BDF, SimTK::CPodes::Newton),
        accuracy_(accuracy),
        max_step_(max_step),
        halve_(halve),
        every_step_(every_step),
        jacobian_(std::move(jacobian)),
        quaternions_(std::move(quaternions)) {}

  void initialize(const SimTK::State& s) override {
    advanced_ = s;
    system_.realize(advanced_, SimTK::Stage::Velocity);
    if (advanced_.getNEventTriggers() > 0)
      throw std::invalid_argument("Plant: the CPodes driver does not handle event triggers");
    ny_ = advanced_.getNY();
    quaternions_only_ = advanced_.getNMultipliers() == 0 &&
                        advanced_.getNQErr() == static_cast<int>(quaternions_.size());
    y_.resize(ny_);
    yp_.resize(ny_);
    realizeDerivatives();
    double abs_tol = 0.1 * accuracy_;
    if (cpodes_.init(*this, advanced_.getTime(), advanced_.getY(), advanced_.getYDot(),
                     SimTK::CPodes::ScalarScalar, accuracy_, &abs_tol) != SimTK::CPodes::Success)
      throw std::runtime_error("Plant: CPodes failed to initialize");
    cpodes_.lapackDense(ny_);
    if (jacobian_) cpodes_.dlsSetJacFn(reinterpret_cast<void*>(&jacobianCallback), this);
    cpodes_.setNonlinConvCoef(0.01);
    cpodes_.projDefine();
    stats_ = PlantIntegratorStats{};
    base_ = Counts{};
    startTiling();
  }

  void reinitialize() override {
    realizeDerivatives();
    double abs_tol = 0.1 * accuracy_;
    cpodes_.reInit(*this, advanced_.getTime(), advanced_.getY(), advanced_.getYDot(),
                   SimTK::CPodes::ScalarScalar, accuracy_, &abs_tol);
    // CPodes' own counters restart with it.
    base_ = accumulated();
    startTiling();
  }

  void stepTo(double t) override {
    if (!(t > advanced_.getTime())) return;
    if (halve_ && t != target_) nextPeriod(t);
    cpodes_.setStopTime(t);
    double t_ret = advanced_.getTime();
    int res = cpodes_.step(t, &t_ret, y_, yp_,
                           every_step_ ? SimTK::CPodes::OneStepTstop : SimTK::CPodes::NormalTstop);
    if (res == SimTK::CPodes::TooClose) {
      // A step comparable to the time's rounding: the state cannot change; take the time.
      t_ret = t;
      y_ = advanced_.getY();
      res = SimTK::CPodes::Success;
    }
    readCounts();
    if (res < 0)
      throw std::runtime_error("CPodes step failed at t = " + std::to_string(t_ret) + " s (flag " +
                               std::to_string(res) + ")");
    setState(t_ret, y_);
    system_.realize(advanced_, SimTK::Stage::Velocity);
    realizeDerivatives();
  }

  const SimTK::State& getState() const override { return advanced_; }
  SimTK::State& updAdvancedState() override { return advanced_; }
  PlantIntegratorStats totals() const override { return stats_; }

 private:
  struct Counts {
    long steps = 0, error_failures = 0, iterations = 0, convergence_failures = 0, setups = 0;
  };

  // The largest step, with `halve`: a whole period while one step spans it, half a period once a
  // period takes two or more (the error control wants less than a period, so the stop at its end
  // would cut the last step short and change the Newton matrix's step size; at half a period the
  // steps tile it). After kProbe periods of exactly two steps at the cap (the error control
  // would take longer ones) the whole period is allowed again for kProbeLength periods (CPodes
  // lengthens its step only after several steps at one size), and kept if the last of them took
  // one step. A restart starts over whole, so a run after Plant::restart steps as a new plant's.
  static constexpr int kProbe = 20;
  static constexpr int kProbeLength = 4;

  void startTiling() {
    target_ = std::numeric_limits<double>::quiet_NaN();
    setCap(false);
  }

  void nextPeriod(double t) {
    if (!std::isnan(target_)) {
      const long steps = stats_.steps - period_steps_;
      const bool clean = stats_.attempts - period_attempts_ == steps;
      if (probing_ > 0) {
        if (--probing_ == 0) setCap(steps >= 2);
      } else if (!halved_) {
        if (steps >= 2) setCap(true);
      } else if (steps == 2 && clean) {
        if (++tiled_ >= kProbe) {
          setCap(false);
          probing_ = kProbeLength;
        }
      } else {
        tiled_ = 0;
      }
    }
    target_ = t;
    period_steps_ = stats_.steps;
    period_attempts_ = stats_.attempts;
  }

  void setCap(bool halved) {
    halved_ = halved;
    tiled_ = 0;
    probing_ = 0;
    cpodes_.setMaxStep(halved ? 0.5 * max_step_ : max_step_);
  }

  Counts accumulated() const {
    return Counts{stats_.steps, stats_.error_failures, stats_.iterations,
                  stats_.convergence_failures, stats_.setups};
  }

  void readCounts() {
    int steps = 0, etf = 0, iters = 0, cfails = 0, setups = 0;
    cpodes_.getNumSteps(&steps);
    cpodes_.getNumLinSolvSetups(&setups);
    cpodes_.getNumErrTestFails(&etf);
    cpodes_.getNumNonlinSolvIters(&iters);
    cpodes_.getNumNonlinSolvConvFails(&cfails);
    stats_.steps = base_.steps + steps;
    stats_.error_failures = base_.error_failures + etf;
    stats_.iterations = base_.iterations + iters;
    stats_.convergence_failures = base_.convergence_failures + cfails;
    stats_.setups = base_.setups + setups;
    stats_.attempts = stats_.steps + stats_.error_failures + stats_.convergence_failures;
  }

  void setState(double t, const SimTK::Vector& y) const {
    advanced_.updTime() = t;
    advanced_.updY() = y;
  }

  void realizeDerivatives() const {
    if (advanced_.getSystemStage() < SimTK::Stage::Acceleration) {
      ++stats_.realizations;
      system_.realize(advanced_, SimTK::Stage::Acceleration);
    }
  }

  // CPodesSystem: ydot = f(t, y).
  int explicitODE(SimTK::Real t, const SimTK::Vector& y, SimTK::Vector& ydot) const override {
    try {
      setState(t, y);
      realizeDerivatives();
    } catch (...) {
      return SimTK::CPodes::RecoverableError;
    }
    ydot = advanced_.getYDot();
    return SimTK::CPodes::Success;
  }

  // CPodesSystem: the correction taking y onto the constraint manifold (the base quaternion's
  // norm, mimic couplers, welds) and the error estimate's projection, as CPodesIntegrator's.
  int project(SimTK::Real t, const SimTK::Vector& y, SimTK::Vector& ycorr, SimTK::Real,
              SimTK::Vector& err) const override {
    if (quaternions_only_) return normalizeQuaternions(y, ycorr, err);
    try {
      setState(t, y);
      SimTK::ProjectOptions options;
      options.setRequiredAccuracy(0.1 * accuracy_);
      options.setOption(SimTK::ProjectOptions::LocalOnly);
      options.setOption(SimTK::ProjectOptions::DontThrow);
      SimTK::ProjectResults results;
      system_.realize(advanced_, SimTK::Stage::Position);
      if (err.size()) {
        SimTK::VectorView q_err = err(0, advanced_.getNQ());
        system_.projectQ(advanced_, q_err, options, results);
      } else {
        system_.projectQ(advanced_, err, options, results);
      }
      if (results.getExitStatus() != SimTK::ProjectResults::Succeeded)
        return SimTK::CPodes::RecoverableError;
      results.clear();
      system_.realize(advanced_, SimTK::Stage::Velocity);
      if (err.size()) {
        SimTK::VectorView u_err = err(advanced_.getNQ(), advanced_.getNU());
        system_.projectU(advanced_, u_err, options, results);
      } else {
        system_.projectU(advanced_, err, options, results);
      }
      if (results.getExitStatus() != SimTK::ProjectResults::Succeeded)
        return SimTK::CPodes::RecoverableError;
    } catch (...) {
      return SimTK::CPodes::RecoverableError;
    }
    ycorr = advanced_.getY() - y;
    return SimTK::CPodes::Success;
  }

  // The projection when the only constraints are the quaternions' norms, as Simbody's projectQ
  // does it without realizing the kinematics: a quaternion off its norm by more than the
  // constraint tolerance is normalized, and the error estimate loses its component along it.
  int normalizeQuaternions(const SimTK::Vector& y, SimTK::Vector& ycorr, SimTK::Vector& err) const {
    if (ycorr.size() != ny_) ycorr.resize(ny_);
    ycorr = 0.0;
    for (int i : quaternions_) {
      double n2 = 0;
      for (int k = 0; k < 4; ++k) n2 += y[i + k] * y[i + k];
      const double n = std::sqrt(n2);
      if (!(n > 0)) return SimTK::CPodes::RecoverableError;
      if (std::abs(n - 1.0) <= 0.1 * accuracy_) continue;
      double e_dot_q = 0;
      for (int k = 0; k < 4; ++k) {
        ycorr[i + k] = y[i + k] / n - y[i + k];
        if (err.size()) e_dot_q += err[i + k] * y[i + k] / n;
      }
      if (err.size())
        for (int k = 0; k < 4; ++k) err[i + k] -= e_dot_q * y[i + k] / n;
    }
    return SimTK::CPodes::Success;
  }

  static int jacobianCallback(int n, double t, void* y, void*, void* jac, void* data, void*, void*,
                              void*) {
    auto* self = static_cast<CPodesDriver*>(data);
    const auto* J = static_cast<const DlsMatView*>(jac);
    const auto* content =
        static_cast<const NVectorContentView*>(static_cast<const NVectorView*>(y)->content);
    if (n != self->ny_ || J->type != 1 || J->M != n || J->N != n || J->ldim < n ||
        content == nullptr || content->data == nullptr || content->data->size() != n)
      return SimTK::CPodes::UnrecoverableError;
    try {
      self->setState(t, *content->data);
      self->system_.realize(self->advanced_, SimTK::Stage::Velocity);
      self->jacobian_(self->advanced_, J->data, J->ldim, n);
      ++self->stats_.jacobians;
    } catch (...) {
      return SimTK::CPodes::RecoverableError;
    }
    return SimTK::CPodes::Success;
  }

  const SimTK::MultibodySystem& system_;
  SimTK::CPodes cpodes_;
  double accuracy_, max_step_;
  bool halve_;
  bool every_step_;
  double target_ = 0;  ///< the current stop time (NaN before the first after a start)
  bool halved_ = false;
  int tiled_ = 0;                                ///< periods in a row of two steps at half a period
  int probing_ = 0;                              ///< periods left of a whole-period trial
  long period_steps_ = 0, period_attempts_ = 0;  ///< stats_ when the current period began
  PlantJacobian jacobian_;
  std::vector<int> quaternions_;
  bool quaternions_only_ = false;
  mutable SimTK::State advanced_;
  int ny_ = 0;
  SimTK::Vector y_, yp_;  ///< CPodes' output state and (ignored) derivative
  mutable PlantIntegratorStats stats_;
  Counts base_;
};

}  // namespace

std::unique_ptr<PlantIntegrator> makeSimbodyIntegrator(const SimTK::MultibodySystem& system,
                                                       PlantConfig::Integrator kind,
                                                       double accuracy, double max_step,
                                                       bool every_step) {
  return std::make_unique<SimbodyIntegrator>(system, kind, accuracy, max_step, every_step);
}

std::unique_ptr<PlantIntegrator> makeCPodesDriver(const SimTK::MultibodySystem& system,
                                                  double accuracy, double max_step, bool halve,
                                                  bool every_step, PlantJacobian jacobian,
                                                  std::vector<int> quaternions) {
  return std::make_unique<CPodesDriver>(system, accuracy, max_step, halve, every_step,
                                        std::move(jacobian), std::move(quaternions));
}

}  // namespace proprio::detail
