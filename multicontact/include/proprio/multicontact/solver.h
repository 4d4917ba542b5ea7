#pragma once
/// @file
/// The solver contract of the multi-contact estimator (in the manner of Drake's SolverInterface):
/// a solver takes a DistributionProblem (problem.h) and a starting point and returns a solution
/// with a status. Implementations live in solvers/ (Ipopt, Ceres) or in a user's project, and are
/// registered by name there (proprio/solvers/registry.h); multicontact/ knows no solver library.

#include <Eigen/Core>
#include <map>
#include <string>

#include "proprio/multicontact/problem.h"

namespace proprio::mc {

/// Options every solver understands, plus solver-specific ones by name.
struct SolverOptions {
  int max_iterations = 50;
  double tolerance = 1e-8;       ///< on the objective's relative decrease / optimality
  double time_budget_ms = 5.0;   ///< per solve; <= 0 means none
  std::map<std::string, std::string> extra;  ///< solver-specific, e.g. {"linear_solver", "mumps"}
};

enum class SolveStatus {
  kNotRun,
  kConverged,
  kMaxIterations,
  kTimeBudget,
  kNumericalFailure,  ///< NaN, infeasible, solver error
};
const char* toString(SolveStatus status);

struct SolveResult {
  SolveStatus status = SolveStatus::kNotRun;
  int iterations = 0;
  double objective = 0.0;
};

class Solver {
 public:
  virtual ~Solver() = default;
  /// The registered name ("ipopt", "ceres", ...).
  virtual std::string name() const = 0;
  /// Called once per problem shape change (number of contacts) before solve(): allocate here.
  virtual void setup(const DistributionProblem& problem, const SolverOptions& options) = 0;
  /// Solves from `x` (in: the guess, out: the solution, size problem.numVariables()). Never
  /// throws for a numerical failure: the status says so and `x` holds the best finite point.
  virtual SolveResult solve(const DistributionProblem& problem, Eigen::VectorXd* x) = 0;
};

}  // namespace proprio::mc
