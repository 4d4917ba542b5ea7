#include "proprio/multicontact/problem.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace proprio::mc {

const char* toString(ForceDirection direction) {
  switch (direction) {
    case ForceDirection::kPush:
      return "push";
    case ForceDirection::kPull:
      return "pull";
    case ForceDirection::kEither:
      return "either";
  }
  return "?";
}

namespace {

// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                  const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

Eigen::Vector3d triangleNormal(const TriangleMesh& mesh, int t) {
  const Eigen::Vector3i& tri = mesh.triangles[t];
  const Eigen::Vector3d n = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                                .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
  const double len = n.norm();
  return len > 0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::UnitZ();
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// BodySurfaces

BodySurfaces::BodySurfaces(const RobotModel& robot) {
  const int n = static_cast<int>(robot.bodies.size());
  meshes_.assign(n, nullptr);
  queries_.resize(n);
  for (int b = 0; b < n; ++b) {
    const Body& body = robot.bodies[b];
    const TriangleMesh* mesh =
        !body.mesh_B.empty() ? &body.mesh_B : (!body.hull_B.empty() ? &body.hull_B : nullptr);
    if (!mesh) continue;
    meshes_[b] = mesh;
    queries_[b] = std::make_unique<MeshQuery>(*mesh);
  }
  crossings_.reserve(1024);
}

BodySurfaces::~BodySurfaces() = default;

int BodySurfaces::numBodies() const { return static_cast<int>(meshes_.size()); }

bool BodySurfaces::hasSurface(int body) const {
  return body >= 0 && body < numBodies() && meshes_[body] != nullptr;
}

const TriangleMesh& BodySurfaces::mesh(int body) const {
  static const TriangleMesh kEmpty;
  return hasSurface(body) ? *meshes_[body] : kEmpty;
}

bool BodySurfaces::project(int body, const Eigen::Vector3d& p_B, const Eigen::Vector3d& d_B,
                           Eigen::Vector3d* p_surface_B, Eigen::Vector3d* n_B) const {
  if (!hasSurface(body)) return false;
  crossings_.clear();
  const int hits = queries_[body]->crossLine(p_B, d_B, &crossings_);
  if (hits > 0) {
    const LineCrossing* best = &crossings_[0];
    for (const LineCrossing& c : crossings_)
      if (std::abs(c.t) < std::abs(best->t)) best = &c;
    *p_surface_B = best->p;
    *n_B = best->n;
    return true;
  }
  const LineNearest near = queries_[body]->nearestToLine(p_B, d_B);
  if (!near.valid) return false;
  *p_surface_B = near.p_mesh;
  *n_B = triangleNormal(*meshes_[body], near.triangle);
  return true;
}

double BodySurfaces::distanceToMesh(int body, const Eigen::Vector3d& p_B) const {
  if (!hasSurface(body)) return std::numeric_limits<double>::infinity();
  const TriangleMesh& mesh = *meshes_[body];
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3i& t : mesh.triangles) {
    const Eigen::Vector3d q =
        closestOnTriangle(p_B, mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]);
    best = std::min(best, (q - p_B).norm());
  }
  return best;
}

// ---------------------------------------------------------------------------------------------
// DistributionProblem: set-up and data

DistributionProblem::DistributionProblem(int nv, int max_contacts) { reserve(nv, max_contacts); }

void DistributionProblem::reserve(int nv, int max_contacts) {
  if (nv < 1)
    throw std::invalid_argument("DistributionProblem: nv = " + std::to_string(nv) +
                                ", expected at least 1 row");
  if (max_contacts < 1 || max_contacts > kMaxContacts)
    throw std::invalid_argument(
        "DistributionProblem: max_contacts = " + std::to_string(max_contacts) + ", expected 1.." +
        std::to_string(kMaxContacts));
  nv_ = nv;
  num_contacts_ = 0;
  slots_.assign(max_contacts, ContactSlot());
  for (ContactSlot& s : slots_) s.J_WL.setZero(6, nv);
  tau_.setZero(nv);
  w_.setOnes(nv);
  e_.setZero(nv);
  q_.setZero(nv);
  Jr_.setZero(nv, kVariablesPerContact * max_contacts);
  H_.setZero(kVariablesPerContact * max_contacts, kVariablesPerContact * max_contacts);
}

int DistributionProblem::numConstraints() const {
  int m = 0;
  for (int k = 0; k < num_contacts_; ++k) m += slots_[k].friction_cone ? 1 : 0;
  return m;
}

void DistributionProblem::setNumContacts(int num_contacts) {
  if (num_contacts < 0 || num_contacts > maxContacts())
    throw std::invalid_argument("DistributionProblem: " + std::to_string(num_contacts) +
                                " contacts, expected 0.." + std::to_string(maxContacts()));
  num_contacts_ = num_contacts;
}

