// The distribution problem on the real robots: its derivatives against central differences,
// its least-squares form against its objective, the identifiability rank, the chart
// re-projection onto the mesh, and no heap allocation in any evaluation.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

#include "multicontact/random_problem.h"
#include "proprio/multicontact/problem.h"
#include "support/count_allocations.h"

namespace proprio {
namespace {

using mc::DistributionProblem;
using test::randomProblem;
using test::testRobot;

// A random x away from the truth: points within the chart radius, forces of tens of newtons.
Eigen::VectorXd randomX(const DistributionProblem& p, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd x(p.numVariables());
  for (int k = 0; k < p.numContacts(); ++k) {
    const int o = DistributionProblem::offset(k);
    x[o] = 0.02 * u(rng);
    x[o + 1] = 0.02 * u(rng);
    for (int b = 0; b < 3; ++b) x[o + 2 + b] = 30.0 * u(rng);
  }
  return x;
}

double relError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& ref) {
  return (a - ref).cwiseAbs().maxCoeff() / std::max(ref.cwiseAbs().maxCoeff(), 1e-12);
}

TEST(DistributionProblem, DerivativesMatchCentralDifferences) {
  std::mt19937_64 rng(91);
  DistributionProblem p;
  double worst_grad = 0, worst_jac = 0, worst_hess = 0, worst_lsq = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const bool jvrc = trial % 2 == 1;
    const int K = 1 + trial % 4;
    randomProblem(testRobot(jvrc), K, rng, &p, /*friction_cone=*/trial % 3 != 0);
    const int n = p.numVariables(), m = p.numConstraints();
    const Eigen::VectorXd x = randomX(p, rng);
    Eigen::VectorXd lambda(m);
    for (int i = 0; i < m; ++i) lambda[i] = 5.0 * std::uniform_real_distribution<double>(0, 1)(rng);
    const double sigma = 0.7;

    Eigen::VectorXd g(n);
    p.gradient(x.data(), g.data());
    Eigen::MatrixXd H(n, n);
    p.hessian(x.data(), sigma, lambda.data(), &H);
    Eigen::VectorXd gfd(n);
    Eigen::MatrixXd Hfd(n, n), Cfd(m, n);
    for (int i = 0; i < n; ++i) {
      const double h = (i % 5 < 2) ? 1e-5 : 1e-3;  // metres for u, newtons for phi
      Eigen::VectorXd xp = x, xm = x;
      xp[i] += h;
      xm[i] -= h;
      gfd[i] = (p.objective(xp.data()) - p.objective(xm.data())) / (2 * h);
      // Hessian of the Lagrangian from the gradient and the constraint Jacobian.
      Eigen::VectorXd gp(n), gm(n), cp(m), cm(m);
      p.gradient(xp.data(), gp.data());
      p.gradient(xm.data(), gm.data());
      Eigen::VectorXd lp = sigma * gp, lm = sigma * gm;
      std::vector<double> jp(p.constraintJacobianNonzeros()), jm(jp.size());
      std::vector<int> rows(jp.size()), cols(jp.size());
      p.constraintJacobianStructure(rows.data(), cols.data());
      p.constraintJacobianValues(xp.data(), jp.data());
      p.constraintJacobianValues(xm.data(), jm.data());
      for (std::size_t e = 0; e < jp.size(); ++e) {
        lp[cols[e]] += lambda[rows[e]] * jp[e];
        lm[cols[e]] += lambda[rows[e]] * jm[e];
      }
      Hfd.col(i) = (lp - lm) / (2 * h);
      p.constraints(xp.data(), cp.data());
      p.constraints(xm.data(), cm.data());
      Cfd.col(i) = (cp - cm) / (2 * h);
    }
    worst_grad = std::max(worst_grad, relError(g, gfd));
    worst_hess = std::max(worst_hess, relError(H, Hfd));
    // The dense lower triangle handed to Ipopt is the same matrix.
    std::vector<double> hv(p.hessianNonzeros());
    std::vector<int> hr(hv.size()), hc(hv.size());
    p.hessianStructure(hr.data(), hc.data());
    p.hessianValues(x.data(), sigma, lambda.data(), hv.data());
    for (std::size_t e = 0; e < hv.size(); ++e) {
      ASSERT_GE(hr[e], hc[e]);
      ASSERT_EQ(hv[e], H(hr[e], hc[e]));
    }
    if (m > 0) {
      std::vector<double> jv(p.constraintJacobianNonzeros());
      std::vector<int> rows(jv.size()), cols(jv.size());
      p.constraintJacobianStructure(rows.data(), cols.data());
      p.constraintJacobianValues(x.data(), jv.data());
      Eigen::MatrixXd C = Eigen::MatrixXd::Zero(m, n);
      for (std::size_t e = 0; e < jv.size(); ++e) C(rows[e], cols[e]) += jv[e];
      worst_jac = std::max(worst_jac, relError(C, Cfd));
    }
    // Least-squares form: 1/2 |r|^2 is the objective, and dr/dx against differences.
    const int nr = p.numResiduals();
    Eigen::VectorXd r(nr);
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Jr(nr, n);
    p.residuals(x.data(), r.data(), Jr.data());
    EXPECT_NEAR(0.5 * r.squaredNorm(), p.objective(x.data()), 1e-12 * p.objective(x.data()));
    Eigen::MatrixXd Jfd(nr, n);
    for (int i = 0; i < n; ++i) {
      const double h = (i % 5 < 2) ? 1e-5 : 1e-3;
      Eigen::VectorXd xp = x, xm = x, rp(nr), rm(nr);
      xp[i] += h;
      xm[i] -= h;
      p.residuals(xp.data(), rp.data(), nullptr);
      p.residuals(xm.data(), rm.data(), nullptr);
      Jfd.col(i) = (rp - rm) / (2 * h);
    }
    worst_lsq = std::max(worst_lsq, relError(Jr, Jfd));
  }
  RecordProperty("worst_gradient_rel_error", std::to_string(worst_grad));
  RecordProperty("worst_hessian_rel_error", std::to_string(worst_hess));
  std::printf(
      "worst relative error: gradient %.2e, constraint Jacobian %.2e, Hessian %.2e, "
      "least-squares Jacobian %.2e\n",
      worst_grad, worst_jac, worst_hess, worst_lsq);
  EXPECT_LE(worst_grad, 1e-6);
  EXPECT_LE(worst_jac, 1e-6);
  EXPECT_LE(worst_hess, 1e-6);
  EXPECT_LE(worst_lsq, 1e-6);
}

