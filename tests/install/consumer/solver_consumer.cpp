// A researcher's solver added through the installed package: one class, one registerSolver()
// call, nothing in proprio changed. It solves a one-contact distribution problem on the robot
// given on the command line next to the built-in Ceres solver and prints both.
#include <Eigen/Cholesky>
#include <cmath>
#include <iostream>

#include "proprio/core/multibody.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/multicontact/problem.h"
#include "proprio/multicontact/solver.h"
#include "proprio/solvers/registry.h"

namespace {

// Damped Gauss-Newton on the problem's least-squares form, clamped to its bounds.
class GaussNewton : public proprio::mc::Solver {
 public:
  std::string name() const override { return "consumer_gauss_newton"; }
  void setup(const proprio::mc::DistributionProblem& p,
             const proprio::mc::SolverOptions& o) override {
    options_ = o;
    r_.resize(p.numResiduals());
    J_.resize(p.numResiduals(), p.numVariables());
  }
  proprio::mc::SolveResult solve(const proprio::mc::DistributionProblem& p,
                                 Eigen::VectorXd* x) override {
    proprio::mc::SolveResult result;
    result.status = proprio::mc::SolveStatus::kMaxIterations;
    p.clampToBounds(x);
    for (int it = 0; it < options_.max_iterations; ++it) {
      p.residuals(x->data(), r_.data(), J_.data());
      const Eigen::MatrixXd A = J_.transpose() * J_;
      const Eigen::VectorXd step = A.ldlt().solve(J_.transpose() * r_);
      *x -= step;
      p.clampToBounds(x);
      result.iterations = it + 1;
      if (step.norm() < 1e-12) {
        result.status = proprio::mc::SolveStatus::kConverged;
        break;
      }
    }
    result.objective = p.objective(x->data());
    return result;
  }

 private:
  proprio::mc::SolverOptions options_;
  Eigen::VectorXd r_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: solver_consumer ROBOT.urdf\n";
    return 2;
  }
  proprio::solvers::registerSolver("consumer_gauss_newton",
                                   [] { return std::make_unique<GaussNewton>(); });
  std::cout << "solvers";
  for (const std::string& name : proprio::solvers::registeredSolvers()) std::cout << " " << name;
  std::cout << "\n";

  proprio::LoadOptions options;
  options.load_meshes = false;
  const proprio::Multibody model(proprio::loadUrdf(argv[1], options));
  proprio::MultibodyWorkspace ws(model);
  proprio::setState(model, ws, proprio::RobotState::zero(model.robot()));
  // One 20 N push on the last body, 5 cm from its origin; the chart at the true point.
  proprio::mc::DistributionProblem p(model.nv(), 1);
  p.setNumContacts(1);
  proprio::mc::ContactSlot& c = p.contact(0);
  c.body = static_cast<int>(model.robot().bodies.size()) - 1;
  const Eigen::Isometry3d X_WL = proprio::calcBodyPose(model, ws, c.body);
  proprio::calcBodyJacobian(model, ws, c.body, &c.J_WL);
  c.p_WLo = X_WL.translation();
  c.R_WL = X_WL.linear();
  const Eigen::Vector3d n_W = Eigen::Vector3d::UnitX(), p_W = c.p_WLo + 0.05 * n_W;
  const Eigen::Vector3d f_W(-20.0, 3.0, 4.0);
  p.setChart(0, p_W, n_W);
  Eigen::Matrix<double, 6, 1> w;
  w << (p_W - c.p_WLo).cross(f_W), f_W;
  p.tauDelta() = c.J_WL.transpose() * w;
  for (const std::string name : {"consumer_gauss_newton", "ceres"}) {
    auto solver = proprio::solvers::makeSolver(name);
    solver->setup(p, proprio::mc::SolverOptions());
    Eigen::VectorXd x(5);
    p.encode(0, p_W + 0.004 * c.R_WChart.col(0), 0.7 * f_W, &x);
    const proprio::mc::SolveResult r = solver->solve(p, &x);
    const double df = (p.force(x, 0) - f_W).norm(), dp = (p.point(x, 0) - p_W).norm();
    std::cout << name << " " << proprio::mc::toString(r.status)
              << (df < 1e-3 && dp < 1e-4 ? " found" : " missed") << "\n";
  }
  return 0;
}
