// Loads a URDF through the installed library and prints its degrees of freedom; then registers a
// third solver (beside Ipopt and Ceres) through the installed registry and runs it on a
// distribution problem with a known answer: one contact on the right elbow link.
#include <Eigen/Cholesky>
#include <iostream>
#include <memory>
#include <stdexcept>

#include "proprio/core/multibody.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/multicontact/problem.h"
#include "proprio/multicontact/solver.h"
#include "proprio/solvers/registry.h"

namespace {

/// The forces for points held at their chart origins (u = 0): the objective is then quadratic in
/// the forces, and one linear least-squares solve gives them (then clamped to the push/pull sign).
class FixedPointsSolver final : public proprio::mc::Solver {
 public:
  std::string name() const override { return "fixed_points"; }
  void setup(const proprio::mc::DistributionProblem& problem,
             const proprio::mc::SolverOptions& options) override {
    if (!options.extra.empty()) throw std::invalid_argument("fixed_points: it takes no options");
    r_.resize(problem.numResiduals());
    J_.resize(problem.numResiduals(), problem.numVariables());
  }
  proprio::mc::SolveResult solve(const proprio::mc::DistributionProblem& problem,
                                 Eigen::VectorXd* x) override {
    const int n = problem.numVariables();
    for (int k = 0; k < problem.numContacts(); ++k) x->segment<2>(problem.offset(k)).setZero();
    problem.residuals(x->data(), r_.data(), J_.data());
    // The point columns stay out: those unknowns are held.
    Eigen::MatrixXd H = J_.transpose() * J_;
    Eigen::VectorXd g = J_.transpose() * r_;
    for (int k = 0; k < problem.numContacts(); ++k)
      for (int i = 0; i < 2; ++i) {
        const int c = problem.offset(k) + i;
        H.row(c).setZero();
        H.col(c).setZero();
        H(c, c) = 1.0;
        g[c] = 0.0;
      }
    *x -= H.ldlt().solve(g);
    problem.clampToBounds(x);
    proprio::mc::SolveResult result;
    result.iterations = 1;
    result.objective = problem.objective(x->data());
    result.status = std::isfinite(result.objective) && n > 0
                        ? proprio::mc::SolveStatus::kConverged
                        : proprio::mc::SolveStatus::kNumericalFailure;
    return result;
  }

 private:
  Eigen::VectorXd r_;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> J_;
};

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr << "usage: consumer ROBOT.urdf\n";
    return 2;
  }
  proprio::LoadOptions options;
  options.load_meshes = false;
  const proprio::Multibody model(proprio::loadUrdf(argv[1], options));
  const proprio::RobotModel& robot = model.robot();
  std::cout << "dof " << robot.dof() << " nv " << model.nv() << "\n";

  proprio::solvers::registerSolver("fixed_points",
                                   [] { return std::make_unique<FixedPointsSolver>(); });
  std::cout << "solvers:";
  for (const auto& name : proprio::solvers::registeredSolvers()) std::cout << " " << name;
  std::cout << "\n";

  // One push on the front of the right elbow link, 25 N along the inward normal plus 4 N along
  // the surface, at the zero posture; the chart sits at the true point.
  proprio::MultibodyWorkspace ws(model);
  proprio::setState(model, ws, proprio::RobotState::zero(robot));
  const int body = robot.bodyIndex("r_elbow_link");
  proprio::mc::DistributionProblem problem(model.nv(), 1);
  problem.setNumContacts(1);
  problem.rho = 0.0;
  problem.weights().setOnes();
  proprio::mc::ContactSlot& slot = problem.contact(0);
  slot.body = body;
  proprio::calcBodyJacobian(model, ws, body, &slot.J_WL);
  const Eigen::Isometry3d X_WL = proprio::calcBodyPose(model, ws, body);
  slot.p_WLo = X_WL.translation();
  slot.R_WL = X_WL.linear();
  slot.direction = proprio::mc::ForceDirection::kPush;
  const Eigen::Vector3d p_W = X_WL * Eigen::Vector3d(0.0328, 0.0, -0.08);
  const Eigen::Vector3d n_W = X_WL.linear() * Eigen::Vector3d::UnitX();
  const Eigen::Vector3d f_W = -25.0 * n_W + 4.0 * (X_WL.linear() * Eigen::Vector3d::UnitZ());
  problem.setChart(0, p_W, n_W);
  Eigen::Matrix<double, 6, 1> w;
  w << (p_W - slot.p_WLo).cross(f_W), f_W;
  problem.tauDelta() = slot.J_WL.transpose() * w;

  std::unique_ptr<proprio::mc::Solver> solver = proprio::solvers::makeSolver("fixed_points");
  solver->setup(problem, proprio::mc::SolverOptions{});
  Eigen::VectorXd x = Eigen::VectorXd::Zero(problem.numVariables());
  const proprio::mc::SolveResult r = solver->solve(problem, &x);
  const double error = (problem.force(x, 0) - f_W).norm();
  std::cout << solver->name() << ": " << proprio::mc::toString(r.status) << ", force error "
            << error << " N\n";
  return r.status == proprio::mc::SolveStatus::kConverged && error < 1e-6 ? 0 : 1;
}
