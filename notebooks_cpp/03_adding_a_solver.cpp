// # Walkthrough 3: adding a solver of your own
//
// A literate, runnable program. The multi-contact estimator (method.md section 6) hands its
// wrench-distribution problem to a `proprio::mc::Solver` it gets by name from a registry; Ipopt
// and Ceres are built in. Here we write a third one (a projected Gauss-Newton with a backtracking
// line search, about 80 lines), register it as "gauss_newton", and run it, Ipopt and Ceres on the
// same problem from the same starting point: two contacts on the project's humanoid whose true
// forces and points we know. It writes `report.md` into the folder given on the command line.
//
//     ./build/notebooks_cpp/03_adding_a_solver out/adding_a_solver
//
// Nothing in multicontact/ changes to add a solver: write one class, register it, and name it in
// a scenario (`multicontact: {solver: gauss_newton}`).

#include <Eigen/Cholesky>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "proprio/core/multibody.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/model_paths.h"
#include "proprio/multicontact/problem.h"
#include "proprio/multicontact/solver.h"
#include "proprio/solvers/registry.h"

namespace {

// ## 1. The solver
// The contract (multicontact/include/proprio/multicontact/solver.h) is three calls:
// - `name()`: the registered name;
// - `setup(problem, options)`: called when the problem's shape (number of contacts, cones) or the
//   options change; allocate here, and refuse what you do not support with std::invalid_argument;
// - `solve(problem, x)`: from the guess in x to the solution in x, without throwing for a
//   numerical failure (the status says so) and without allocating (the estimator calls it every
//   sample).
// The problem gives everything a solver needs: objective(), gradient(), the bounds, the
// friction-cone constraints with their Jacobian, the Hessian of the Lagrangian, and a
// least-squares form (residuals() with its Jacobian) that this solver uses. Gauss-Newton on
// 1/2 ||r(x)||^2: step = -(J^T J + damping I)^-1 J^T r, clamped into the bounds (the chart radius
// and the push/pull sign), halved until the objective decreases.
class GaussNewtonSolver final : public proprio::mc::Solver {
 public:
  std::string name() const override { return "gauss_newton"; }

  void setup(const proprio::mc::DistributionProblem& problem,
             const proprio::mc::SolverOptions& options) override {
    if (problem.numConstraints() > 0)
      throw std::invalid_argument("gauss_newton: no friction cones (bounds only)");
    damping_ = 1e-9;
    for (const auto& [key, value] : options.extra) {
      if (key != "damping")
        throw std::invalid_argument("gauss_newton: unknown option '" + key +
                                    "' (it takes: damping)");
      damping_ = std::stod(value);
    }
    options_ = options;
    const int n = problem.numVariables(), m = problem.numResiduals();
    r_.resize(m);
    J_.resize(m, n);
    g_.resize(n);
    H_.resize(n, n);
    step_.resize(n);
    trial_.resize(n);
    ldlt_.compute(Eigen::MatrixXd::Identity(n, n));  // sizes its storage: solve() allocates none
  }

  proprio::mc::SolveResult solve(const proprio::mc::DistributionProblem& problem,
                                 Eigen::VectorXd* x) override {
    using proprio::mc::SolveStatus;
    const auto start = std::chrono::steady_clock::now();
    proprio::mc::SolveResult result;
    problem.clampToBounds(x);
    double f = problem.objective(x->data());
    result.status = SolveStatus::kMaxIterations;
    for (int it = 0; it < options_.max_iterations; ++it) {
      result.iterations = it + 1;
      problem.residuals(x->data(), r_.data(), J_.data());
      g_.noalias() = J_.transpose() * r_;
      H_.noalias() = J_.transpose() * J_;
      H_.diagonal().array() += damping_;
      ldlt_.compute(H_);
      step_ = ldlt_.solve(g_);
      double t = 1.0, f_trial = f;
      for (; t > 1e-8; t *= 0.5) {
        trial_ = *x - t * step_;
        problem.clampToBounds(&trial_);
        f_trial = problem.objective(trial_.data());
        if (f_trial < f) break;
      }
      if (!std::isfinite(f_trial)) {
        result.status = SolveStatus::kNumericalFailure;
        break;
      }
      const bool decreased = f_trial < f;
      if (decreased) *x = trial_;
      const double drop = f - (decreased ? f_trial : f);
      f = decreased ? f_trial : f;
      if (!decreased || drop <= options_.tolerance * std::max(1.0, f)) {
        result.status = SolveStatus::kConverged;
        break;
      }
      const double ms =
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
              .count();
      if (options_.time_budget_ms > 0.0 && ms > options_.time_budget_ms) {
        result.status = SolveStatus::kTimeBudget;
        break;
      }
    }
    result.objective = f;
    return result;
  }