void DistributionProblem::setChart(int k, const Eigen::Vector3d& p_WC, const Eigen::Vector3d& n_W) {
  ContactSlot& s = slots_[k];
  const double len = n_W.norm();
  const Eigen::Vector3d n = len > 0 ? Eigen::Vector3d(n_W / len) : Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d a =
      std::abs(n.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY();
  const Eigen::Vector3d t1 = (a - a.dot(n) * n).normalized();
  s.p_WChart = p_WC;
  s.R_WChart.col(0) = t1;
  s.R_WChart.col(1) = n.cross(t1);
  s.R_WChart.col(2) = n;
}

Eigen::Vector3d DistributionProblem::point(const Eigen::VectorXd& x, int k) const {
  const ContactSlot& s = slots_[k];
  const int o = offset(k);
  return s.p_WChart + s.R_WChart.col(0) * x[o] + s.R_WChart.col(1) * x[o + 1];
}

Eigen::Vector3d DistributionProblem::force(const Eigen::VectorXd& x, int k) const {
  return slots_[k].R_WChart * x.segment<3>(offset(k) + 2);
}

void DistributionProblem::encode(int k, const Eigen::Vector3d& p_W, const Eigen::Vector3d& f_W,
                                 Eigen::VectorXd* x) const {
  const ContactSlot& s = slots_[k];
  const int o = offset(k);
  const Eigen::Vector3d d = s.R_WChart.transpose() * (p_W - s.p_WChart);
  (*x)[o] = d.x();
  (*x)[o + 1] = d.y();
  x->segment<3>(o + 2) = s.R_WChart.transpose() * f_W;
}

void DistributionProblem::variableBounds(double* lo, double* hi) const {
  const double inf = std::numeric_limits<double>::infinity();
  for (int k = 0; k < num_contacts_; ++k) {
    const ContactSlot& s = slots_[k];
    const int o = offset(k);
    lo[o] = lo[o + 1] = -s.chart_radius;
    hi[o] = hi[o + 1] = s.chart_radius;
    lo[o + 2] = lo[o + 3] = -inf;
    hi[o + 2] = hi[o + 3] = inf;
    lo[o + 4] = s.direction == ForceDirection::kPull ? 0.0 : -inf;
    hi[o + 4] = s.direction == ForceDirection::kPush ? 0.0 : inf;
  }
}

void DistributionProblem::clampToBounds(Eigen::VectorXd* x) const {
  for (int k = 0; k < num_contacts_; ++k) {
    const ContactSlot& s = slots_[k];
    const int o = offset(k);
    for (int i = 0; i < 2; ++i)
      (*x)[o + i] = std::clamp((*x)[o + i], -s.chart_radius, s.chart_radius);
    if (s.direction == ForceDirection::kPush) (*x)[o + 4] = std::min((*x)[o + 4], 0.0);
    if (s.direction == ForceDirection::kPull) (*x)[o + 4] = std::max((*x)[o + 4], 0.0);
  }
}

// ---------------------------------------------------------------------------------------------
// Evaluation

// e_ = W (tau - sum_k J_k^T w_k), q_ = W e_ (the weighted residual's pull on each row), and the
// per-contact wrench derivatives dw_k/dx_k (6 x 5) in dw_[k].
void DistributionProblem::wrenchResidual(const double* x) const {
  e_ = tau_;
  for (int k = 0; k < num_contacts_; ++k) {
    const ContactSlot& s = slots_[k];
    const int o = offset(k);
    const Eigen::Map<const Eigen::Vector3d> phi(x + o + 2);
    const Eigen::Vector3d t1 = s.R_WChart.col(0), t2 = s.R_WChart.col(1);
    const Eigen::Vector3d r = s.p_WChart - s.p_WLo + t1 * x[o] + t2 * x[o + 1];
    const Eigen::Vector3d f = s.R_WChart * phi;
    Eigen::Matrix<double, 6, 1> w;
    w.head<3>() = r.cross(f);
    w.tail<3>() = f;
    e_.noalias() -= s.J_WL.transpose() * w;
    Eigen::Matrix<double, 6, 5>& D = dw_[k];
    D.block<3, 1>(0, 0) = t1.cross(f);
    D.block<3, 1>(0, 1) = t2.cross(f);
    D.block<3, 2>(3, 0).setZero();
    for (int b = 0; b < 3; ++b) D.block<3, 1>(0, 2 + b) = r.cross(s.R_WChart.col(b));
    D.block<3, 3>(3, 2) = s.R_WChart;
  }
  e_.array() *= w_.array();
  q_.array() = e_.array() * w_.array();
}

// Jr_ (nv x 5K) = d e_ / dx = -W J_k^T dw_k per contact. @pre wrenchResidual(x) was called.
void DistributionProblem::fillResidualJacobian() const {
  for (int k = 0; k < num_contacts_; ++k) {
    auto block = Jr_.block(0, offset(k), nv_, kVariablesPerContact);
    block.noalias() = -(slots_[k].J_WL.transpose() * dw_[k]);
    block.array().colwise() *= w_.array();
  }
}

double DistributionProblem::objective(const double* x) const {
  wrenchResidual(x);
  double reg = 0.0;
  for (int k = 0; k < num_contacts_; ++k)
    reg += Eigen::Map<const Eigen::Vector3d>(x + offset(k) + 2).squaredNorm();
  return 0.5 * e_.squaredNorm() + 0.5 * rho * reg;
}

void DistributionProblem::gradient(const double* x, double* grad) const {
  wrenchResidual(x);
  for (int k = 0; k < num_contacts_; ++k) {
    const int o = offset(k);
    // d(1/2 |e|^2)/dx_k = -(W J^T dw)^T e = -dw^T (J q)
    const Eigen::Matrix<double, 6, 1> Jq = slots_[k].J_WL * q_;
    Eigen::Map<Eigen::Matrix<double, 5, 1>> g(grad + o);
    g.noalias() = -(dw_[k].transpose() * Jq);
    g.tail<3>() += rho * Eigen::Map<const Eigen::Vector3d>(x + o + 2);
  }
}

void DistributionProblem::constraints(const double* x, double* c) const {
  int i = 0;
  for (int k = 0; k < num_contacts_; ++k) {
    const ContactSlot& s = slots_[k];
    if (!s.friction_cone) continue;
    const double* phi = x + offset(k) + 2;
    c[i++] = phi[0] * phi[0] + phi[1] * phi[1] - s.mu * s.mu * phi[2] * phi[2];
  }
}

void DistributionProblem::constraintJacobianStructure(int* rows, int* cols) const {
  int i = 0, nz = 0;
  for (int k = 0; k < num_contacts_; ++k) {
    if (!slots_[k].friction_cone) continue;
    for (int b = 0; b < 3; ++b) {
      rows[nz] = i;
      cols[nz] = offset(k) + 2 + b;
      ++nz;
    }
    ++i;
  }
}

void DistributionProblem::constraintJacobianValues(const double* x, double* values) const {
  int nz = 0;
  for (int k = 0; k < num_contacts_; ++k) {
    const ContactSlot& s = slots_[k];
    if (!s.friction_cone) continue;
    const double* phi = x + offset(k) + 2;
    values[nz++] = 2.0 * phi[0];
    values[nz++] = 2.0 * phi[1];
    values[nz++] = -2.0 * s.mu * s.mu * phi[2];
  }
}

int DistributionProblem::hessianNonzeros() const {
  const int n = numVariables();
  return n * (n + 1) / 2;
}

void DistributionProblem::hessianStructure(int* rows, int* cols) const {
  const int n = numVariables();
  int nz = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j <= i; ++j) {
      rows[nz] = i;
      cols[nz] = j;
      ++nz;
    }
}

