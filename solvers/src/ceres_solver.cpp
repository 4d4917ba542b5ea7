// The distribution problem through Ceres: the same objective as nonlinear least squares
// (DistributionProblem::residuals, analytic Jacobian), constraints folded into the
// parameterization: chart coordinates and the unilateral sign as bounds, a friction cone (when a
// contact has one) by a smooth map of the tangential force into the cone,
//   phi_n = s,  phi_t = mu |s| v / sqrt(1 + |v|^2),
// so every y maps to a force inside the cone (its boundary is reached only as |v| -> infinity).
#include <ceres/ceres.h>
#include <glog/logging.h>

#include <cmath>
#include <cstdlib>
#include <limits>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "builtin.h"

namespace proprio::solvers::detail {

namespace {

using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Ceres logs through glog whatever Solver::Options::logging_type says: its Levenberg-Marquardt
// strategy writes "Linear solver failure ... Cholesky" as a WARNING for every step whose normal
// equations are not positive definite (it recovers by raising the damping), and glog heads the
// first with "Logging before InitGoogleLogging() is written to STDERR". Unless the application
// set glog up itself or the environment sets GLOG_minloglevel (0 shows them again), only errors
// are printed. glog is not initialized here: a second InitGoogleLogging() aborts, so a library
// calling it would crash an application that calls it.
void quietGlog() {
  static std::once_flag once;
  std::call_once(once, [] {
    if (!google::IsGoogleLoggingInitialized() && !std::getenv("GLOG_minloglevel"))
      FLAGS_minloglevel = google::GLOG_ERROR;
  });
}

// |s| with the sign the unilateral constraint fixes (smooth on the feasible side); smoothed
// through zero when the direction is free.
double signedMagnitude(mc::ForceDirection d, double s, double* derivative) {
  switch (d) {
    case mc::ForceDirection::kPush:
      *derivative = -1.0;
      return -s;
    case mc::ForceDirection::kPull:
      *derivative = 1.0;
      return s;
    case mc::ForceDirection::kEither:
      break;
  }
  constexpr double kEps = 1e-12;
  const double a = std::sqrt(s * s + kEps);
  *derivative = s / a;
  return a;
}

// y (Ceres' parameters) -> x (the problem's unknowns), and dx/dy per contact (5 x 5).
class ConeMap {
 public:
  void resize(int max_contacts) { D_.resize(max_contacts); }

  void toX(const mc::DistributionProblem& p, const double* y, double* x, bool with_derivative) {
    for (int k = 0; k < p.numContacts(); ++k) {
      const int o = mc::DistributionProblem::offset(k);
      const mc::ContactSlot& c = p.contact(k);
      for (int i = 0; i < 5; ++i) x[o + i] = y[o + i];
      if (with_derivative) D_[k].setIdentity();
      if (!c.friction_cone) continue;
      const Eigen::Vector2d v(y[o + 2], y[o + 3]);
      const double s = y[o + 4];
      double da = 0.0;
      const double a = signedMagnitude(c.direction, s, &da);
      const double q = 1.0 + v.squaredNorm();
      const double sq = std::sqrt(q);
      const Eigen::Vector2d g = v / sq;
      x[o + 2] = c.mu * a * g.x();
      x[o + 3] = c.mu * a * g.y();
      if (!with_derivative) continue;
      const Eigen::Matrix2d dg = (q * Eigen::Matrix2d::Identity() - v * v.transpose()) / (q * sq);
      D_[k].block<2, 2>(2, 2) = c.mu * a * dg;
      D_[k].block<2, 1>(2, 4) = c.mu * da * g;
    }
  }