TEST(DistributionProblem, TruthIsAZeroResidual) {
  std::mt19937_64 rng(5);
  DistributionProblem p;
  for (const bool jvrc : {false, true}) {
    const auto truth = randomProblem(testRobot(jvrc), 3, rng, &p);
    Eigen::VectorXd x(p.numVariables());
    for (int k = 0; k < 3; ++k) p.encode(k, truth[k].p_W, truth[k].f_W, &x);
    p.rho = 0.0;
    EXPECT_LT(p.objective(x.data()), 1e-18);
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT((p.point(x, k) - truth[k].p_W).norm(), 1e-12);
      EXPECT_LT((p.force(x, k) - truth[k].f_W).norm(), 1e-12);
      // A push: f . n < 0 is phi[2] < 0, inside the upper bound 0.
      EXPECT_LT(x[DistributionProblem::offset(k) + 4], 0.0);
    }
  }
}

TEST(DistributionProblem, ChartsAreRightHandedAndBoundsFollowTheDirection) {
  DistributionProblem p(43, 2);
  p.setNumContacts(2);
  p.setChart(0, Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(0.95, 0.1, 0.2));
  p.setChart(1, Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 0, -2));
  for (int k = 0; k < 2; ++k) {
    const Eigen::Matrix3d R = p.contact(k).R_WChart;
    EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-14);
  }
  p.contact(0).direction = mc::ForceDirection::kPush;
  p.contact(1).direction = mc::ForceDirection::kPull;
  double lo[10], hi[10];
  p.variableBounds(lo, hi);
  EXPECT_EQ(hi[4], 0.0);
  EXPECT_TRUE(std::isinf(lo[4]));
  EXPECT_EQ(lo[9], 0.0);
  EXPECT_TRUE(std::isinf(hi[9]));
  EXPECT_EQ(hi[0], p.contact(0).chart_radius);
  Eigen::VectorXd x = Eigen::VectorXd::Constant(10, 5.0);
  p.clampToBounds(&x);
  EXPECT_EQ(x[4], 0.0);
  EXPECT_EQ(x[9], 5.0);
  EXPECT_EQ(x[0], p.contact(0).chart_radius);
  EXPECT_THROW(p.setNumContacts(3), std::invalid_argument);
  EXPECT_THROW(p.reserve(0, 2), std::invalid_argument);
  EXPECT_THROW(p.reserve(43, mc::kMaxContacts + 1), std::invalid_argument);
}

// Joints that move body a but not body b: the rows only a contact on a shows up in.
int privateRows(const RobotModel& robot, int a, int b) {
  const std::vector<int> ca = robot.chainTo(a), cb = robot.chainTo(b);
  int n = 0;
  for (int j : ca) n += std::find(cb.begin(), cb.end(), j) == cb.end();
  return n;
}

