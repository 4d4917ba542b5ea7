#pragma once
/// @file
/// The wrench-distribution problem of method.md section 6 as plain data with its exact
/// derivatives, and the link surfaces the contact points live on.
///
/// Problem. Rows: the nv generalized-force rows (6 base rows, then one per independent joint).
/// Contact k on body L_k carries a pure force f_k at a point p_k on L_k's surface; its generalized
/// force is J_k(p_k)^T f_k = J_WL^T [ (p_k - o_WL) x f_k ; f_k ] (J_WL: rows [w; v of the body
/// origin] in W). The objective is
///
///     1/2 || W (tau_delta - sum_k J_k(p_k)^T f_k) ||^2 + rho/2 sum_k ||f_k||^2
///
/// with W = diag(weights).
///
/// Surface representation: a triangle-local chart re-projected between solves. Each contact
/// carries a chart: an origin c_k on the link's mesh, the outward normal n_k of the triangle
/// there and two tangents t1_k, t2_k (R_k = [t1 t2 n], right-handed, in W). The unknowns of
/// contact k are its chart coordinates u_k (2, metres: p_k = c_k + t1 u_1 + t2 u_2) and its force
/// in the chart frame phi_k (3, newtons: f_k = R_k phi_k, phi_k[2] = f_k . n_k). Layout of x:
/// [u_0 (2), phi_0 (3), u_1, phi_1, ...], 5 per contact. Bounds:
///  - |u_i| <= chart_radius (the chart is trusted that far from its origin);
///  - unilateral: phi[2] <= 0 (push: the environment pushes on the robot, f . n <= 0), >= 0
///    (pull) or free (either).
/// Constraints (only with a friction cone): c_k = phi_0^2 + phi_1^2 - mu^2 phi_2^2 <= 0.
/// Within one solve the point moves in the plane of its chart's triangle; recenterCharts()
/// projects each point back onto the mesh and rebuilds the chart there (solveOnSurface() in
/// solver.h alternates the two), so the reported point lies on the mesh.
///
/// Every evaluation is exact (the generalized force is bilinear in (u, phi)), allocation-free
/// after reserve(), and uses internal scratch: a DistributionProblem is not safe to evaluate from
/// two threads at once.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <vector>

#include "proprio/core/mesh_query.h"
#include "proprio/core/robot_model.h"

namespace proprio::mc {

/// The most contacts a problem holds (compile-time, so the rank test needs no heap).
constexpr int kMaxContacts = 8;
/// Unknowns per contact: chart coordinates (2) and force (3).
constexpr int kVariablesPerContact = 5;

/// Unilateral constraint on a contact force, against the outward surface normal n.
enum class ForceDirection {
  kPush,   ///< f . n <= 0: the environment pushes on the robot
  kPull,   ///< f . n >= 0: the environment pulls the robot (a hand, a strap)
  kEither  ///< no sign constraint
};
const char* toString(ForceDirection direction);

/// The surfaces of every body of a robot, in the body frames: the link cover (mesh_B), or its
/// convex hull when the cover is empty, with a line query over it. Built once from a RobotModel,
/// which must outlive it (the meshes are referenced, not copied). project() uses internal
/// scratch: one BodySurfaces per thread.
class BodySurfaces {
 public:
  /// Builds one MeshQuery per body with a surface. Cost: O(n log n) in each mesh's triangles
  /// (milliseconds for a humanoid).
  /// @throws std::invalid_argument for a mesh with a vertex index out of range.
  explicit BodySurfaces(const RobotModel& robot);
  ~BodySurfaces();
  BodySurfaces(const BodySurfaces&) = delete;
  BodySurfaces& operator=(const BodySurfaces&) = delete;

  /// Bodies of the robot it was built from.
  int numBodies() const;
  /// True when body b has a mesh (or hull) to put a contact point on.
  bool hasSurface(int body) const;
  /// The triangle mesh points of body b are projected onto, in the body frame.
  const TriangleMesh& mesh(int body) const;

  /// Projects p_B onto body b's surface along the line p_B + t d_B (d_B unit): the crossing with
  /// the smallest |t|; when the line misses the mesh, the mesh point nearest to the line. Writes
  /// the surface point and the outward unit normal of its triangle (body frame). Returns false
  /// (outputs untouched) when the body has no surface. No allocation. Cost: O(log n) typically.
  /// @pre 0 <= body < numBodies(), |d_B| = 1.
  bool project(int body, const Eigen::Vector3d& p_B, const Eigen::Vector3d& d_B,
               Eigen::Vector3d* p_surface_B, Eigen::Vector3d* n_B) const;