  // The start: y from x, the tangential force pulled just inside the cone when it is outside.
  static void toY(const mc::DistributionProblem& p, const double* x, double* y) {
    for (int k = 0; k < p.numContacts(); ++k) {
      const int o = mc::DistributionProblem::offset(k);
      const mc::ContactSlot& c = p.contact(k);
      for (int i = 0; i < 5; ++i) y[o + i] = x[o + i];
      if (!c.friction_cone) continue;
      double da = 0.0;
      const double a = signedMagnitude(c.direction, x[o + 4], &da);
      const Eigen::Vector2d t(x[o + 2], x[o + 3]);
      Eigen::Vector2d g = c.mu * a > 0 ? Eigen::Vector2d(t / (c.mu * a)) : Eigen::Vector2d::Zero();
      const double gn = g.norm();
      constexpr double kInside = 0.999;
      if (gn > kInside) g *= kInside / gn;
      const Eigen::Vector2d v = g / std::sqrt(1.0 - g.squaredNorm());
      y[o + 2] = v.x();
      y[o + 3] = v.y();
    }
  }

  const Eigen::Matrix<double, 5, 5>& D(int k) const { return D_[k]; }

 private:
  std::vector<Eigen::Matrix<double, 5, 5>> D_;
};

class DistributionCost : public ceres::CostFunction {
 public:
  const mc::DistributionProblem* problem = nullptr;
  bool any_cone = false;

  DistributionCost(const mc::DistributionProblem& p) {
    set_num_residuals(p.numResiduals());
    mutable_parameter_block_sizes()->push_back(p.numVariables());
    x_.resize(p.numVariables());
    lower.assign(p.numVariables(), -std::numeric_limits<double>::infinity());
    upper.assign(p.numVariables(), std::numeric_limits<double>::infinity());
    jx_.resize(p.numResiduals(), p.numVariables());
    map_.resize(p.maxContacts());
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const mc::DistributionProblem& p = *problem;
    const int n = p.numVariables(), m = p.numResiduals();
    double* J = jacobians ? jacobians[0] : nullptr;
    map_.toX(p, parameters[0], x_.data(), J != nullptr && any_cone);
    if (J && any_cone) {
      p.residuals(x_.data(), residuals, jx_.data());
      Eigen::Map<RowMajor> Jy(J, m, n);
      for (int k = 0; k < p.numContacts(); ++k) {
        const int o = mc::DistributionProblem::offset(k);
        Jy.middleCols<5>(o).noalias() = jx_.middleCols<5>(o) * map_.D(k);
      }
    } else {
      p.residuals(x_.data(), residuals, J);
    }
    for (int i = 0; i < m; ++i)
      if (!std::isfinite(residuals[i])) return false;
    if (J) {
      for (int i = 0; i < m * n; ++i)
        if (!std::isfinite(J[i])) return false;
      freezeActiveBounds(parameters[0], residuals, J, m, n);
    }
    return true;
  }

  // The box of Ceres' parameters (y), numVariables() entries each, +-infinity where free.
  std::vector<double> lower, upper;

  void toX(const double* y, double* x) const { map_.toX(*problem, y, x, false); }

 private:
  // Ceres keeps the parameters in the box by clamping each step onto it, while its model of the
  // step ignores the box: with a bound active at the optimum (a force turned tangential, a point
  // at its chart's edge, both common when the candidates do not explain the residual) the model
  // promises a decrease the clamped step never brings, the trust region shrinks every iteration
  // and the solve crawls to max_iterations (measured: 50 iterations per solve, 4 solves per
  // sample). A variable that sits on its bound with the gradient pushing it outward is held
  // there instead: its Jacobian column is zeroed, so the step leaves it alone and the model is
  // exact on the others (the projected Gauss-Newton step of Bertsekas 1982). The optimum is the
  // same: the KKT conditions of the box are exactly "zero gradient, or on the bound with the
  // gradient pushing outward"; Ceres' gradient test then measures the projected gradient.
  void freezeActiveBounds(const double* y, const double* r, double* J, int m, int n) const {
    Eigen::Map<RowMajor> Jy(J, m, n);
    for (int i = 0; i < n; ++i) {
      const double lo = lower[i], hi = upper[i];
      const bool at_lower = std::isfinite(lo) && y[i] <= lo + 1e-12 * (1.0 + std::abs(lo));
      const bool at_upper = std::isfinite(hi) && y[i] >= hi - 1e-12 * (1.0 + std::abs(hi));
      if (!at_lower && !at_upper) continue;
      double g = 0.0;  // d(1/2 |r|^2)/dy_i
      for (int row = 0; row < m; ++row) g += Jy(row, i) * r[row];
      if ((at_lower && g > 0.0) || (at_upper && g < 0.0)) Jy.col(i).setZero();
    }
  }