 private:
  proprio::mc::SolverOptions options_;
  double damping_ = 1e-9;
  Eigen::VectorXd r_, g_, step_, trial_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J_;  // residuals()'s
  Eigen::MatrixXd H_;
  Eigen::LDLT<Eigen::MatrixXd> ldlt_;
};

/// A point of body b's cover: the crossing of the surface by the line through p_B along d_B.
Eigen::Vector3d surfacePoint(const proprio::mc::BodySurfaces& surfaces, int body,
                             const Eigen::Vector3d& p_B, const Eigen::Vector3d& d_B,
                             Eigen::Vector3d* n_B) {
  Eigen::Vector3d p;
  if (!surfaces.project(body, p_B, d_B.normalized(), &p, n_B))
    throw std::runtime_error("body has no surface");
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: 03_adding_a_solver OUT_DIR\n";
    return 2;
  }
  const std::filesystem::path out_dir = argv[1];
  std::filesystem::create_directories(out_dir);
  std::ostringstream report;
  report << "# Walkthrough 3: adding a solver\n\n";

  // ## 2. Registering it
  // One call. The factory makes a fresh solver for every estimator that asks for one. From now on
  // `makeSolver("gauss_newton")` gives one, a scenario may say `multicontact: {solver:
  // gauss_newton}`, and a scenario naming an unregistered solver is refused with this list.
  proprio::solvers::registerSolver("gauss_newton",
                                   [] { return std::make_unique<GaussNewtonSolver>(); });
  report << "## 2. Registered solvers\n\n";
  for (const auto& name : proprio::solvers::registeredSolvers()) report << "- `" << name << "`\n";
  report << "\n";

  // ## 3. A problem with a known answer
  // The humanoid in the paper's posture. Two contacts: a push on the outer side of each elbow
  // link, on the mesh, with a little friction. Their generalized force tau_delta = sum_k
  // J_k(p_k)^T f_k is what the observer's residual would be, without noise. The problem's contact
  // slots take each link's Jacobian and pose (here from the Simbody adaptor; the estimator takes
  // them from the observer); the charts start 1 cm from the true points, the forces at half.
  const proprio::RobotModel robot = proprio::loadUrdf(proprio::ownRobotUrdf());
  const proprio::Multibody model(robot);
  proprio::MultibodyWorkspace ws(model);
  proprio::RobotState state = proprio::RobotState::zero(robot);
  for (const auto& [joint, q] :
       std::vector<std::pair<std::string, double>>{{"r_shoulder_pitch", -0.5},
                                                   {"l_shoulder_pitch", -0.5},
                                                   {"r_shoulder_roll", -0.2},
                                                   {"l_shoulder_roll", 0.2},
                                                   {"r_elbow", -0.5},
                                                   {"l_elbow", -0.5}})
    for (size_t j = 0; j < robot.joints.size(); ++j)
      if (robot.joints[j].name == joint) state.q[robot.joints[j].coordinate] = q;
  proprio::setState(model, ws, state);
  const proprio::mc::BodySurfaces surfaces(robot);