  /// Distance from p_B to body b's triangle mesh (exact, brute force over the triangles: O(n);
  /// for checks and tests, not for the per-sample path). Infinity without a surface.
  double distanceToMesh(int body, const Eigen::Vector3d& p_B) const;

 private:
  std::vector<const TriangleMesh*> meshes_;  // per body; null without a surface
  std::vector<std::unique_ptr<MeshQuery>> queries_;
  mutable std::vector<LineCrossing> crossings_;  // reserved at construction
};

/// One contact of the problem: its link, the link's Jacobian and pose, its chart and its
/// constraints. Filled by the caller (the estimator, a test); the problem never changes it except
/// through setChart() / recenterCharts().
struct ContactSlot {
  int body = -1;  ///< index into RobotModel::bodies
  /// Body Jacobian, rows [w; v of the body origin] in W, 6 x nv (sized by reserve()).
  Eigen::Matrix<double, 6, Eigen::Dynamic> J_WL;
  Eigen::Vector3d p_WLo = Eigen::Vector3d::Zero();     ///< body origin o_WL, in W
  Eigen::Matrix3d R_WL = Eigen::Matrix3d::Identity();  ///< body orientation in W
  ForceDirection direction = ForceDirection::kPush;
  bool friction_cone = false;
  double mu = 0.7;
  /// Chart: origin on the mesh, and R_WChart = [t1 t2 n] (n the outward normal), in W. Set
  /// through DistributionProblem::setChart().
  Eigen::Vector3d p_WChart = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_WChart = Eigen::Matrix3d::Identity();
  double chart_radius = 0.03;  ///< bound on |u_i|, metres
};

class DistributionProblem {
 public:
  /// An empty problem (no rows, no contacts); call reserve() before use.
  DistributionProblem() = default;
  /// Same as reserve(nv, max_contacts).
  DistributionProblem(int nv, int max_contacts);

  /// Sizes every buffer for nv rows and up to max_contacts contacts, and sets 0 contacts,
  /// tau_delta = 0, weights = 1. The only call that allocates.
  /// @throws std::invalid_argument when nv < 1 or max_contacts is outside [1, kMaxContacts].
  void reserve(int nv, int max_contacts);

  /// Rows of tau_delta (the robot's nv), as reserved.
  int numRows() const { return nv_; }
  /// Contact slots reserved (the most contacts setNumContacts() accepts).
  int maxContacts() const { return static_cast<int>(slots_.size()); }
  /// Active contacts: slots 0..numContacts()-1 take part in every evaluation.
  int numContacts() const { return num_contacts_; }
  /// Number of unknowns: 5 per contact.
  int numVariables() const { return kVariablesPerContact * num_contacts_; }
  /// Number of inequality constraints c(x) <= 0: one per contact with a friction cone.
  int numConstraints() const;
  /// Offset of contact k's unknowns in x (u_k at offset, phi_k at offset + 2).
  static int offset(int k) { return kVariablesPerContact * k; }

  /// Sets the number of active contacts (slots 0..K-1). No allocation.
  /// @throws std::invalid_argument when K is outside [0, maxContacts()].
  void setNumContacts(int num_contacts);
  /// Contact slot k (0 <= k < maxContacts()); fill body, J_WL (in place: it is 6 x nv already,
  /// assigning a matrix of another size would allocate), p_WLo, R_WL, direction, cone, then the
  /// chart with setChart(). No bounds check.
  ContactSlot& contact(int k) { return slots_[k]; }
  const ContactSlot& contact(int k) const { return slots_[k]; }

  /// The residual to distribute, size nv.
  Eigen::VectorXd& tauDelta() { return tau_; }
  const Eigen::VectorXd& tauDelta() const { return tau_; }
  /// Row weights W (the diagonal), size nv, positive.
  Eigen::VectorXd& weights() { return w_; }
  const Eigen::VectorXd& weights() const { return w_; }
  /// Regularization rho >= 0 on sum ||f_k||^2.
  double rho = 1e-6;

  /// Sets contact k's chart at p_WC (a point on the mesh) with outward normal n_W (normalized
  /// here); the tangents are a deterministic orthonormal completion. No allocation.
  void setChart(int k, const Eigen::Vector3d& p_WC, const Eigen::Vector3d& n_W);

  /// Contact k's point p_k = c_k + T_k u_k and force f_k = R_k phi_k, in W, from x.
  Eigen::Vector3d point(const Eigen::VectorXd& x, int k) const;
  Eigen::Vector3d force(const Eigen::VectorXd& x, int k) const;
  /// Writes contact k's unknowns into x from a point (projected onto the chart's plane) and a
  /// force, both in W. @pre x has numVariables() entries.
  void encode(int k, const Eigen::Vector3d& p_W, const Eigen::Vector3d& f_W,
              Eigen::VectorXd* x) const;