TEST(DistributionProblem, IdentifiabilityRank) {
  std::mt19937_64 rng(17);
  DistributionProblem p;
  test::TestRobot& r = testRobot(false);
  // Counting rows: the base rows see the total wrench (6), the joints above both contacts see
  // nothing more, each contact's private joints see only it. With at least 5 private rows each
  // the two are separable; with fewer than 10 rows in all (6 + private ones) they cannot be.
  int separable = 0, inseparable = 0;
  for (int trial = 0; trial < 2000 && (separable < 20 || inseparable < 10); ++trial) {
    const auto truth = randomProblem(r, 2, rng, &p);
    const int pa = privateRows(r.robot, truth[0].body, truth[1].body);
    const int pb = privateRows(r.robot, truth[1].body, truth[0].body);
    const bool expect_separable = pa >= 5 && pb >= 5;
    const bool expect_inseparable = 6 + pa + pb < 10;
    if (!(expect_separable && separable < 20) && !(expect_inseparable && inseparable < 10))
      continue;
    Eigen::VectorXd x(p.numVariables());
    for (int k = 0; k < 2; ++k) p.encode(k, truth[k].p_W, truth[k].f_W, &x);
    int ranks[2];
    p.contactRanks(x.data(), 1e-3, ranks);
    SCOPED_TRACE(r.robot.bodies[truth[0].body].name + " and " + r.robot.bodies[truth[1].body].name);
    if (expect_separable) {
      ++separable;
      EXPECT_EQ(ranks[0], 5);
      EXPECT_EQ(ranks[1], 5);
    } else {
      ++inseparable;
      EXPECT_LT(std::min(ranks[0], ranks[1]), 5);
    }
    // The same two contacts on one link: their 10 columns map into one 6-D wrench space.
    const Eigen::Vector3d p1 = truth[0].p_W + 0.01 * p.contact(0).R_WChart.col(0);
    p.contact(1) = p.contact(0);
    p.setChart(1, p1, truth[0].n_W);
    p.encode(0, truth[0].p_W, truth[0].f_W, &x);
    p.encode(1, p1, 0.5 * truth[0].f_W, &x);
    p.contactRanks(x.data(), 1e-3, ranks);
    EXPECT_LT(ranks[0], 5);
    EXPECT_LT(ranks[1], 5);
  }
  EXPECT_EQ(separable, 20);
  EXPECT_EQ(inseparable, 10);
  // One contact: always identifiable from the base rows; without force its point is not.
  const auto truth = randomProblem(r, 1, rng, &p);
  Eigen::VectorXd x(5);
  p.encode(0, truth[0].p_W, truth[0].f_W, &x);
  int rank = 0;
  p.contactRanks(x.data(), 1e-3, &rank);
  EXPECT_EQ(rank, 5);
  p.encode(0, truth[0].p_W, Eigen::Vector3d::Zero(), &x);
  p.contactRanks(x.data(), 1e-3, &rank);
  EXPECT_LT(rank, 5);
}

TEST(DistributionProblem, RecenterPutsPointsOnTheMesh) {
  std::mt19937_64 rng(23);
  DistributionProblem p;
  for (const bool jvrc : {false, true}) {
    test::TestRobot& r = testRobot(jvrc);
    for (int trial = 0; trial < 20; ++trial) {
      randomProblem(r, 3, rng, &p);
      Eigen::VectorXd x = randomX(p, rng);
      Eigen::Vector3d f_before[3];
      for (int k = 0; k < 3; ++k) f_before[k] = p.force(x, k);
      p.recenterCharts(*r.surfaces, &x);
      for (int k = 0; k < 3; ++k) {
        const mc::ContactSlot& c = p.contact(k);
        const Eigen::Vector3d p_B = c.R_WL.transpose() * (p.point(x, k) - c.p_WLo);
        EXPECT_LT(r.surfaces->distanceToMesh(c.body, p_B), 1e-3);
        EXPECT_EQ(x[DistributionProblem::offset(k)], 0.0);
        EXPECT_LT((p.force(x, k) - f_before[k]).norm(), 1e-9);
      }
    }
  }
}

TEST(DistributionProblem, EvaluationsDoNotAllocate) {
  std::mt19937_64 rng(29);
  DistributionProblem p;
  test::TestRobot& r = testRobot(false);
  randomProblem(r, 4, rng, &p, true);
  Eigen::VectorXd x = randomX(p, rng);
  const int n = p.numVariables(), m = p.numConstraints();
  Eigen::VectorXd g(n), c(m), lambda = Eigen::VectorXd::Ones(m), r_(p.numResiduals());
  Eigen::VectorXd hv(p.hessianNonzeros()), jv(p.constraintJacobianNonzeros());
  Eigen::VectorXd J(p.numResiduals() * n);
  int ranks[mc::kMaxContacts];
  double lo[40], hi[40];
  g_allocations = 0;
  g_count_allocations = true;
  double sum = 0;
  for (int rep = 0; rep < 3; ++rep) {
    p.setNumContacts(4 - rep);
    sum += p.objective(x.data());
    p.gradient(x.data(), g.data());
    p.constraints(x.data(), c.data());
    p.constraintJacobianValues(x.data(), jv.data());
    p.hessianValues(x.data(), 1.0, lambda.data(), hv.data());
    p.residuals(x.data(), r_.data(), J.data());
    p.contactRanks(x.data(), 1e-3, ranks);
    p.variableBounds(lo, hi);
    p.clampToBounds(&x);
  }
  p.setNumContacts(4);
  p.recenterCharts(*r.surfaces, &x);
  g_count_allocations = false;
  EXPECT_EQ(g_allocations.load(), 0);
  EXPECT_TRUE(std::isfinite(sum));
}

}  // namespace
}  // namespace proprio