  mutable Eigen::VectorXd x_;
  mutable RowMajor jx_;
  mutable ConeMap map_;
};

class CeresSolver : public mc::Solver {
 public:
  std::string name() const override { return "ceres"; }

  void setup(const mc::DistributionProblem& problem, const mc::SolverOptions& options) override {
    if (options.max_iterations < 1)
      throw std::invalid_argument(
          "ceres: max_iterations = " + std::to_string(options.max_iterations) + ", expected >= 1");
    if (!(options.tolerance > 0))
      throw std::invalid_argument("ceres: tolerance = " + std::to_string(options.tolerance) +
                                  ", expected > 0");
    quietGlog();
    ceres::Solver::Options o;
    o.minimizer_type = ceres::TRUST_REGION;
    o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    o.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
    o.max_num_iterations = options.max_iterations;
    o.function_tolerance = options.tolerance;
    o.gradient_tolerance = options.tolerance * 1e-2;
    o.parameter_tolerance = options.tolerance;
    o.max_solver_time_in_seconds = options.time_budget_ms > 0 ? 1e-3 * options.time_budget_ms : 1e9;
    o.num_threads = 1;
    // The problem is small (5 unknowns per contact, nv + 3 K rows) and well scaled by its row
    // weights: the normal equations cost half of a QR per step and reached the same optima in
    // tests/solvers; Ceres' projected line search after each step (its own comment calls it "not
    // terribly effective") re-evaluated the Jacobian for 38 % of the time of a static sweep and
    // is not needed with the active bounds held (DistributionCost::freezeActiveBounds). Both can
    // be set back by name: linear_solver: dense_qr, line_search_iterations: 20.
    o.max_num_line_search_step_size_iterations = 0;
    o.logging_type = ceres::SILENT;
    o.minimizer_progress_to_stdout = false;
    for (const auto& [key, value] : options.extra) setExtra(&o, key, value);
    std::string why;
    if (!o.IsValid(&why)) throw std::invalid_argument("ceres: invalid options: " + why);
    options_ = o;

    n_ = problem.numVariables();
    y_.assign(std::max(n_, 1), 0.0);
    cost_ = std::make_unique<DistributionCost>(problem);
    ceres::Problem::Options po;
    po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.enable_fast_removal = false;
    ceres_problem_ = std::make_unique<ceres::Problem>(po);
    if (n_ > 0) ceres_problem_->AddResidualBlock(cost_.get(), nullptr, y_.data());
    lower_.assign(std::max(n_, 1), 0.0);
    upper_.assign(std::max(n_, 1), 0.0);
    num_residuals_ = problem.numResiduals();
  }