void DistributionProblem::hessianInto(const double* x, double sigma, const double* lambda) const {
  const int n = numVariables();
  wrenchResidual(x);
  fillResidualJacobian();
  auto H = H_.topLeftCorner(n, n);
  H.noalias() = sigma * (Jr_.leftCols(n).transpose() * Jr_.leftCols(n));
  int i = 0;
  for (int k = 0; k < num_contacts_; ++k) {
    const ContactSlot& s = slots_[k];
    const int o = offset(k);
    // sum_i e_i d2e_i/(du_a dphi_b) = -(J_w q) . (t_a x R_b)
    const Eigen::Vector3d sw = s.J_WL.topRows<3>() * q_;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 3; ++b) {
        const double h = -sigma * sw.dot(s.R_WChart.col(a).cross(s.R_WChart.col(b)));
        H(o + a, o + 2 + b) += h;
        H(o + 2 + b, o + a) += h;
      }
    for (int b = 0; b < 3; ++b) H(o + 2 + b, o + 2 + b) += sigma * rho;
    if (s.friction_cone) {
      const double l = lambda ? lambda[i] : 0.0;
      H(o + 2, o + 2) += 2.0 * l;
      H(o + 3, o + 3) += 2.0 * l;
      H(o + 4, o + 4) -= 2.0 * s.mu * s.mu * l;
      ++i;
    }
  }
}

void DistributionProblem::hessianValues(const double* x, double sigma, const double* lambda,
                                        double* values) const {
  hessianInto(x, sigma, lambda);
  const int n = numVariables();
  int nz = 0;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c <= r; ++c) values[nz++] = H_(r, c);
}

