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
  double tolerance = 1e-8;  ///< on the objective's relative decrease / optimality
  /// Wall-clock budget per solve, ms; <= 0 means none (the default: a budget that is reached makes
  /// results depend on the machine; max_iterations bounds the cost instead).
  double time_budget_ms = 0.0;
  /// Solver-specific, by the solver's own option name, e.g. {"linear_solver", "mumps"} for Ipopt.
  /// A solver refuses (std::invalid_argument from setup()) a name it does not know.
  std::map<std::string, std::string> extra;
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
  double objective = 0.0;  ///< at the returned x
};

class Solver {
 public:
  virtual ~Solver() = default;
  /// The registered name ("ipopt", "ceres", ...).
  virtual std::string name() const = 0;
  /// Called once per problem shape change (number of contacts, which contacts have a friction
  /// cone) and whenever the options change, before solve(): allocate here.
  /// @throws std::invalid_argument naming an option the solver does not know or a bad value.
  virtual void setup(const DistributionProblem& problem, const SolverOptions& options) = 0;
  /// Solves from `x` (in: the guess, out: the solution, size problem.numVariables()). The
  /// problem's data (tau_delta, weights, Jacobians, charts, bounds) may change between calls
  /// without a new setup() as long as its shape does not. Never throws for a numerical failure:
  /// the status says so and `x` holds the best finite point (the guess, clamped to the bounds,
  /// when nothing better was found).
  virtual SolveResult solve(const DistributionProblem& problem, Eigen::VectorXd* x) = 0;
};

/// Alternates solve() and DistributionProblem::recenterCharts(): solves, moves every chart onto
/// the mesh at the solution's points, and solves again until no point moves more than
/// `tolerance_m` or `max_rounds` solves are spent. On return the charts sit at the points (u = 0
/// in x), so problem.point(x, k) lies on the mesh. The status is the last solve's; iterations
/// are summed. Allocation-free apart from what the solver itself does.
/// @pre solver.setup(problem, ...) was called for the problem's shape; x has numVariables().
SolveResult solveOnSurface(Solver& solver, DistributionProblem& problem,
                           const BodySurfaces& surfaces, Eigen::VectorXd* x, int max_rounds = 4,
                           double tolerance_m = 1e-4);

}  // namespace proprio::mc
