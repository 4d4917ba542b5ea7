// One solve of the distribution problem (method.md section 6) on the project's 37-DoF humanoid
// (43 rows), with 2 contacts (both elbows) or 3 (both elbows and the head), each solver started
// from a guess near the truth (points 5 mm, forces 20 % and 3 N off: what a warm start or the
// linear guess gives). Counters: the median and the 99th percentile of the single-solve times
// (microseconds, wall clock and this thread's CPU time: on a loaded machine the wall clock also
// counts other processes), the mean iterations and the fraction converged.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <ctime>
#include <random>
#include <string>
#include <vector>

#include "proprio/core/multibody.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/multicontact/solver.h"
#include "proprio/solvers/registry.h"

namespace {

using proprio::mc::DistributionProblem;

struct Bench {
  proprio::RobotModel robot;
  std::unique_ptr<proprio::Multibody> model;
  std::unique_ptr<proprio::MultibodyWorkspace> ws;
};

Bench& bench() {
  static Bench b = [] {
    Bench out;
    out.robot = proprio::loadUrdf(std::string(PROPRIO_MODELS_DIR) +
                                  "/proprio_humanoid/urdf/proprio_humanoid.urdf");
    out.model = std::make_unique<proprio::Multibody>(out.robot);
    out.ws = std::make_unique<proprio::MultibodyWorkspace>(*out.model);
    proprio::RobotState s = proprio::RobotState::zero(out.robot);
    s.X_WB.translation() = Eigen::Vector3d(0, 0, 0.8);
    // Arms forward and bent, as in the paper's experiments.
    for (const char* j : {"r_shoulder_pitch", "l_shoulder_pitch"})
      s.q[out.robot.joints[out.robot.jointIndex(j)].coordinate] = -0.6;
    for (const char* j : {"r_elbow", "l_elbow"})
      s.q[out.robot.joints[out.robot.jointIndex(j)].coordinate] = -0.8;
    proprio::setState(*out.model, *out.ws, s);
    return out;
  }();
  return b;
}

// Contact k on `link` at the mesh vertex farthest along dir_B, pulled with f_B (body frame, 25-30 N
// along dir_B: f points out of the surface; the outward normal at the vertex is taken as dir_B).
void addContact(Bench& b, DistributionProblem* p, int k, const char* link,
                const Eigen::Vector3d& dir_B, const Eigen::Vector3d& f_B, Eigen::Vector3d* p_W,
                Eigen::Vector3d* n_W, Eigen::Vector3d* f_W) {
  proprio::mc::ContactSlot& c = p->contact(k);
  c.body = b.robot.bodyIndex(link);
  const Eigen::Isometry3d X_WL = proprio::calcBodyPose(*b.model, *b.ws, c.body);
  proprio::calcBodyJacobian(*b.model, *b.ws, c.body, &c.J_WL);
  c.p_WLo = X_WL.translation();
  c.R_WL = X_WL.linear();
  c.direction = proprio::mc::ForceDirection::kPull;
  const proprio::TriangleMesh& mesh = b.robot.bodies[c.body].mesh_B;
  Eigen::Vector3d best = mesh.vertices[0];
  for (const auto& v : mesh.vertices)
    if (v.dot(dir_B) > best.dot(dir_B)) best = v;
  *p_W = X_WL * best;
  *n_W = X_WL.linear() * dir_B;
  *f_W = X_WL.linear() * f_B;
  p->setChart(k, *p_W, *n_W);
  Eigen::Matrix<double, 6, 1> w;
  w << (*p_W - c.p_WLo).cross(*f_W), *f_W;
  p->tauDelta() += c.J_WL.transpose() * w;
}

// CPU time of this thread: on a shared machine the wall clock also counts other processes.
double threadCpuMicros() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e6 * ts.tv_sec + 1e-3 * ts.tv_nsec;
}

