#include "proprio/multicontact/solver.h"

namespace proprio::mc {

const char* toString(SolveStatus status) {
  switch (status) {
    case SolveStatus::kNotRun:
      return "not_run";
    case SolveStatus::kConverged:
      return "converged";
    case SolveStatus::kMaxIterations:
      return "max_iterations";
    case SolveStatus::kTimeBudget:
      return "time_budget";
    case SolveStatus::kNumericalFailure:
      return "numerical_failure";
  }
  return "?";
}

SolveResult solveOnSurface(Solver& solver, DistributionProblem& problem,
                           const BodySurfaces& surfaces, Eigen::VectorXd* x, int max_rounds,
                           double tolerance_m) {
  SolveResult total;
  for (int round = 0; round < max_rounds; ++round) {
    const SolveResult r = solver.solve(problem, x);
    total.status = r.status;
    total.iterations += r.iterations;
    total.objective = r.objective;
    const double moved = problem.recenterCharts(surfaces, x);
    if (r.status == SolveStatus::kNumericalFailure || moved <= tolerance_m) break;
  }
  total.objective = problem.objective(x->data());
  return total;
}

}  // namespace proprio::mc