void DistributionProblem::hessian(const double* x, double sigma, const double* lambda,
                                  Eigen::MatrixXd* H) const {
  hessianInto(x, sigma, lambda);
  const int n = numVariables();
  *H = H_.topLeftCorner(n, n);
}

void DistributionProblem::residuals(const double* x, double* r, double* jacobian_row_major) const {
  wrenchResidual(x);
  const int n = numVariables();
  const double sr = std::sqrt(rho);
  Eigen::Map<Eigen::VectorXd>(r, nv_) = e_;
  for (int k = 0; k < num_contacts_; ++k)
    for (int b = 0; b < 3; ++b) r[nv_ + 3 * k + b] = sr * x[offset(k) + 2 + b];
  if (!jacobian_row_major) return;
  fillResidualJacobian();
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(
      jacobian_row_major, numResiduals(), n);
  J.topRows(nv_) = Jr_.leftCols(n);
  J.bottomRows(3 * num_contacts_).setZero();
  for (int k = 0; k < num_contacts_; ++k)
    for (int b = 0; b < 3; ++b) J(nv_ + 3 * k + b, offset(k) + 2 + b) = sr;
}

// ---------------------------------------------------------------------------------------------
// Identifiability

namespace {
constexpr int kMaxN = kMaxContacts * kVariablesPerContact;
using SmallMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kMaxN, kMaxN>;

int numericalRank(const SmallMatrix& gram, double threshold_sq) {
  if (gram.rows() == 0) return 0;
  Eigen::SelfAdjointEigenSolver<SmallMatrix> eig(gram, Eigen::EigenvaluesOnly);
  int rank = 0;
  for (int i = 0; i < eig.eigenvalues().size(); ++i) rank += eig.eigenvalues()[i] > threshold_sq;
  return rank;
}
}  // namespace

void DistributionProblem::contactRanks(const double* x, double rel_tol, int* ranks) const {
  const int n = numVariables();
  if (n == 0) return;
  wrenchResidual(x);
  fillResidualJacobian();
  auto A = Jr_.leftCols(n);
  SmallMatrix gram = A.transpose() * A;
  // Normalize the columns (scale-free test): G_ij / sqrt(G_ii G_jj).
  Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kMaxN, 1> scale(n);
  for (int i = 0; i < n; ++i) scale[i] = gram(i, i) > 0 ? 1.0 / std::sqrt(gram(i, i)) : 0.0;
  gram = scale.asDiagonal() * gram * scale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<SmallMatrix> eig(gram, Eigen::EigenvaluesOnly);
  const double largest = std::max(eig.eigenvalues().maxCoeff(), 0.0);
  const double threshold_sq = rel_tol * rel_tol * largest;
  int rank_all = 0;
  for (int i = 0; i < n; ++i) rank_all += eig.eigenvalues()[i] > threshold_sq;
  const int m = n - kVariablesPerContact;
  SmallMatrix sub(m, m);
  for (int k = 0; k < num_contacts_; ++k) {
    const int o = offset(k);
    for (int i = 0, si = 0; i < n; ++i) {
      if (i >= o && i < o + kVariablesPerContact) continue;
      for (int j = 0, sj = 0; j < n; ++j) {
        if (j >= o && j < o + kVariablesPerContact) continue;
        sub(si, sj++) = gram(i, j);
      }
      ++si;
    }
    ranks[k] = rank_all - numericalRank(sub, threshold_sq);
  }
}

// ---------------------------------------------------------------------------------------------
// Surface

double DistributionProblem::recenterCharts(const BodySurfaces& surfaces, Eigen::VectorXd* x) {
  double moved = 0.0;
  for (int k = 0; k < num_contacts_; ++k) {
    const ContactSlot& s = slots_[k];
    if (!surfaces.hasSurface(s.body)) continue;
    const Eigen::Vector3d p_W = point(*x, k);
    const Eigen::Vector3d f_W = force(*x, k);
    const Eigen::Vector3d p_B = s.R_WL.transpose() * (p_W - s.p_WLo);
    const Eigen::Vector3d d_B = s.R_WL.transpose() * s.R_WChart.col(2);
    Eigen::Vector3d q_B, n_B;
    if (!surfaces.project(s.body, p_B, d_B, &q_B, &n_B)) continue;
    const Eigen::Vector3d q_W = s.p_WLo + s.R_WL * q_B;
    moved = std::max(moved, (q_W - p_W).norm());
    setChart(k, q_W, s.R_WL * n_B);
    encode(k, q_W, f_W, x);
  }
  return moved;
}

}  // namespace proprio::mc