  mc::SolveResult solve(const mc::DistributionProblem& problem, Eigen::VectorXd* x) override {
    mc::SolveResult result;
    if (!cost_ || problem.numVariables() != n_ || problem.numResiduals() != num_residuals_ ||
        x->size() != n_) {
      result.status = mc::SolveStatus::kNumericalFailure;  // a caller error, reported not thrown
      return result;
    }
    problem.clampToBounds(x);
    if (n_ == 0) {
      result.status = mc::SolveStatus::kConverged;
      result.objective = problem.objective(x->data());
      return result;
    }
    cost_->problem = &problem;
    cost_->any_cone = problem.numConstraints() > 0;
    ConeMap::toY(problem, x->data(), y_.data());
    problem.variableBounds(lower_.data(), upper_.data());
    const double big = std::numeric_limits<double>::max();
    constexpr double kInf = std::numeric_limits<double>::infinity();
    for (int i = 0; i < n_; ++i) {
      const int within = i % mc::kVariablesPerContact;
      const bool cone = problem.contact(i / mc::kVariablesPerContact).friction_cone;
      // With a cone the tangential parameters v are free; s keeps the sign bound.
      const double lo = (cone && (within == 2 || within == 3)) ? -big : lower_[i];
      const double hi = (cone && (within == 2 || within == 3)) ? big : upper_[i];
      ceres_problem_->SetParameterLowerBound(y_.data(), i, std::isfinite(lo) ? lo : -big);
      ceres_problem_->SetParameterUpperBound(y_.data(), i, std::isfinite(hi) ? hi : big);
      cost_->lower[i] = std::isfinite(lo) && lo > -big ? lo : -kInf;
      cost_->upper[i] = std::isfinite(hi) && hi < big ? hi : kInf;
    }
    ceres::Solver::Summary summary;
    ceres::Solve(options_, ceres_problem_.get(), &summary);
    result.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
    switch (summary.termination_type) {
      case ceres::CONVERGENCE:
        result.status = mc::SolveStatus::kConverged;
        break;
      case ceres::NO_CONVERGENCE:
        result.status = result.iterations >= options_.max_num_iterations
                            ? mc::SolveStatus::kMaxIterations
                            : mc::SolveStatus::kTimeBudget;
        break;
      default:
        result.status = mc::SolveStatus::kNumericalFailure;
    }
    bool finite = true;
    for (int i = 0; i < n_; ++i) finite = finite && std::isfinite(y_[i]);
    if (finite) {
      cost_->toX(y_.data(), x->data());
    } else {
      result.status = mc::SolveStatus::kNumericalFailure;
    }
    result.objective = problem.objective(x->data());
    if (!std::isfinite(result.objective)) result.status = mc::SolveStatus::kNumericalFailure;
    return result;
  }

 private:
  static void setExtra(ceres::Solver::Options* o, const std::string& key,
                       const std::string& value) {
    auto number = [&](double* out) {
      std::size_t used = 0;
      try {
        *out = std::stod(value, &used);
      } catch (const std::logic_error&) {
        used = 0;
      }
      if (used == 0 || used != value.size())
        throw std::invalid_argument("ceres: bad number '" + value + "' for option '" + key + "'");
    };
    if (key == "linear_solver") {
      if (!ceres::StringToLinearSolverType(upper(value), &o->linear_solver_type))
        throw std::invalid_argument("ceres: bad linear_solver '" + value +
                                    "' (dense_qr, dense_normal_cholesky, ...)");
    } else if (key == "trust_region_strategy") {
      if (!ceres::StringToTrustRegionStrategyType(upper(value), &o->trust_region_strategy_type))
        throw std::invalid_argument("ceres: bad trust_region_strategy '" + value +
                                    "' (levenberg_marquardt, dogleg)");
    } else if (key == "function_tolerance") {
      number(&o->function_tolerance);
    } else if (key == "gradient_tolerance") {
      number(&o->gradient_tolerance);
    } else if (key == "parameter_tolerance") {
      number(&o->parameter_tolerance);
    } else if (key == "initial_trust_region_radius") {
      number(&o->initial_trust_region_radius);
    } else if (key == "line_search_iterations") {
      double n = 0.0;
      number(&n);
      if (!(n >= 0.0 && n <= 1000.0 && n == std::floor(n)))
        throw std::invalid_argument("ceres: line_search_iterations = '" + value +
                                    "', expected an integer in [0, 1000]");
      o->max_num_line_search_step_size_iterations = static_cast<int>(n);
    } else {
      throw std::invalid_argument(
          "ceres: unknown option '" + key +
          "'; known: linear_solver, trust_region_strategy, function_tolerance, "
          "gradient_tolerance, parameter_tolerance, initial_trust_region_radius, "
          "line_search_iterations");
    }
  }

  static std::string upper(std::string s) {
    for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    return s;
  }

  ceres::Solver::Options options_;
  std::unique_ptr<DistributionCost> cost_;
  std::unique_ptr<ceres::Problem> ceres_problem_;
  std::vector<double> y_, lower_, upper_;
  int n_ = -1;
  int num_residuals_ = -1;
};

}  // namespace

std::unique_ptr<mc::Solver> makeCeresSolver() { return std::make_unique<CeresSolver>(); }

}  // namespace proprio::solvers::detail