  struct Truth {
    const char* link;
    Eigen::Vector3d p_W, f_W;
  };
  std::vector<Truth> truth;
  proprio::mc::DistributionProblem problem(robot.nv(), 2);
  problem.setNumContacts(2);
  problem.tauDelta().setZero();
  problem.weights().setOnes();
  problem.rho = 1e-9;
  const double side[2] = {1.0, -1.0};
  for (int k = 0; k < 2; ++k) {
    const char* link = k == 0 ? "l_elbow_link" : "r_elbow_link";
    const int body = robot.bodyIndex(link);
    proprio::mc::ContactSlot& slot = problem.contact(k);
    slot.body = body;
    proprio::calcBodyJacobian(model, ws, body, &slot.J_WL);
    const Eigen::Isometry3d X_WL = proprio::calcBodyPose(model, ws, body);
    slot.p_WLo = X_WL.translation();
    slot.R_WL = X_WL.linear();
    slot.direction = proprio::mc::ForceDirection::kPush;
    Eigen::Vector3d n_B;
    const Eigen::Vector3d p_B =
        surfacePoint(surfaces, body, {0.0, side[k] * 0.1, -0.05}, {0.0, -side[k], 0.0}, &n_B);
    const Eigen::Vector3d n_W = X_WL.linear() * n_B;
    const Eigen::Vector3d t_W = n_W.cross(Eigen::Vector3d::UnitZ()).normalized();
    truth.push_back({link, X_WL * p_B, -20.0 * n_W + 3.0 * t_W});
    Eigen::Matrix<double, 6, 1> w;
    w << (truth[k].p_W - slot.p_WLo).cross(truth[k].f_W), truth[k].f_W;
    problem.tauDelta() += slot.J_WL.transpose() * w;
    // The guess: a chart 1 cm away, on the mesh.
    Eigen::Vector3d n_guess_B;
    const Eigen::Vector3d guess_B =
        surfacePoint(surfaces, body, {0.0, side[k] * 0.1, -0.04}, {0.0, -side[k], 0.0}, &n_guess_B);
    problem.setChart(k, X_WL * guess_B, X_WL.linear() * n_guess_B);
  }
  Eigen::VectorXd guess(problem.numVariables());
  for (int k = 0; k < 2; ++k)
    problem.encode(k, problem.contact(k).p_WChart, 0.5 * truth[k].f_W, &guess);
  report << "## 3. The problem\n\n"
         << robot.nv() << " rows, 2 contacts (" << problem.numVariables() << " unknowns): "
         << "20 N pushes with 3 N of friction on `l_elbow_link` and `r_elbow_link`; the guess "
            "starts 1 cm away with half the force.\n\n";

  // ## 4. Every solver from the same guess
  // solveOnSurface() alternates solve() and moving each chart back onto the mesh at the new
  // point, so the points it returns lie on the links' covers.
  report << "## 4. Results\n\n| solver | status | iterations | objective | force error (N) | "
            "point error (mm) | time (ms) |\n|---|---|---|---|---|---|---|\n";
  proprio::mc::SolverOptions options;
  options.max_iterations = 100;
  options.tolerance = 1e-12;
  options.time_budget_ms = 0.0;
  bool ours_ok = false;
  const Eigen::Matrix<double, 6, 1> charts_p = [&] {
    Eigen::Matrix<double, 6, 1> c;
    c << problem.contact(0).p_WChart, problem.contact(1).p_WChart;
    return c;
  }();
  const Eigen::Matrix3d R0 = problem.contact(0).R_WChart, R1 = problem.contact(1).R_WChart;
  for (const std::string name : {"gauss_newton", "ipopt", "ceres"}) {
    // The same start for each: the charts and x of the guess.
    problem.contact(0).p_WChart = charts_p.head<3>();
    problem.contact(0).R_WChart = R0;
    problem.contact(1).p_WChart = charts_p.tail<3>();
    problem.contact(1).R_WChart = R1;
    Eigen::VectorXd x = guess;
    std::unique_ptr<proprio::mc::Solver> solver = proprio::solvers::makeSolver(name);
    solver->setup(problem, options);
    const auto t0 = std::chrono::steady_clock::now();
    const proprio::mc::SolveResult r = proprio::mc::solveOnSurface(*solver, problem, surfaces, &x);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    double df = 0.0, dp = 0.0;
    for (int k = 0; k < 2; ++k) {
      df = std::max(df, (problem.force(x, k) - truth[k].f_W).norm());
      dp = std::max(dp, (problem.point(x, k) - truth[k].p_W).norm());
    }
    char line[256];
    std::snprintf(line, sizeof line, "| `%s` | %s | %d | %.3g | %.2g | %.3f | %.2f |\n",
                  name.c_str(), proprio::mc::toString(r.status), r.iterations, r.objective, df,
                  dp * 1e3, ms);
    report << line;
    if (name == "gauss_newton") ours_ok = df < 1e-3 && dp < 1e-4;
  }
  report << "\nForce and point errors are the worst of the two contacts, against the true "
            "forces and points.\n\n"
         << "## 5. Using it in a run\n\n"
            "A program that has registered the solver can run any scenario with "
            "`multicontact: {solver: gauss_newton, gauss_newton: {damping: 1e-9}}`; the map "
            "named after the solver reaches its setup() as SolverOptions::extra.\n";

  std::ofstream(out_dir / "report.md") << report.str();
  std::cout << report.str();
  return ours_ok ? 0 : 1;
}