void BM_Solve(benchmark::State& state, const std::string& solver_name, int contacts) {
  Bench& b = bench();
  DistributionProblem p(b.robot.nv(), 4);
  p.setNumContacts(contacts);
  p.tauDelta().setZero();
  p.weights().setConstant(2.0);
  p.rho = 1e-6;
  const char* links[3] = {"r_elbow_link", "l_elbow_link", "head_link"};
  const Eigen::Vector3d dirs[3] = {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(1, 0, 0),
                                   Eigen::Vector3d(1, 0, 0)};
  const Eigen::Vector3d forces_B[3] = {Eigen::Vector3d(25, 6, 8), Eigen::Vector3d(24, -5, -9),
                                       Eigen::Vector3d(28, 3, 2)};
  std::vector<Eigen::Vector3d> p_W(contacts), n_W(contacts), forces(contacts);
  for (int k = 0; k < contacts; ++k)
    addContact(b, &p, k, links[k], dirs[k], forces_B[k], &p_W[k], &n_W[k], &forces[k]);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::VectorXd guess(p.numVariables());
  for (int k = 0; k < contacts; ++k) {
    const Eigen::Vector3d f =
        forces[k] * (1.0 + 0.2 * u(rng)) + 3.0 * Eigen::Vector3d(u(rng), u(rng), u(rng));
    p.encode(k, p_W[k], f, &guess);
    guess[DistributionProblem::offset(k)] += 0.005 * u(rng);
    guess[DistributionProblem::offset(k) + 1] += 0.005 * u(rng);
  }
  p.clampToBounds(&guess);

  auto solver = proprio::solvers::makeSolver(solver_name);
  proprio::mc::SolverOptions options;
  options.time_budget_ms = 0;  // timed here, not cut short
  solver->setup(p, options);
  Eigen::VectorXd x = guess;
  std::vector<double> times, cpu_times;
  times.reserve(1 << 20);
  cpu_times.reserve(1 << 20);
  double iterations = 0, converged = 0;
  for (auto _ : state) {
    x = guess;
    const double c0 = threadCpuMicros();
    const auto t0 = std::chrono::steady_clock::now();
    const proprio::mc::SolveResult r = solver->solve(p, &x);
    const auto t1 = std::chrono::steady_clock::now();
    const double c1 = threadCpuMicros();
    benchmark::DoNotOptimize(x.data());
    if (times.size() < times.capacity()) {
      times.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      cpu_times.push_back(c1 - c0);
    }
    iterations += r.iterations;
    converged += r.status == proprio::mc::SolveStatus::kConverged;
  }
  const auto at = [](std::vector<double>& v, double q) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[std::min(v.size() - 1, std::size_t(q * v.size()))];
  };
  state.counters["median_us"] = at(times, 0.5);
  state.counters["p99_us"] = at(times, 0.99);
  state.counters["cpu_median_us"] = at(cpu_times, 0.5);
  state.counters["cpu_p99_us"] = at(cpu_times, 0.99);
  state.counters["iterations"] = iterations / std::max<double>(1, times.size());
  state.counters["converged"] = converged / std::max<double>(1, times.size());
}

// The per-sample work around a solve: the identifiability rank and one re-projection of every
// chart onto the link meshes (3 contacts).
void BM_RankAndRecenter(benchmark::State& state) {
  Bench& b = bench();
  static const proprio::mc::BodySurfaces surfaces(b.robot);
  DistributionProblem p(b.robot.nv(), 4);
  p.setNumContacts(3);
  const char* links[3] = {"r_elbow_link", "l_elbow_link", "head_link"};
  const Eigen::Vector3d f_B(25, 6, 8);
  Eigen::VectorXd x(15);
  for (int k = 0; k < 3; ++k) {
    Eigen::Vector3d p_W, n_W, f_W;
    addContact(b, &p, k, links[k], Eigen::Vector3d::UnitX(), f_B, &p_W, &n_W, &f_W);
    p.encode(k, p_W, f_W, &x);
  }
  int ranks[4];
  for (auto _ : state) {
    p.contactRanks(x.data(), 1e-3, ranks);
    x[0] += 1e-4;  // off the mesh, so the projection has work to do
    benchmark::DoNotOptimize(p.recenterCharts(surfaces, &x));
  }
  state.counters["rank0"] = ranks[0];
}
BENCHMARK(BM_RankAndRecenter)->Unit(benchmark::kMicrosecond);

const bool kRegistered = [] {
  for (const char* name : {"ceres", "ipopt"})
    for (int contacts : {2, 3})
      benchmark::RegisterBenchmark(
          ("BM_Solve/" + std::string(name) + "/" + std::to_string(contacts)).c_str(),
          [name, contacts](benchmark::State& st) { BM_Solve(st, name, contacts); })
          ->Unit(benchmark::kMicrosecond);
  return true;
}();

}  // namespace