  /// Variable bounds (chart radius, unilateral sign; +-infinity where free), each of size
  /// numVariables().
  void variableBounds(double* x_lower, double* x_upper) const;
  /// Clamps x into the variable bounds (a feasible start). No allocation.
  void clampToBounds(Eigen::VectorXd* x) const;

  /// Objective 1/2 ||W(tau - sum J^T f)||^2 + rho/2 sum ||f||^2. O(K nv).
  double objective(const double* x) const;
  /// Its gradient (numVariables() entries). O(K nv).
  void gradient(const double* x, double* grad) const;
  /// Friction-cone constraints c_k(x) = phi_0^2 + phi_1^2 - mu^2 phi_2^2 (numConstraints()
  /// entries, in contact order, only contacts with a cone). Feasible: c <= 0.
  void constraints(const double* x, double* c) const;
  /// Sparsity of the constraint Jacobian: 3 entries per constraint (its contact's phi), in
  /// (row, column) pairs; constraintJacobianNonzeros() entries each.
  int constraintJacobianNonzeros() const { return 3 * numConstraints(); }
  void constraintJacobianStructure(int* rows, int* cols) const;
  /// Constraint Jacobian values in the order of constraintJacobianStructure().
  void constraintJacobianValues(const double* x, double* values) const;
  /// Hessian of the Lagrangian sigma * objective + sum_i lambda_i c_i as the dense lower triangle
  /// (row >= column), row by row: hessianNonzeros() = n (n + 1) / 2 entries, n = numVariables().
  /// O(K^2 nv).
  int hessianNonzeros() const;
  void hessianStructure(int* rows, int* cols) const;
  /// @param lambda numConstraints() multipliers (may be null when there are none).
  void hessianValues(const double* x, double sigma, const double* lambda, double* values) const;
  /// The same Hessian as a dense symmetric matrix (tests, small problems). @pre H is n x n.
  void hessian(const double* x, double sigma, const double* lambda, Eigen::MatrixXd* H) const;

  /// Least-squares form: objective = 1/2 ||r(x)||^2 with r = [W(tau - sum J^T f); sqrt(rho) phi]
  /// (numResiduals() = nv + 3K entries). Writes r and, when jacobian is not null, dr/dx row-major
  /// (numResiduals() x numVariables()). O(K nv).
  int numResiduals() const { return nv_ + 3 * num_contacts_; }
  void residuals(const double* x, double* r, double* jacobian_row_major) const;

  /// Identifiability: for each contact the rank of its 5 columns of dr/dx (weighted rows only)
  /// once the span of every other contact's columns is projected out: rank(all) - rank(all but
  /// k), columns normalized, singular values against rel_tol times the largest. 5 means
  /// identifiable; less means its point and force cannot be told apart from the others (e.g. two
  /// contacts on one link) or are ill-defined (no force: no point). Writes numContacts() ranks.
  /// No allocation. O(K^4 + K^2 nv).
  void contactRanks(const double* x, double rel_tol, int* ranks) const;

  /// Re-centres every chart on its link's mesh: projects p_k along the chart normal onto the
  /// surface, rebuilds the chart there (new origin, the new triangle's normal) and re-expresses
  /// x in it (u = 0, the same force in W). Returns the largest distance a point moved (metres).
  /// Contacts whose body has no surface keep their chart. No allocation.
  double recenterCharts(const BodySurfaces& surfaces, Eigen::VectorXd* x);

 private:
  void wrenchResidual(const double* x) const;  // e_, q_ and dw_ at x
  void fillResidualJacobian() const;           // Jr_ from dw_
  void hessianInto(const double* x, double sigma, const double* lambda) const;  // H_

  int nv_ = 0;
  int num_contacts_ = 0;
  std::vector<ContactSlot> slots_;
  Eigen::VectorXd tau_, w_;
  // Scratch (mutable: evaluations are const), sized by reserve().
  mutable Eigen::VectorXd e_, q_;                         // W(tau - sum J^T w), W e
  mutable Eigen::Matrix<double, 6, 5> dw_[kMaxContacts];  // d w_k / d x_k
  mutable Eigen::MatrixXd Jr_;                            // nv x 5 max_contacts
  mutable Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0,
                        kMaxContacts * kVariablesPerContact, kMaxContacts * kVariablesPerContact>
      H_;
};

}  // namespace proprio::mc
