#include "proprio/core/plant.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

#include "plant_integrator.h"
#include "simbody_robot.h"

namespace proprio {

using detail::toEigen;
using detail::toSim;

// ---------------------------------------------------------------------------------------------
// External force profile

namespace {

double envelope(const ExternalForce& e, double t) {
  if (t < e.start || t > e.end) return 0.0;
  if (e.ramp <= 0.0) return 1.0;
  const double up = (t - e.start) / e.ramp;
  const double down = std::isfinite(e.end) ? (e.end - t) / e.ramp : 1.0;
  return std::clamp(std::min(up, down), 0.0, 1.0);
}

}  // namespace

Eigen::Vector3d ExternalForce::at(double t) const {
  const double s = envelope(*this, t);
  if (s <= 0.0) return Eigen::Vector3d::Zero();
  if (!turns) return s * f;
  const double u = std::clamp((t - start) / (end - start), 0.0, 1.0);
  return s * (f + u * (turn_to - f));
}

bool ExternalForce::active(double t) const { return envelope(*this, t) > 0.0; }

// ---------------------------------------------------------------------------------------------
// Noise

NoiseConfig NoiseConfig::none() { return NoiseConfig{}; }

NoiseConfig NoiseConfig::realistic() {
  NoiseConfig n;
  n.preset = Preset::kRealistic;
  return n;
}

NoiseFigures NoiseConfig::figures() const {
  NoiseFigures f;
  if (preset == Preset::kRealistic) {
    f.encoder_resolution = 2.0 * M_PI / 131072.0;
    f.encoder_noise = 0.0;
    f.velocity_noise = 1e-3;
    f.torque_noise = 0.1;
    f.torque_bias = 0.2;
    f.ft_force_noise = 0.3;
    f.ft_torque_noise = 0.02;
    f.gyro_noise = 1e-3;
    f.accel_noise = 0.01;
    f.orientation_noise = 1e-3;
    f.velocity_noise = 0.0;
    f.velocity_cutoff = 50.0;
    f.torque_gain_error = 0.05;
    f.ft_force_offset = 0.5;
    f.ft_torque_offset = 0.02;
    f.ft_force_drift = 0.002;
    f.ft_torque_drift = 1e-4;
    f.gyro_bias = 2e-3;
    f.gyro_bias_walk = 2e-6;
    f.accel_bias = 0.02;
    f.accel_bias_walk = 2e-5;
  }
  const auto apply = [](const std::optional<double>& o, double* v, const char* name) {
    if (!o) return;
    if (!(*o >= 0.0))
      throw std::invalid_argument(std::string("NoiseConfig: ") + name + " must be >= 0, got " +
                                  std::to_string(*o));
    *v = *o;
  };
  apply(encoder_resolution, &f.encoder_resolution, "encoder_resolution");
  apply(encoder_noise, &f.encoder_noise, "encoder_noise");
  apply(velocity_noise, &f.velocity_noise, "velocity_noise");
  apply(torque_noise, &f.torque_noise, "torque_noise");
  apply(torque_bias, &f.torque_bias, "torque_bias");
  apply(ft_force_noise, &f.ft_force_noise, "ft_force_noise");
  apply(ft_torque_noise, &f.ft_torque_noise, "ft_torque_noise");
  apply(gyro_noise, &f.gyro_noise, "gyro_noise");
  apply(accel_noise, &f.accel_noise, "accel_noise");
  apply(orientation_noise, &f.orientation_noise, "orientation_noise");
  apply(velocity_cutoff, &f.velocity_cutoff, "velocity_cutoff");
  apply(torque_gain_error, &f.torque_gain_error, "torque_gain_error");
  apply(ft_force_offset, &f.ft_force_offset, "ft_force_offset");
  apply(ft_torque_offset, &f.ft_torque_offset, "ft_torque_offset");
  apply(ft_force_drift, &f.ft_force_drift, "ft_force_drift");
  apply(ft_torque_drift, &f.ft_torque_drift, "ft_torque_drift");
  apply(gyro_bias, &f.gyro_bias, "gyro_bias");
  apply(gyro_bias_walk, &f.gyro_bias_walk, "gyro_bias_walk");
  apply(accel_bias, &f.accel_bias, "accel_bias");
  apply(accel_bias_walk, &f.accel_bias_walk, "accel_bias_walk");
  apply(ft_force_range, &f.ft_force_range, "ft_force_range");
  apply(ft_torque_range, &f.ft_torque_range, "ft_torque_range");
  return f;
}

// ---------------------------------------------------------------------------------------------
// Plant internals

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool contains(const std::string& s, const char* what) {
  return lower(s).find(what) != std::string::npos;
}

/// A floor contact point of a foot, with its friction anchor (a point on the floor, x-y).
struct FootPoint {
  SimTK::Vec3 p_B;
  SimTK::Vec2 anchor_W{0, 0};
  bool slipping = false;
};

struct Foot {
  int body = -1;
  Eigen::Isometry3d X_BS = Eigen::Isometry3d::Identity();  ///< sensor frame in the body
  std::vector<FootPoint> points;
  std::vector<Eigen::Vector3d> points_B;
  SimTK::ConstraintIndex weld;
};

struct PdJoint {
  int q = -1, u = -1;  ///< Simbody indices
  double kp = 0, kd = 0, q_des = 0;
  /// The reference ramps from q_des to q_next over the control period that starts at
  /// Plant::Impl::ramp_t0 (first-order hold of the stabilizer's references).
  double q_next = 0;
};

/// A leg of the stabilizer: the joints from the root to a foot body, the foot's pose in the root
/// frame at the reference posture and the hip point the leg pivots about.
struct Leg {
  int foot_body = -1;
  std::vector<int> joints;  ///< non-mimic joints of the chain, root side first
  Eigen::Isometry3d X_RF_ref = Eigen::Isometry3d::Identity();
  Eigen::Vector3d hip_R = Eigen::Vector3d::Zero();  ///< first horizontal-axis joint's origin
};

/// The stabilizer's state and gains (see PlantStabilizer).
struct StabilizerState {
  bool on = false;  ///< configured and applicable (compliant feet, floating base, >= 2 feet)
  bool running = false;
  std::vector<Leg> legs;
  Eigen::VectorXd q_ref;   ///< the references it commands, by coordinate
  bool model_set = false;  ///< the internal LIPM starts at the measured CoM
  double omega = 0, tau_d = 0, tau_c = 0, k_dcm = 0, max_shift = 0, margin = 0;
  double margin_single = 0;  ///< m, the margin of an edge along one foot
  double rocking = 0;        ///< rad/s, the soles' slowest rocking mode (rockingFrequency)
  double lag = 0;  ///< s, ramp-tracking lag of the legs' PD servo (kd / kp), led by the shift
  Eigen::Isometry3d X_WR0 = Eigen::Isometry3d::Identity();  ///< root at the reference posture
  /// Support polygon: the convex hull of the foot points (W, x-y, counter-clockwise), and its
  /// edges' outward normals and offsets shrunk by the margins (n . p <= b), and unshrunk.
  std::vector<Eigen::Vector2d> support, normal;
  std::vector<double> offset, offset_edge;
  Eigen::Vector2d p_ref = Eigen::Vector2d::Zero();
  Eigen::Vector2d d_hat = Eigen::Vector2d::Zero(), shift = Eigen::Vector2d::Zero();
  Eigen::Vector2d c_model = Eigen::Vector2d::Zero(), v_model = Eigen::Vector2d::Zero();
  Eigen::Vector2d c_int = Eigen::Vector2d::Zero();
  Eigen::Vector2d zmp = Eigen::Vector2d::Zero(), zmp_des = Eigen::Vector2d::Zero();  ///< last
};

struct FrictionJoint {
  int q = -1, u = -1;
  double coulomb = 0, viscous = 0, stat = 0, k = 0, d = 0;
  /// N m: a stick/slip transition whose torque jump is below this (the jump would move the joint
  /// through its PD by less than the integrator's accuracy, in rad) does not restart it.
  double jump_tolerance = 0;
  double anchor = 0;
  bool slipping = false;
};

struct ExtForce {
  ExternalForce spec;
  int body = -1;
  Eigen::Vector3d p_B = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R_BL = Eigen::Matrix3d::Identity();
};

// 2D convex hull (Andrew's monotone chain) of points' x-y, returns indices counter-clockwise.
std::vector<int> hull2d(const std::vector<Eigen::Vector3d>& p) {
  std::vector<int> idx(p.size());
  for (size_t i = 0; i < p.size(); ++i) idx[i] = static_cast<int>(i);
  std::sort(idx.begin(), idx.end(), [&](int a, int b) {
    return p[a].x() < p[b].x() || (p[a].x() == p[b].x() && p[a].y() < p[b].y());
  });
  if (idx.size() < 3) return idx;
  const auto cross = [&](int o, int a, int b) {
    return (p[a].x() - p[o].x()) * (p[b].y() - p[o].y()) -
           (p[a].y() - p[o].y()) * (p[b].x() - p[o].x());
  };
  std::vector<int> h(2 * idx.size());
  size_t k = 0;
  for (size_t i = 0; i < idx.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], idx[i]) <= 0) --k;
    h[k++] = idx[i];
  }
  for (size_t i = idx.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], idx[i - 1]) <= 0) --k;
    h[k++] = idx[i - 1];
  }
  h.resize(k - 1);
  return h;
}

}  // namespace

struct Plant::Impl {
  RobotModel robot;
  PlantConfig config;
  SensorLayout layout;
  detail::SimbodyRobot sb;
  std::unique_ptr<detail::PlantIntegrator> integ;
  NoiseFigures noise;
  std::mt19937_64 rng;
  Eigen::VectorXd torque_bias, torque_gain;
  // Encoder-derived velocity: the previous reading and the low-passed difference, per joint.
  Eigen::VectorXd q_read_prev, dq_filtered;
  bool have_q_read = false;
  // Per-run offsets and biases, walking: per force sensor (force, torque), and the IMU's.
  std::vector<Eigen::Vector3d> ft_force_offset, ft_torque_offset;
  /// The period averages the sensors deliver (PlantConfig::period_mean_sensors): per force
  /// sensor the wrench in its frame S (force, torque about So), the PD torque by coordinate, the
  /// IMU's specific force in its frame; over the control period that ends at the next sample
  /// (accumulated in place by advance(), which runs after the sample that read them). step_start
  /// and step_end: the instantaneous readings at an internal step's ends.
  struct SensorMeans {
    std::vector<Eigen::Matrix<double, 6, 1>> wrench_S;
    Eigen::VectorXd tau;
    Eigen::Vector3d a_I = Eigen::Vector3d::Zero();
  } means, step_start, step_end;
  Eigen::Vector3d gyro_bias = Eigen::Vector3d::Zero(), accel_bias = Eigen::Vector3d::Zero();

  std::vector<PdJoint> pd;  ///< by independent coordinate
  std::vector<PlantGains::Gain> gains;
  Eigen::VectorXd q_des;
  std::vector<Foot> feet;
  std::vector<int> foot_bodies;
  std::vector<FrictionJoint> friction;
  std::vector<ExtForce> ext;
  int imu_body = 0;
  Eigen::Isometry3d X_BI = Eigen::Isometry3d::Identity();

  bool compliant = true;
  /// While settling, the base is damped toward rest (a hand steadying the robot), then released.
  bool base_damping = false;
  bool settling = false;  ///< external forces wait for plant time 0
  double settle_c_lin = 0, settle_c_ang = 0;
  double k_n = 0, c_n = 0, k_t = 0, d_t = 0;
  /// N: a foot point's stick/slip transition whose tangential force jump is below this (the jump
  /// would stretch the point's tangential spring by less than the integrator's accuracy, in m, as
  /// a joint's moves it through its PD by less than the accuracy in rad) does not restart it.
  double foot_jump_tolerance = 0;
  PlantRestarts stats;
  PlantIntegratorStats integ_at_start;  ///< the integrator's statistics when the run started
  PlantIntegratorStats settling_work;   ///< the integrator's work in the settling
  PlantIntegratorStats integratorTotals() const { return integ->totals(); }
  /// Scratch of stiffJacobian (sized by build()): the generalized forces' derivatives with
  /// respect to the displacements and the speeds (nu x nu), a foot's frame Jacobian, a point's.
  struct JacobianScratch {
    Eigen::MatrixXd K, D, P, PK, G, W, SW, S;
    Eigen::Matrix<double, 3, Eigen::Dynamic> Jp, dJ;
    SimTK::Matrix JF, G_sim, MInv_sim;
    SimTK::Vector in_u, out_q;
    Eigen::LDLT<Eigen::MatrixXd> S_ldlt;
  };
  mutable JacobianScratch jac;
  double period = 0.005;
  StabilizerState stab;
  double ramp_t0 = 0;         ///< simulation time the PD references started ramping to q_next
  double t_offset = 0;        ///< simulation time of plant time 0
  long sample = 0;            ///< index of the next sample
  long period_index = 0;      ///< control periods simulated since construction (settling included)
  bool retried_step = false;  ///< the integrator was restarted after a failed step
  /// The run's start after settling, which Plant::restart returns to: the state and everything
  /// the forces and the stabilizer carry from one period to the next.
  struct Settled {
    double t = 0;
    SimTK::Vector y;  ///< q, u, z (the plant has no discrete state)
    std::vector<Foot> feet;
    std::vector<FrictionJoint> friction;
    std::vector<PdJoint> pd;
    StabilizerState stab;
    double ramp_t0 = 0;
    long period_index = 0;
    SensorMeans means;
  } settled;

  Impl(const RobotModel& r, const PlantConfig& c) : robot(r), config(c), rng(c.seed) {}

  double plantTime(const SimTK::State& s) const { return s.getTime() - t_offset; }

  double baseTiltDeg() const {
    const SimTK::Rotation& R = sb.bodies[0].getBodyRotation(integ->getState());
    return std::acos(std::clamp(static_cast<double>(R[2][2]), -1.0, 1.0)) * 180.0 / M_PI;
  }

  // Hunt-Crossley normal force of the floor on a point at p moving at v (W); <= 0 when the point
  // is above the floor or leaving it fast enough.
  double normalForce(const SimTK::Vec3& p, const SimTK::Vec3& v) const {
    return p[2] < 0.0 ? k_n * (-p[2]) * (1.0 + c_n * (-v[2])) : 0.0;
  }

  // Floor force on one point (W), given its location and velocity in W.
  SimTK::Vec3 pointForce(const FootPoint& fp, const SimTK::Vec3& p, const SimTK::Vec3& v) const {
    const double fn = normalForce(p, v);
    if (fn <= 0.0) return SimTK::Vec3(0);
    SimTK::Vec2 ft(-(k_t * (p[0] - fp.anchor_W[0]) + d_t * v[0]),
                   -(k_t * (p[1] - fp.anchor_W[1]) + d_t * v[1]));
    const double vt = std::sqrt(v[0] * v[0] + v[1] * v[1]);
    const double lim = (fp.slipping ? config.contact.mu_dynamic + config.contact.mu_viscous * vt
                                    : config.contact.mu_static) *
                       fn;
    const double n = ft.norm();
    if (n > lim) ft *= lim / n;
    return SimTK::Vec3(ft[0], ft[1], fn);
  }

  double frictionTorque(const FrictionJoint& fj, double q, double u) const {
    const double lim = fj.slipping ? fj.coulomb : fj.stat;
    double tau = -(fj.k * (q - fj.anchor) + fj.d * u);
    if (lim <= 0.0)
      tau = 0.0;
    else
      tau = std::clamp(tau, -lim, lim);
    return tau - fj.viscous * u;
  }

  double pdTorque(const PdJoint& p, const SimTK::State& s) const {
    const double a = std::clamp((s.getTime() - ramp_t0) / period, 0.0, 1.0);
    const double q_des = p.q_des + a * (p.q_next - p.q_des);
    return p.kp * (q_des - s.getQ()[p.q]) - p.kd * s.getU()[p.u];
  }

  void calcForces(const SimTK::State& s, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                  SimTK::Vector& mobility_forces) const {
    if (base_damping && robot.floating_base) {
      for (int i = 0; i < 3; ++i)
        mobility_forces[sb.base_u + i] -= settle_c_ang * s.getU()[sb.base_u + i];
      for (int i = 3; i < 6; ++i)
        mobility_forces[sb.base_u + i] -= settle_c_lin * s.getU()[sb.base_u + i];
    }
    for (const PdJoint& p : pd) mobility_forces[p.u] += pdTorque(p, s);
    for (const FrictionJoint& fj : friction)
      mobility_forces[fj.u] += frictionTorque(fj, s.getQ()[fj.q], s.getU()[fj.u]);
    if (compliant) {
      for (const Foot& foot : feet) {
        const SimTK::MobilizedBody& mb = sb.bodies[foot.body];
        for (const FootPoint& fp : foot.points) {
          const SimTK::Vec3 p = mb.findStationLocationInGround(s, fp.p_B);
          if (p[2] >= 0.0) continue;
          const SimTK::Vec3 v = mb.findStationVelocityInGround(s, fp.p_B);
          mb.applyForceToBodyPoint(s, fp.p_B, pointForce(fp, p, v), body_forces);
        }
      }
    }
    const double t = plantTime(s);
    for (const ExtForce& e : ext) {
      if (settling) break;
      if (!e.spec.active(t)) continue;
      const SimTK::MobilizedBody& mb = sb.bodies[e.body];
      mb.applyForceToBodyPoint(s, toSim(e.p_B), forceW(e, s, t), body_forces);
    }
  }

  // d f / d p and d f / d v of pointForce at (p, v) (W, 3 x 3 each), zero off the floor.
  void pointForceDerivatives(const FootPoint& fp, const SimTK::Vec3& p, const SimTK::Vec3& v,
                             Eigen::Matrix3d* dp, Eigen::Matrix3d* dv) const {
    dp->setZero();
    dv->setZero();
    const double fn = normalForce(p, v);
    if (fn <= 0.0) return;
    // fn = k_n d (1 - c_n v_z), d = -p_z.
    Eigen::RowVector3d dfn_dp(0, 0, -k_n * (1.0 + c_n * (-v[2])));
    Eigen::RowVector3d dfn_dv(0, 0, -k_n * (-p[2]) * c_n);
    dp->row(2) = dfn_dp;
    dv->row(2) = dfn_dv;
    const Eigen::Vector2d raw(-(k_t * (p[0] - fp.anchor_W[0]) + d_t * v[0]),
                              -(k_t * (p[1] - fp.anchor_W[1]) + d_t * v[1]));
    const double vt = std::sqrt(v[0] * v[0] + v[1] * v[1]);
    const double mu = fp.slipping ? config.contact.mu_dynamic + config.contact.mu_viscous * vt
                                  : config.contact.mu_static;
    const double lim = mu * fn, n = raw.norm();
    if (!(n > lim)) {
      (*dp)(0, 0) = (*dp)(1, 1) = -k_t;
      (*dv)(0, 0) = (*dv)(1, 1) = -d_t;
      return;
    }
    // Clamped: ft = lim raw / |raw|; d ft = lim / n (I - t t^T) d raw + t d lim.
    const Eigen::Vector2d t = raw / n;
    const Eigen::Matrix2d proj = (lim / n) * (Eigen::Matrix2d::Identity() - t * t.transpose());
    dp->topLeftCorner<2, 2>() = -k_t * proj;
    dv->topLeftCorner<2, 2>() = -d_t * proj;
    dp->topRows<2>() += t * (mu * dfn_dp);
    dv->topRows<2>() += t * (mu * dfn_dv);
    if (fp.slipping && vt > 0.0) {
      const double c = config.contact.mu_viscous * fn / vt;
      dv->topLeftCorner<2, 2>() += t * Eigen::RowVector2d(c * v[0], c * v[1]);
    }
  }

  void sizeJacobianScratch(const SimTK::State& s) const {
    const int nu = s.getNU(), nq = s.getNQ(), m = s.getNMultipliers();
    jac.K.setZero(nu, nu);
    jac.D.setZero(nu, nu);
    jac.P.setZero(nu, nu);
    jac.PK.setZero(nu, nu);
    jac.Jp.setZero(3, nu);
    jac.dJ.setZero(3, nu);
    jac.G.setZero(m, nu);
    jac.W.setZero(nu, m);
    jac.SW.setZero(m, nu);
    jac.S.setZero(m, m);
    jac.MInv_sim.resize(nu, nu);
    jac.in_u.resize(nu);
    jac.out_q.resize(nq);
  }

  // The Jacobian of ydot (y = q, u, z) from the stiff terms, for the implicit integrator's Newton
  // matrix (PlantConfig::Jacobian::kPlant). With F the generalized forces, K = dF/d(displacement)
  // and D = dF/du (nu x nu: the PD's stiffness and damping, the joints' friction, the sole points'
  // springs and dampers through their Jacobians, the settling's base damping):
  //   d qdot / du = N,  d udot / du = P D,  d udot / dq = P K N^-1,  d qdot / dq = 0,
  // P the constrained M^-1. Gravity, Coriolis, the lever arms' change and the quaternion's
  // d(N u)/dq are left out: they are soft against the PD and the soles.
  void stiffJacobian(const SimTK::State& s, double* J, int ld, int ny) const {
    const int nq = s.getNQ(), nu = s.getNU();
    Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> Jm(J, ny, ny, Eigen::OuterStride<>(ld));
    Jm.setZero();
    Eigen::MatrixXd &K = jac.K, &D = jac.D;
    K.setZero();
    D.setZero();
    for (const PdJoint& p : pd) {
      K(p.u, p.u) -= p.kp;
      D(p.u, p.u) -= p.kd;
    }
    if (base_damping && robot.floating_base)
      for (int i = 0; i < 6; ++i)
        D(sb.base_u + i, sb.base_u + i) -= i < 3 ? settle_c_ang : settle_c_lin;
    for (const FrictionJoint& fj : friction) {
      const double q = s.getQ()[fj.q], u = s.getU()[fj.u];
      const double lim = fj.slipping ? fj.coulomb : fj.stat;
      if (lim > 0.0 && std::abs(fj.k * (q - fj.anchor) + fj.d * u) < lim) {
        K(fj.u, fj.u) -= fj.k;
        D(fj.u, fj.u) -= fj.d;
      }
      D(fj.u, fj.u) -= fj.viscous;
    }
    if (compliant) {
      Eigen::Matrix3d dp, dv;
      for (const Foot& foot : feet) {
        const SimTK::MobilizedBody& mb = sb.bodies[foot.body];
        const SimTK::Vec3 o = mb.getBodyOriginLocation(s);
        bool have_frame_jacobian = false;  // formed for the foot's first point under the floor
        for (const FootPoint& fp : foot.points) {
          const SimTK::Vec3 p = mb.findStationLocationInGround(s, fp.p_B);
          if (p[2] >= 0.0) continue;
          if (!have_frame_jacobian) {
            sb.matter.calcFrameJacobian(s, mb.getMobilizedBodyIndex(), SimTK::Vec3(0), jac.JF);
            have_frame_jacobian = true;
          }
          const SimTK::Vec3 v = mb.findStationVelocityInGround(s, fp.p_B);
          pointForceDerivatives(fp, p, v, &dp, &dv);
          const SimTK::Vec3 r = p - o;
          // v_p = v_o + w x r: rows 0-2 of JF are w, rows 3-5 v_o.
          for (int j = 0; j < nu; ++j) {
            const double w0 = jac.JF(0, j), w1 = jac.JF(1, j), w2 = jac.JF(2, j);
            jac.Jp(0, j) = jac.JF(3, j) + w1 * r[2] - w2 * r[1];
            jac.Jp(1, j) = jac.JF(4, j) + w2 * r[0] - w0 * r[2];
            jac.Jp(2, j) = jac.JF(5, j) + w0 * r[1] - w1 * r[0];
          }
          jac.dJ.noalias() = dp * jac.Jp;
          K.noalias() += jac.Jp.transpose() * jac.dJ;
          jac.dJ.noalias() = dv * jac.Jp;
          D.noalias() += jac.Jp.transpose() * jac.dJ;
        }
      }
    }
    // P = M^-1 - W S^-1 W^T, W = M^-1 G^T, S = G W: formed once (Simbody's O(n^2) M^-1), then
    // applied to D and K as dense products.
    sb.matter.calcMInv(s, jac.MInv_sim);
    for (int j = 0; j < nu; ++j)
      for (int i = 0; i < nu; ++i) jac.P(i, j) = jac.MInv_sim(i, j);
    if (jac.G.rows() > 0) {
      sb.matter.calcG(s, jac.G_sim);
      for (int i = 0; i < jac.G.rows(); ++i)
        for (int j = 0; j < nu; ++j) jac.G(i, j) = jac.G_sim(i, j);
      jac.W.noalias() = jac.P * jac.G.transpose();
      jac.S.noalias() = jac.G * jac.W;
      jac.S_ldlt.compute(jac.S);
      jac.SW = jac.W.transpose();
      jac.S_ldlt.solveInPlace(jac.SW);
      jac.P.noalias() -= jac.W * jac.SW;
    }
    // d udot / du = P D.
    Jm.block(nq, nq, nu, nu).noalias() = jac.P * D;
    // d udot / dq = (P K) N^-1, row by row.
    jac.PK.noalias() = jac.P * K;
    for (int i = 0; i < nu; ++i) {
      if (jac.PK.row(i).isZero(0.0)) continue;
      for (int j = 0; j < nu; ++j) jac.in_u[j] = jac.PK(i, j);
      sb.matter.multiplyByNInv(s, true, jac.in_u, jac.out_q);
      for (int j = 0; j < nq; ++j) Jm(nq + i, j) = jac.out_q[j];
    }
    // d qdot / du = N, column by column.
    jac.in_u = 0;
    for (int j = 0; j < nu; ++j) {
      jac.in_u[j] = 1.0;
      sb.matter.multiplyByN(s, false, jac.in_u, jac.out_q);
      jac.in_u[j] = 0.0;
      for (int i = 0; i < nq; ++i) Jm(i, nq + j) = jac.out_q[i];
    }
  }

  SimTK::Vec3 forceW(const ExtForce& e, const SimTK::State& s, double t) const {
    const Eigen::Vector3d f = e.spec.at(t);
    if (!e.spec.in_link_frame) return toSim(f);
    return sb.bodies[e.body].getBodyRotation(s) * toSim(Eigen::Vector3d(e.R_BL * f));
  }

  // Re-anchors slipping contacts and joints at a control-period boundary. Returns true when a
  // force changed discontinuously (the integrator must restart): a foot point's stick/slip
  // transition, a joint's with a torque jump above its jump_tolerance (a smaller one sets
  // *small_jump).
  bool updateFriction(const SimTK::State& s, bool* small_jump) {
    bool changed = false;
    if (compliant) {
      for (Foot& foot : feet) {
        const SimTK::MobilizedBody& mb = sb.bodies[foot.body];
        for (FootPoint& fp : foot.points) {
          const SimTK::Vec3 p = mb.findStationLocationInGround(s, fp.p_B);
          const SimTK::Vec2 pxy(p[0], p[1]);
          const SimTK::Vec3 v = mb.findStationVelocityInGround(s, fp.p_B);
          const double fn = normalForce(p, v);
          const FootPoint before = fp;
          if (fn <= 0.0) {
            // Above the floor the point carries no force, slipping or not: no jump.
            fp.anchor_W = pxy;
            fp.slipping = false;
            continue;
          }
          const SimTK::Vec2 stretch = pxy - fp.anchor_W;
          const double spring = k_t * stretch.norm();
          const double lim =
              (fp.slipping ? config.contact.mu_dynamic : config.contact.mu_static) * fn;
          if (spring > lim) {
            const double slide = config.contact.mu_dynamic * fn / k_t;
            fp.anchor_W = pxy - stretch * (slide / stretch.norm());
            fp.slipping = true;
          } else if (fp.slipping) {
            fp.slipping = false;
          }
          // A point that keeps sliding carries its friction limit before and after the anchor
          // moves (pointForce clamps it there): no jump. A stick/slip transition changes the
          // tangential force by at most (mu_static - mu_dynamic) fn; it restarts the integrator
          // only above foot_jump_tolerance, as the joints below do.
          if (before.slipping != fp.slipping) {
            const double jump = (pointForce(fp, p, v) - pointForce(before, p, v)).norm();
            if (jump > foot_jump_tolerance) {
              changed = true;
              ++stats.foot;
            } else if (jump > 0.0) {
              *small_jump = true;
              ++stats.foot_absorbed;
            }
          }
        }
      }
    }
    for (FrictionJoint& fj : friction) {
      const double q = s.getQ()[fj.q], u = s.getU()[fj.u];
      const double stretch = q - fj.anchor;
      const double lim = fj.slipping ? fj.coulomb : fj.stat;
      const FrictionJoint before = fj;
      if (fj.k * std::abs(stretch) > lim) {
        fj.anchor = q - std::copysign(fj.coulomb / fj.k, stretch);
        fj.slipping = true;
      } else if (fj.slipping) {
        fj.slipping = false;
      }
      if (before.slipping != fj.slipping) {
        const double jump = std::abs(frictionTorque(fj, q, u) - frictionTorque(before, q, u));
        if (jump > fj.jump_tolerance) {
          changed = true;
          ++stats.joint;
        } else if (jump > 0.0) {
          *small_jump = true;
          ++stats.joint_absorbed;
        }
      }
    }
    return changed;
  }

  // Floor wrench on foot k, in W about the body origin (compliant) or from the weld reaction.
  void footWrenchW(int k, const SimTK::State& s, SimTK::SpatialVec* F_Bo_W) const {
    const Foot& foot = feet[k];
    const SimTK::MobilizedBody& mb = sb.bodies[foot.body];
    SimTK::SpatialVec F(SimTK::Vec3(0), SimTK::Vec3(0));
    if (compliant) {
      const SimTK::Vec3 o = mb.getBodyOriginLocation(s);
      for (const FootPoint& fp : foot.points) {
        const SimTK::Vec3 p = mb.findStationLocationInGround(s, fp.p_B);
        if (p[2] >= 0.0) continue;
        const SimTK::Vec3 v = mb.findStationVelocityInGround(s, fp.p_B);
        const SimTK::Vec3 f = pointForce(fp, p, v);
        F[0] += (p - o) % f;
        F[1] += f;
      }
    } else if (foot.weld.isValid()) {
      const SimTK::Constraint& c = sb.matter.getConstraint(foot.weld);
      const SimTK::Vector_<SimTK::SpatialVec> forces = c.getConstrainedBodyForcesAsVector(s);
      for (int i = 0; i < c.getNumConstrainedBodies(); ++i) {
        if (c.getMobilizedBodyFromConstrainedBody(SimTK::ConstrainedBodyIndex(i))
                .getMobilizedBodyIndex() == mb.getMobilizedBodyIndex())
          F = -forces[i];  // constraint forces carry the opposite sign of applied forces
      }
    }
    *F_Bo_W = F;
  }

  double gauss(double sigma) {
    if (sigma <= 0.0) return 0.0;
    return std::normal_distribution<double>(0.0, sigma)(rng);
  }

  void build();
  void setContacts(const std::vector<ExternalForce>& contacts);
  void drawRunNoise();
  void startSettled();
  void buildStabilizer(std::vector<Eigen::Isometry3d>* X_RB, Eigen::Isometry3d* X_WR);
  void setLegs(const std::vector<Eigen::Isometry3d>& X_RB, const Eigen::Isometry3d& X_WR);
  void legStep(const Eigen::Vector2d& shift);
  Eigen::Vector2d postureCom() const;
  Eigen::Vector2d clampToSupport(const Eigen::Vector2d& p, bool shrunk = true) const;
  double rockingFrequency(const std::vector<Eigen::Isometry3d>& X_RB,
                          const Eigen::Isometry3d& X_WR) const;
  double autoDcmGain(const std::vector<Eigen::Isometry3d>& X_RB,
                     const Eigen::Isometry3d& X_WR) const;
  void stabilize(const SimTK::State& s);
  void placeAndSettle();
  void advance();
  void stepTo(double t);
  /// The wrench of force sensor k in its frame S (force, torque about So) at state s.
  Eigen::Matrix<double, 6, 1> sensorWrench(int k, const SimTK::State& s) const;
  /// The IMU's specific force in its frame at state s (realized through Acceleration).
  Eigen::Vector3d specificForce(const SimTK::State& s) const;
  /// The sensors' instantaneous values at s (realized through Acceleration) into r.
  void readInstant(const SimTK::State& s, SensorMeans* r) const;
  void sampleInto(SensorFrame* sensors, TruthFrame* truth);
};

namespace {

class PlantForces : public SimTK::Force::Custom::Implementation {
 public:
  explicit PlantForces(const Plant::Impl* impl) : impl_(impl) {}
  void calcForce(const SimTK::State& state, SimTK::Vector_<SimTK::SpatialVec>& body_forces,
                 SimTK::Vector_<SimTK::Vec3>&, SimTK::Vector& mobility_forces) const override {
    impl_->calcForces(state, body_forces, mobility_forces);
  }
  SimTK::Real calcPotentialEnergy(const SimTK::State&) const override { return 0; }

 private:
  const Plant::Impl* impl_;
};

bool isDescendant(const RobotModel& robot, int body, int ancestor) {
  for (int b = body; b >= 0;) {
    if (b == ancestor) return true;
    const int j = robot.bodies[b].parent_joint;
    b = j < 0 ? -1 : robot.joints[j].parent_body;
  }
  return false;
}

}  // namespace

std::vector<ForceSensorSpec> defaultForceSensors(const RobotModel& robot,
                                                 const std::map<std::string, double>& posture,
                                                 double mesh_tolerance) {
  std::vector<ForceSensorSpec> sensors;
  if (!robot.floating_base) return sensors;
  if (robot.hasFrame("r_foot_ft_sensor") && robot.hasFrame("l_foot_ft_sensor"))
    return {{"r_foot_ft_sensor", "r_foot_ft_sensor"}, {"l_foot_ft_sensor", "l_foot_ft_sensor"}};
  Eigen::VectorXd q = Eigen::VectorXd::Zero(robot.dof());
  for (const auto& [name, value] : posture)
    q[robot.joints[robot.jointIndex(name)].coordinate] = value;
  const std::vector<Eigen::Isometry3d> X_RB = robot.bodyPosesInRoot(q);
  double zmin = std::numeric_limits<double>::infinity();
  std::vector<double> body_zmin(robot.bodies.size(), zmin);
  for (size_t b = 0; b < robot.bodies.size(); ++b)
    for (const auto& v : robot.bodies[b].hull_B.vertices)
      body_zmin[b] = std::min(body_zmin[b], (X_RB[b] * v).z());
  for (double z : body_zmin) zmin = std::min(zmin, z);
  for (size_t b = 0; b < robot.bodies.size(); ++b) {
    if (!(body_zmin[b] <= zmin + mesh_tolerance)) continue;
    std::string frame = robot.bodies[b].name;
    for (const Frame& f : robot.frames)
      if (f.body == static_cast<int>(b) &&
          (contains(f.name, "ft") || contains(f.name, "fsensor") || contains(f.name, "force"))) {
        frame = f.name;
        break;
      }
    sensors.push_back({frame, frame});
  }
  return sensors;
}

void Plant::Impl::build() {
  const PlantConfig& c = config;
  if (!(c.rate > 0.0))
    throw std::invalid_argument("PlantConfig: rate must be > 0 Hz, got " + std::to_string(c.rate));
  if (!(c.settle_time >= 0.0))
    throw std::invalid_argument("PlantConfig: settle_time must be >= 0 s, got " +
                                std::to_string(c.settle_time));
  if (!(c.accuracy > 0.0))
    throw std::invalid_argument("PlantConfig: accuracy must be > 0, got " +
                                std::to_string(c.accuracy));
  if (!(c.max_step >= 0.0))
    throw std::invalid_argument("PlantConfig: max_step must be >= 0 s (0 = auto), got " +
                                std::to_string(c.max_step));
  period = 1.0 / c.rate;
  noise = c.noise.figures();
  compliant = c.feet == PlantConfig::Feet::kCompliant;
  const int n = robot.dof();

  // Layout: joints, force sensors, IMU.
  for (int i = 0; i < n; ++i)
    layout.joints.push_back(robot.joints[robot.jointOfCoordinate(i)].name);

  // Posture.
  q_des = Eigen::VectorXd::Zero(n);
  for (const auto& [name, value] : c.posture) {
    const Joint& j = robot.joints[robot.jointIndex(name)];
    if (j.isMimic())
      throw std::invalid_argument("PlantConfig::posture: joint '" + name +
                                  "' is a mimic joint; set its master instead");
    q_des[j.coordinate] = value;
  }
  std::vector<Eigen::Isometry3d> X_RB = robot.bodyPosesInRoot(q_des);

  // Force sensors and foot bodies.
  layout.force_sensors = c.force_sensors;
  if (layout.force_sensors.empty())
    layout.force_sensors = defaultForceSensors(robot, c.posture, c.contact.mesh_tolerance);
  if (robot.floating_base && layout.force_sensors.empty())
    throw std::invalid_argument("Plant: robot '" + robot.name +
                                "' has a floating base but no force sensors (feet) were found; "
                                "hint: set PlantConfig::force_sensors");
  for (const ForceSensorSpec& fs : layout.force_sensors) {
    const Frame& f = robot.frame(fs.frame);
    Foot foot;
    foot.body = f.body;
    foot.X_BS = f.X_BF;
    feet.push_back(foot);
    foot_bodies.push_back(f.body);
  }
  // IMU.
  layout.imu_frame = c.imu_frame;
  if (layout.imu_frame.empty()) {
    if (robot.hasFrame("imu_link")) {
      layout.imu_frame = "imu_link";
    } else {
      layout.imu_frame = robot.bodies[0].name;
      for (const Frame& f : robot.frames)
        if (f.body == 0 && (contains(f.name, "imu") || contains(f.name, "gyro"))) {
          layout.imu_frame = f.name;
          break;
        }
    }
  }
  imu_body = robot.frame(layout.imu_frame).body;
  X_BI = robot.frame(layout.imu_frame).X_BF;

  // Foot contact points (body frame) and the placement of the root.
  double zmin = std::numeric_limits<double>::infinity();
  for (Foot& foot : feet) {
    const Body& body = robot.bodies[foot.body];
    std::vector<Eigen::Vector3d> pts;
    const auto given = [&]() -> const std::vector<Eigen::Vector3d>* {
      for (const auto& [link, points] : c.contact.points) {
        const Frame& f = robot.frame(link);
        if (f.body == foot.body) {
          pts.clear();
          for (const auto& p : points) pts.push_back(f.X_BF * p);
          return &points;
        }
      }
      return nullptr;
    }();
    if (!given) {
      if (body.hull_B.vertices.empty())
        throw std::invalid_argument("Plant: foot body '" + body.name +
                                    "' has no mesh to take contact points from; hint: set "
                                    "PlantConfig::contact.points['" +
                                    body.name + "']");
      std::vector<Eigen::Vector3d> v_R;
      double zlow = std::numeric_limits<double>::infinity();
      for (const auto& v : body.hull_B.vertices) zlow = std::min(zlow, (X_RB[foot.body] * v).z());
      std::vector<Eigen::Vector3d> cand_B;
      for (const auto& v : body.hull_B.vertices) {
        const Eigen::Vector3d p = X_RB[foot.body] * v;
        if (p.z() <= zlow + c.contact.mesh_tolerance) {
          cand_B.push_back(v);
          v_R.push_back(p);
        }
      }
      const std::vector<int> h = hull2d(v_R);
      const int m = static_cast<int>(h.size());
      const int keep = std::min(m, std::max(1, c.contact.max_points_per_foot));
      for (int i = 0; i < keep; ++i) pts.push_back(cand_B[h[(i * m) / keep]]);
    }
    if (pts.empty())
      throw std::invalid_argument("Plant: no contact points for foot body '" + body.name + "'");
    for (const auto& p : pts) {
      FootPoint fp;
      fp.p_B = toSim(p);
      foot.points.push_back(fp);
      foot.points_B.push_back(p);
      zmin = std::min(zmin, (X_RB[foot.body] * p).z());
    }
  }
  // Root placement: level, lowest contact point at z = 0, origin midway between the soles.
  Eigen::Isometry3d X_WR = Eigen::Isometry3d::Identity();
  if (robot.floating_base && !feet.empty()) {
    Eigen::Vector3d mid = Eigen::Vector3d::Zero();
    for (const Foot& foot : feet) {
      Eigen::Vector3d ref = Eigen::Vector3d::Zero();
      bool found = false;
      for (const Frame& f : robot.frames)
        if (f.body == foot.body && contains(f.name, "sole")) {
          ref = X_RB[foot.body] * f.X_BF.translation();
          found = true;
          break;
        }
      if (!found) {
        for (const auto& p : foot.points_B) ref += X_RB[foot.body] * p;
        ref /= static_cast<double>(foot.points_B.size());
      }
      mid += ref;
    }
    mid /= static_cast<double>(feet.size());
    X_WR.translation() = Eigen::Vector3d(-mid.x(), -mid.y(), -zmin);
  }
  // The stabilizer's standing posture (the feet stay where they are).
  buildStabilizer(&X_RB, &X_WR);

  // PD gains from the model at the posture.
  const double g = c.gravity;
  const double m_total = robot.totalMass();
  std::vector<Eigen::Vector3d> c_W(robot.bodies.size());
  for (size_t b = 0; b < robot.bodies.size(); ++b)
    c_W[b] = X_RB[b] * robot.bodies[b].inertia.p_BBcm;
  Eigen::Vector3d c_all = Eigen::Vector3d::Zero();
  for (size_t b = 0; b < robot.bodies.size(); ++b) c_all += robot.bodies[b].inertia.mass * c_W[b];
  std::vector<bool> on_leg(robot.joints.size(), false);
  for (const Foot& foot : feet)
    for (int j : robot.chainTo(foot.body)) on_leg[j] = true;
  std::vector<double> inertia_about(robot.joints.size(), 0.0);
  std::vector<double> kp_auto(robot.joints.size(), 0.0);
  gains.assign(n, {});
  pd.assign(n, {});
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    const Eigen::Isometry3d X_RJ = X_RB[j.parent_body] * j.X_PJ;
    const Eigen::Vector3d a = (X_RJ.linear() * j.axis_J).normalized();
    const Eigen::Vector3d o = X_RJ.translation();
    double m_out = 0, I = 0;
    Eigen::Vector3d mc_out = Eigen::Vector3d::Zero();
    for (size_t b = 0; b < robot.bodies.size(); ++b) {
      if (!isDescendant(robot, static_cast<int>(b), j.child_body)) continue;
      const SpatialInertia& in = robot.bodies[b].inertia;
      m_out += in.mass;
      mc_out += in.mass * c_W[b];
      if (j.type == JointType::kPrismatic) {
        I += in.mass;
      } else {
        const Eigen::Matrix3d R = X_RB[b].linear();
        const Eigen::Vector3d r = c_W[b] - o;
        I += a.dot(R * in.I_BBcm_B * R.transpose() * a) + in.mass * a.cross(r).squaredNorm();
      }
    }
    // For a joint between the root and a foot, the foot stands and the rest of the robot turns.
    if (on_leg[k] && j.type != JointType::kPrismatic) {
      double I_rest = 0;
      for (size_t b = 0; b < robot.bodies.size(); ++b) {
        if (isDescendant(robot, static_cast<int>(b), j.child_body)) continue;
        const SpatialInertia& in = robot.bodies[b].inertia;
        const Eigen::Matrix3d R = X_RB[b].linear();
        I_rest += a.dot(R * in.I_BBcm_B * R.transpose() * a) +
                  in.mass * a.cross(c_W[b] - o).squaredNorm();
      }
      I = std::max(I, I_rest);
    }
    inertia_about[k] = I;
    if (j.isMimic()) continue;
    const auto dist = [&](const Eigen::Vector3d& p) { return a.cross(p - o).norm(); };
    double moment = m_out > 0 ? m_out * dist(mc_out / m_out) : 0.0;
    if (on_leg[k] && m_total - m_out > 0)
      moment = std::max(moment, (m_total - m_out) * dist((c_all - mc_out) / (m_total - m_out)));
    double kp;
    if (j.type == JointType::kPrismatic)
      kp = std::max(c.gains.kp_min, c.gains.stiffness_factor * g * m_out / 0.01);
    else
      kp = std::max(c.gains.kp_min, c.gains.stiffness_factor * g * moment);
    kp_auto[k] = kp;
  }
  for (const auto& [name, gain] : c.gains.overrides) {
    if (robot.joints[robot.jointIndex(name)].isMimic())
      throw std::invalid_argument("PlantGains::overrides: joint '" + name +
                                  "' is a mimic joint (it has no PD)");
    (void)gain;
  }

  // Simbody system: the tree, gravity, our forces, welds.
  detail::BuildOptions opts;
  opts.regularize_massless = true;
  detail::buildSimbodyRobot(robot, opts, &sb);
  SimTK::Force::UniformGravity(sb.forces, sb.matter, SimTK::Vec3(0, 0, -g));
  SimTK::Force::Custom(sb.forces, new PlantForces(this));
  if (!compliant && robot.floating_base) {
    for (Foot& foot : feet) {
      const Eigen::Isometry3d X_WF = X_WR * X_RB[foot.body];
      SimTK::Constraint::Weld weld(sb.matter.updGround(), toSim(X_WF), sb.bodies[foot.body],
                                   SimTK::Transform());
      foot.weld = weld.getConstraintIndex();
    }
  }
  sb.system.realizeTopology();
  SimTK::State state = sb.system.getDefaultState();
  sb.system.realizeModel(state);
  detail::indexState(robot, state, &sb);

  // Initial state: posture at rest, placed.
  RobotState x0 = RobotState::zero(robot);
  x0.q = q_des;
  x0.X_WB = X_WR;
  detail::writeState(robot, sb, x0, &state);
  sb.system.realize(state, SimTK::Stage::Position);

  // Effective inertia of each joint's relative motion, 1 / (M^-1)_jj (floating, unconstrained):
  // what the PD's stiffness and damping act on, so kd gives the intended damping ratio.
  std::vector<double> inertia_eff(robot.joints.size(), 1e-9);
  {
    SimTK::Vector e(sb.nu, 0.0), out(sb.nu);
    for (size_t k = 0; k < robot.joints.size(); ++k) {
      e[sb.joint_u[k]] = 1.0;
      sb.matter.multiplyByMInv(state, e, out);
      e[sb.joint_u[k]] = 0.0;
      const double minv = out[sb.joint_u[k]];
      inertia_eff[k] = minv > 0 ? std::max(1.0 / minv, 1e-9) : 1e-9;
    }
  }
  // Damping acts on the inertia the joint moves: the effective one for explicit integrators (their
  // step is bounded by kd / inertia), the larger one it carries for the implicit integrator.
  const bool implicit = c.integrator == PlantConfig::Integrator::kCPodes;
  std::vector<double> inertia_damped(robot.joints.size());
  for (size_t k = 0; k < robot.joints.size(); ++k)
    inertia_damped[k] = implicit ? std::max(inertia_eff[k], inertia_about[k]) : inertia_eff[k];
  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    if (j.isMimic()) continue;
    const double kp = std::max(kp_auto[k], c.gains.omega_min * c.gains.omega_min * inertia_eff[k]);
    PlantGains::Gain gain{kp, 2.0 * c.gains.damping_ratio * std::sqrt(kp * inertia_damped[k])};
    if (auto it = c.gains.overrides.find(j.name); it != c.gains.overrides.end()) gain = it->second;
    gains[j.coordinate] = gain;
  }

  for (size_t k = 0; k < robot.joints.size(); ++k) {
    const Joint& j = robot.joints[k];
    if (j.isMimic()) continue;
    PdJoint& p = pd[j.coordinate];
    p.q = sb.joint_q[k];
    p.u = sb.joint_u[k];
    p.kp = gains[j.coordinate].kp;
    p.kd = gains[j.coordinate].kd;
    p.q_des = p.q_next = q_des[j.coordinate];
  }
  // The stabilizer leads its shift by the legs' servo lag: a PD joint follows a ramp kd / kp
  // behind, plus the control period the references take to be reached.
  for (const Leg& leg : stab.legs)
    for (int j : leg.joints) {
      const PdJoint& p = pd[robot.joints[j].coordinate];
      if (p.kp > 0) stab.lag = std::max(stab.lag, p.kd / p.kp + period);
    }
  // Joint friction.
  for (const auto& [name, jf] : c.joint_friction) {
    const int k = robot.jointIndex(name);
    if (!(jf.coulomb >= 0 && jf.viscous >= 0 && jf.static_friction >= 0 && jf.stiffness >= 0))
      throw std::invalid_argument("PlantConfig::joint_friction['" + name +
                                  "']: coulomb, viscous, static_friction and stiffness must be "
                                  ">= 0");
    if (jf.static_friction > 0 && jf.static_friction < jf.coulomb)
      throw std::invalid_argument("PlantConfig::joint_friction['" + name + "']: static_friction " +
                                  std::to_string(jf.static_friction) + " is below coulomb " +
                                  std::to_string(jf.coulomb));
    const Joint& j = robot.joints[k];
    FrictionJoint fj;
    fj.q = sb.joint_q[k];
    fj.u = sb.joint_u[k];
    fj.coulomb = jf.coulomb;
    fj.viscous = jf.viscous;
    fj.stat = std::max(jf.static_friction, jf.coulomb);
    const int master = j.isMimic() ? j.mimic.master : static_cast<int>(k);
    const double kp = gains[robot.joints[master].coordinate].kp;
    fj.k = jf.stiffness > 0 ? jf.stiffness : 20.0 * kp;
    fj.d = 2.0 * 0.7 * std::sqrt(fj.k * inertia_eff[k]);
    fj.jump_tolerance = c.accuracy * kp;
    fj.anchor = j.isMimic()
                    ? j.mimic.multiplier * q_des[robot.joints[master].coordinate] + j.mimic.offset
                    : q_des[j.coordinate];
    if (fj.coulomb > 0 || fj.viscous > 0 || fj.stat > 0) friction.push_back(fj);
  }
  setContacts(c.contacts);

  // Contact parameters.
  if (!(c.contact.sole_modulus >= 0 && c.contact.sole_thickness > 0 && c.contact.sink > 0))
    throw std::invalid_argument(
        "PlantContact: sole_modulus must be >= 0, sole_thickness and sink "
        "> 0, got " +
        std::to_string(c.contact.sole_modulus) + " Pa, " +
        std::to_string(c.contact.sole_thickness) + " m and " + std::to_string(c.contact.sink) +
        " m");
  if (!(c.contact.jump_tolerance >= 0))
    throw std::invalid_argument("PlantContact: jump_tolerance must be >= 0 N, got " +
                                std::to_string(c.contact.jump_tolerance));
  int npoints = 0;
  double sole_area = 0;  // the feet's support areas (the 2D hulls of their points), m^2
  for (const Foot& foot : feet) {
    npoints += static_cast<int>(foot.points.size());
    std::vector<Eigen::Vector3d> p_R;
    for (const auto& p : foot.points_B) p_R.push_back(X_RB[foot.body] * p);
    const std::vector<int> h = hull2d(p_R);
    for (size_t i = 0; h.size() >= 3 && i < h.size(); ++i) {
      const Eigen::Vector3d& a = p_R[h[i]];
      const Eigen::Vector3d& b = p_R[h[(i + 1) % h.size()]];
      sole_area += 0.5 * (a.x() * b.y() - a.y() * b.x());
    }
  }
  // Rubber soles (sole_modulus > 0): a pad under each sole, compression stiffness E A / t and
  // shear G A / t with G = E / 3 (rubber is nearly incompressible), shared by the points.
  // Otherwise the stiffness that sinks the standing robot by `sink`.
  const bool rubber = c.contact.sole_modulus > 0 && sole_area > 0 && npoints > 0;
  const double k_auto =
      rubber ? c.contact.sole_modulus * sole_area / (c.contact.sole_thickness * npoints)
             : m_total * g / (std::max(npoints, 1) * c.contact.sink);
  k_n = c.contact.stiffness > 0 ? c.contact.stiffness : k_auto;
  c_n = c.contact.dissipation;
  k_t = c.contact.tangential_stiffness > 0 ? c.contact.tangential_stiffness
                                           : (rubber ? k_n / 3.0 : k_n);
  d_t = 2.0 * 0.3 * std::sqrt(k_t * m_total / std::max(npoints, 1));
  foot_jump_tolerance = c.contact.jump_tolerance > 0 ? c.contact.jump_tolerance : c.accuracy * k_t;
  if (stab.on && stab.k_dcm == 0) stab.k_dcm = autoDcmGain(X_RB, X_WR);
  if (stab.on) stab.rocking = rockingFrequency(X_RB, X_WR);

  drawRunNoise();

  // Friction anchors where the points start.
  for (Foot& foot : feet)
    for (FootPoint& fp : foot.points) {
      const SimTK::Vec3 p = sb.bodies[foot.body].findStationLocationInGround(state, fp.p_B);
      fp.anchor_W = SimTK::Vec2(p[0], p[1]);
    }

  // The period means integrate the readings over the internal steps (Plant::Impl::stepTo).
  const double max_step = c.max_step > 0.0 ? std::min(c.max_step, period) : period;
  if (c.integrator == PlantConfig::Integrator::kCPodes &&
      c.jacobian == PlantConfig::Jacobian::kPlant) {
    sizeJacobianScratch(state);
    integ = detail::makeCPodesDriver(
        sb.system, c.accuracy, max_step, c.max_step == 0.0, c.period_mean_sensors,
        [this](const SimTK::State& s, double* J, int ld, int ny) { stiffJacobian(s, J, ld, ny); },
        robot.floating_base ? std::vector<int>{sb.base_q} : std::vector<int>{});
  } else {
    integ = detail::makeSimbodyIntegrator(sb.system, c.integrator, c.accuracy, max_step,
                                          c.period_mean_sensors);
  }
  integ->initialize(state);
}

// The external forces, validated (naming the first bad one) before any replaces the current ones.
void Plant::Impl::setContacts(const std::vector<ExternalForce>& contacts) {
  std::vector<ExtForce> list;
  for (size_t i = 0; i < contacts.size(); ++i) {
    const ExternalForce& e = contacts[i];
    const std::string where = "PlantConfig::contacts[" + std::to_string(i) + "]";
    if (!robot.hasFrame(e.link))
      throw std::invalid_argument(where + ": unknown link '" + e.link + "'");
    if (!(e.start >= 0) || !(e.ramp >= 0) || !(e.end > e.start))
      throw std::invalid_argument(where + ": expected 0 <= start < end and ramp >= 0, got start " +
                                  std::to_string(e.start) + ", end " + std::to_string(e.end) +
                                  ", ramp " + std::to_string(e.ramp));
    if (e.turns && !std::isfinite(e.end))
      throw std::invalid_argument(where + ": a turning force needs a finite end");
    if (!(e.f.allFinite() && e.p_L.allFinite() && e.turn_to.allFinite()))
      throw std::invalid_argument(where + " on '" + e.link +
                                  "': f, p_L and turn_to must be finite");
    const Frame& f = robot.frame(e.link);
    ExtForce x;
    x.spec = e;
    x.body = f.body;
    x.p_B = f.X_BF * e.p_L;
    x.R_BL = f.X_BF.linear();
    list.push_back(x);
  }
  ext = std::move(list);
  config.contacts = contacts;
}

// The per-run noise draws from config.seed (per-joint torque bias first, then, in this order, the
// torque gains, the force/torque offsets and the IMU biases), and the encoder filter at its start.
void Plant::Impl::drawRunNoise() {
  const int n = robot.dof();
  rng.seed(config.seed);
  ft_force_offset.clear();
  ft_torque_offset.clear();
  have_q_read = false;
  torque_bias = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i) torque_bias[i] = gauss(noise.torque_bias);
  torque_gain = Eigen::VectorXd::Ones(n);
  for (int i = 0; i < n; ++i) torque_gain[i] += gauss(noise.torque_gain_error);
  q_read_prev = dq_filtered = Eigen::VectorXd::Zero(n);
  for (size_t k = 0; k < feet.size(); ++k) {
    Eigen::Vector3d f, t;
    for (int i = 0; i < 3; ++i) f[i] = gauss(noise.ft_force_offset);
    for (int i = 0; i < 3; ++i) t[i] = gauss(noise.ft_torque_offset);
    ft_force_offset.push_back(f);
    ft_torque_offset.push_back(t);
  }
  for (int i = 0; i < 3; ++i) gyro_bias[i] = gauss(noise.gyro_bias);
  for (int i = 0; i < 3; ++i) accel_bias[i] = gauss(noise.accel_bias);
}

void Plant::Impl::setLegs(const std::vector<Eigen::Isometry3d>& X_RB,
                          const Eigen::Isometry3d& X_WR) {
  StabilizerState& st = stab;
  st.legs.clear();
  for (const Foot& foot : feet) {
    Leg leg;
    leg.foot_body = foot.body;
    for (int j : robot.chainTo(foot.body))
      if (!robot.joints[j].isMimic()) leg.joints.push_back(j);
    leg.X_RF_ref = X_RB[foot.body];
    leg.hip_R = leg.X_RF_ref.translation();
    for (int j : leg.joints) {
      const Joint& jt = robot.joints[j];
      const Eigen::Isometry3d X_RJ = X_RB[jt.parent_body] * jt.X_PJ;
      if (std::abs((X_RJ.linear() * jt.axis_J.normalized()).z()) < 0.7) {
        leg.hip_R = X_RJ.translation();
        break;
      }
    }
    st.legs.push_back(leg);
  }
  st.X_WR0 = X_WR;
  st.shift.setZero();
}

// One damped Gauss-Newton step per leg toward the foot pose that moves the root by `shift` (W,
// x-y) with the feet fixed: the foot keeps its orientation relative to the root and its distance
// from the hip (the leg pivots about the hip, so a straight leg needs no knee motion).
void Plant::Impl::legStep(const Eigen::Vector2d& shift) {
  StabilizerState& st = stab;
  const Eigen::Matrix3d R_RW = st.X_WR0.linear().transpose();
  const Eigen::Vector3d s_R = R_RW * Eigen::Vector3d(shift.x(), shift.y(), 0.0);
  const std::vector<Eigen::Isometry3d> X_RB = robot.bodyPosesInRoot(st.q_ref);
  for (const Leg& leg : st.legs) {
    const Eigen::Isometry3d& X_RF = X_RB[leg.foot_body];
    const Eigen::Vector3d v = leg.X_RF_ref.translation() - leg.hip_R;
    Eigen::Vector3d t = v - s_R;
    const double rest = v.squaredNorm() - t.x() * t.x() - t.y() * t.y();
    t.z() = -std::sqrt(std::max(rest, 0.25 * v.squaredNorm()));
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = leg.hip_R + t - X_RF.translation();
    const Eigen::AngleAxisd r(leg.X_RF_ref.linear() * X_RF.linear().transpose());
    e.tail<3>() = r.angle() * r.axis();
    const int nj = static_cast<int>(leg.joints.size());
    Eigen::MatrixXd J(6, nj);
    for (int i = 0; i < nj; ++i) {
      const Joint& j = robot.joints[leg.joints[i]];
      const Eigen::Isometry3d X_RJ = X_RB[j.parent_body] * j.X_PJ;
      const Eigen::Vector3d ax = X_RJ.linear() * j.axis_J.normalized();
      if (j.type == JointType::kPrismatic) {
        J.col(i) << ax, Eigen::Vector3d::Zero();
      } else {
        J.col(i) << ax.cross(X_RF.translation() - X_RJ.translation()), ax;
      }
    }
    // Damping of 1 cm (1e-4 m^2): near a straight knee the step stays bounded.
    const Eigen::Matrix<double, 6, 6> JJt =
        J * J.transpose() + 1e-4 * Eigen::Matrix<double, 6, 6>::Identity();
    Eigen::VectorXd dq = J.transpose() * JJt.ldlt().solve(e);
    const double big = dq.cwiseAbs().maxCoeff();
    if (!(big < std::numeric_limits<double>::infinity())) continue;  // a non-finite step
    if (big > 0.05) dq *= 0.05 / big;  // at most 0.05 rad per joint per step
    for (int i = 0; i < nj; ++i) {
      const Joint& j = robot.joints[leg.joints[i]];
      double& q = st.q_ref[j.coordinate];
      q = std::clamp(q + dq[i], j.lower, j.upper);
    }
  }
}

// The CoM (W, x-y) of the robot in the reference posture q_ref with its first foot where it stood
// at the reference (the kinematic CoM the PD servo realizes).
Eigen::Vector2d Plant::Impl::postureCom() const {
  const StabilizerState& st = stab;
  const std::vector<Eigen::Isometry3d> X_RB = robot.bodyPosesInRoot(st.q_ref);
  const Leg& leg = st.legs.front();
  const Eigen::Isometry3d X_WR = st.X_WR0 * leg.X_RF_ref * X_RB[leg.foot_body].inverse();
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double m = 0;
  for (size_t b = 0; b < robot.bodies.size(); ++b) {
    const SpatialInertia& in = robot.bodies[b].inertia;
    c += in.mass * (X_RB[b] * in.p_BBcm);
    m += in.mass;
  }
  return (X_WR * (c / std::max(m, 1e-9))).head<2>();
}

// p moved toward p_ref until it is inside the support polygon shrunk by the margins (or, with
// shrunk false, inside the feet's own hull).
Eigen::Vector2d Plant::Impl::clampToSupport(const Eigen::Vector2d& p, bool shrunk) const {
  const StabilizerState& st = stab;
  const Eigen::Vector2d dp = p - st.p_ref;
  double lambda = 1.0;
  for (size_t i = 0; i < st.normal.size(); ++i) {
    const double over = st.normal[i].dot(p) - (shrunk ? st.offset[i] : st.offset_edge[i]);
    if (over <= 0) continue;
    const double along = st.normal[i].dot(dp);
    if (along > 0) lambda = std::min(lambda, std::max(0.0, 1.0 - over / along));
  }
  return st.p_ref + lambda * dp;
}

// The slowest rocking mode of the standing robot on its soles (rad/s): the whole robot, rigid,
// tipping about the support centre's pitch or roll axis on the floor, against the soles' normal
// stiffness (k_n per point, sum k_n r_i^2 about the axis) less gravity's toppling m g z_c, over
// its inertia about that axis. 0 when gravity wins (no restoring stiffness).
double Plant::Impl::rockingFrequency(const std::vector<Eigen::Isometry3d>& X_RB,
                                     const Eigen::Isometry3d& X_WR) const {
  const StabilizerState& st = stab;
  Eigen::Vector2d k_sole = Eigen::Vector2d::Zero();  // about the roll (x) and pitch (y) axes
  for (const Foot& foot : feet)
    for (const Eigen::Vector3d& p : foot.points_B) {
      const Eigen::Vector2d r = (X_WR * X_RB[foot.body] * p).head<2>() - st.p_ref;
      k_sole += k_n * Eigen::Vector2d(r.y() * r.y(), r.x() * r.x());
    }
  Eigen::Vector2d inertia = Eigen::Vector2d::Zero(), topple = Eigen::Vector2d::Zero();
  for (size_t b = 0; b < robot.bodies.size(); ++b) {
    const SpatialInertia& in = robot.bodies[b].inertia;
    const Eigen::Isometry3d X_WB = X_WR * X_RB[b];
    const Eigen::Vector3d r = X_WB * in.p_BBcm - Eigen::Vector3d(st.p_ref.x(), st.p_ref.y(), 0.0);
    const Eigen::Matrix3d I_W = X_WB.linear() * in.I_BBcm_B * X_WB.linear().transpose();
    inertia += Eigen::Vector2d(I_W(0, 0) + in.mass * (r.y() * r.y() + r.z() * r.z()),
                               I_W(1, 1) + in.mass * (r.x() * r.x() + r.z() * r.z()));
    topple += Eigen::Vector2d::Constant(in.mass * config.gravity * r.z());
  }
  double w = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 2; ++i)
    w = std::min(
        w, inertia[i] > 0 ? std::sqrt(std::max(k_sole[i] - topple[i], 0.0) / inertia[i]) : 0.0);
  return w;
}

// The auto DCM gain: the loop's bandwidth k omega at three quarters of the legs' servo
// bandwidth, 0.75 / lag. Measured on rubber soles (docs/plant.md), k omega lag = 1.33 made JVRC-1
// rock and tip over under a sustained push; at 0.6 the elbow pair toppled both robots in the
// paper posture (the own robot pushed sideways, JVRC-1 backward), at 0.68 both held. Within that
// window the integrator's work grows with the gain (a faster loop, faster references): 0.75
// instead of 1.0 saves 12 % of the evaluations of the dynamics on rubber and moves the soles less
// under the elbow pair. Also at most half the soles' rocking frequency (on soft soles the robot
// rocks heel to toe at a few Hz; a DCM loop near that frequency drives the rocking: with the 1 mm
// sink, k = 3.3 rocked the soak's robot from heel to toe between pushes until a push toppled it),
// within [1, 8].
double Plant::Impl::autoDcmGain(const std::vector<Eigen::Isometry3d>& X_RB,
                                const Eigen::Isometry3d& X_WR) const {
  const StabilizerState& st = stab;
  constexpr double kServoShare = 0.75;  // k omega lag
  double k = st.lag > 0 ? kServoShare / (st.omega * st.lag) : 8.0;
  k = std::min(k, 0.5 * rockingFrequency(X_RB, X_WR) / st.omega);
  return std::clamp(k, 1.0, 8.0);
}

void Plant::Impl::buildStabilizer(std::vector<Eigen::Isometry3d>* X_RB, Eigen::Isometry3d* X_WR) {
  const PlantStabilizer& c = config.stabilizer;
  for (const auto& [name, v] :
       std::map<std::string, double>{{"disturbance_time", c.disturbance_time},
                                     {"com_time", c.com_time},
                                     {"dcm_gain", c.dcm_gain},
                                     {"max_shift", c.max_shift},
                                     {"margin", c.margin},
                                     {"single_foot_margin", c.single_foot_margin}})
    if (!(v >= 0.0 && std::isfinite(v)))
      throw std::invalid_argument("PlantStabilizer: " + name + " must be >= 0 (0 = auto), got " +
                                  std::to_string(v));
  StabilizerState& st = stab;
  st.q_ref = q_des;
  st.on = c.enabled && compliant && robot.floating_base && feet.size() >= 2;
  if (!st.on) return;
  const double g = config.gravity;
  // Support polygon of the feet as they stand, its centre (the reference ZMP) and the margins.
  std::vector<Eigen::Vector3d> pts;
  std::vector<int> foot_of;
  double width = std::numeric_limits<double>::infinity();
  for (size_t k = 0; k < feet.size(); ++k) {
    const Foot& foot = feet[k];
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector2d hi = -lo;
    for (const Eigen::Vector3d& p : foot.points_B) {
      pts.push_back(*X_WR * (*X_RB)[foot.body] * p);
      foot_of.push_back(static_cast<int>(k));
      lo = lo.cwiseMin(pts.back().head<2>());
      hi = hi.cwiseMax(pts.back().head<2>());
    }
    width = std::min(width, (hi - lo).minCoeff());
  }
  const std::vector<int> h = hull2d(pts);
  st.support.clear();
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector2d hi = -lo;
  for (int i : h) {
    st.support.push_back(pts[i].head<2>());
    lo = lo.cwiseMin(pts[i].head<2>());
    hi = hi.cwiseMax(pts[i].head<2>());
  }
  st.p_ref = 0.5 * (lo + hi);
  st.margin = c.margin > 0 ? c.margin : 0.2 * width;
  st.margin_single = c.single_foot_margin > 0 ? c.single_foot_margin : 0.4 * width;
  st.normal.clear();
  st.offset.clear();
  st.offset_edge.clear();
  for (size_t i = 0; i < st.support.size(); ++i) {
    const size_t j = (i + 1) % st.support.size();
    const Eigen::Vector2d e = st.support[j] - st.support[i];
    if (e.norm() < 1e-9) continue;
    const Eigen::Vector2d n = Eigen::Vector2d(e.y(), -e.x()).normalized();
    // An edge along one foot's side: a ZMP near it unloads the other feet, which then slide.
    const bool single = foot_of[h[i]] == foot_of[h[j]];
    st.normal.push_back(n);
    st.offset.push_back(n.dot(st.support[i]) - (single ? st.margin_single : st.margin));
    st.offset_edge.push_back(n.dot(st.support[i]));
  }
  // The standing posture: the legs move the root until the posture's CoM is over p_ref.
  setLegs(*X_RB, *X_WR);
  for (int it = 0; it < 60; ++it) {
    st.shift += st.p_ref - postureCom();
    for (int k = 0; k < 3; ++k) legStep(st.shift);
  }
  const Leg& leg = st.legs.front();
  *X_WR = st.X_WR0 * leg.X_RF_ref * robot.bodyPosesInRoot(st.q_ref)[leg.foot_body].inverse();
  q_des = st.q_ref;
  *X_RB = robot.bodyPosesInRoot(q_des);
  setLegs(*X_RB, *X_WR);
  // Gains from the CoM height.
  Eigen::Vector3d c_R = Eigen::Vector3d::Zero();
  for (size_t b = 0; b < robot.bodies.size(); ++b)
    c_R += robot.bodies[b].inertia.mass * ((*X_RB)[b] * robot.bodies[b].inertia.p_BBcm);
  const double z_c = std::max((*X_WR * (c_R / std::max(robot.totalMass(), 1e-9))).z(), 0.05);
  st.omega = std::sqrt(g / z_c);
  st.tau_d = c.disturbance_time > 0 ? c.disturbance_time : 2.0 * period;
  st.tau_c = c.com_time;
  st.k_dcm = c.dcm_gain;  // 0 = auto: set once the PD gains and the sole stiffness are known
  st.max_shift = c.max_shift > 0 ? c.max_shift : 0.2 * z_c;
}

void Plant::Impl::stabilize(const SimTK::State& s) {
  StabilizerState& st = stab;
  const double T = period;
  // 1. ZMP from the foot wrenches.
  Eigen::Vector3d f = Eigen::Vector3d::Zero(), m_O = Eigen::Vector3d::Zero();
  for (size_t k = 0; k < feet.size(); ++k) {
    SimTK::SpatialVec F;
    footWrenchW(static_cast<int>(k), s, &F);
    const Eigen::Vector3d o = toEigen(sb.bodies[feet[k].body].getBodyOriginLocation(s));
    f += toEigen(F[1]);
    m_O += toEigen(F[0]) + o.cross(toEigen(F[1]));
  }
  const double weight = robot.totalMass() * config.gravity;
  if (f.z() > 0.2 * weight) {
    const Eigen::Vector2d p(-m_O.y() / f.z(), m_O.x() / f.z());
    // 2. External moment as a ZMP offset, LIPM: p = c - c_ddot / omega^2 + d.
    const Eigen::Vector2d c = toEigen(sb.matter.calcSystemMassCenterLocationInGround(s)).head<2>();
    const Eigen::Vector2d a =
        toEigen(sb.matter.calcSystemMassCenterAccelerationInGround(s)).head<2>();
    const Eigen::Vector2d d = p - c + a / (st.omega * st.omega);
    // A model that went non-finite starts over at the measured CoM (never seen with the guard
    // below; kept so that a bad reading cannot reach the references).
    if (st.model_set && !(st.c_model.allFinite() && st.v_model.allFinite() &&
                          st.d_hat.allFinite() && st.c_int.allFinite()))
      st.model_set = false;
    if (!d.allFinite() || !c.allFinite()) return;
    if (!st.model_set) {
      st.model_set = true;
      st.c_model = c;
      st.v_model.setZero();
      st.c_int.setZero();
      st.d_hat = d;
    }
    st.d_hat += (T / st.tau_d) * (d - st.d_hat);
    // 3. Divergent component of motion (DCM, capture point) of the internal LIPM, its
    // equilibrium with the push (leaning into it until the ZMP is back at p_ref), and the ZMP
    // that brings it there, kept inside the support polygon.
    const Eigen::Vector2d xi = st.c_model + st.v_model / st.omega;
    const Eigen::Vector2d xi_eq = st.p_ref - st.d_hat;
    const Eigen::Vector2d p_des = clampToSupport(xi + st.d_hat + st.k_dcm * (xi - xi_eq));
    const Eigen::Vector2d a_model = st.omega * st.omega * (st.c_model - p_des + st.d_hat);
    st.v_model += T * a_model;
    st.c_model += T * st.v_model;
    // The model stays capturable: its DCM plus the push's ZMP offset no farther out than the
    // feet's edge. Beyond it no ZMP the feet can make holds the push; the real robot falls and
    // the model leans at that limit, instead of diverging as e^(omega t) until its numbers
    // overflow (the fallen soak robot's model reached 1e290 m in 200 s, then NaN references).
    const Eigen::Vector2d xi_new = st.c_model + st.v_model / st.omega;
    const Eigen::Vector2d xi_held = clampToSupport(xi_new + st.d_hat, false) - st.d_hat;
    if (xi_held != xi_new) st.v_model = st.omega * (xi_held - st.c_model);
    st.zmp = p;
    st.zmp_des = p_des;
    if (st.tau_c > 0) st.c_int += (T / st.tau_c) * (st.c_model - c);
  }
  // 4. CoM servo: the root shift that puts the reference posture's CoM on the model's.
  if (st.model_set) {
    st.shift += st.c_model + st.lag * st.v_model + st.c_int - postureCom();
    const double n = st.shift.norm();
    if (!std::isfinite(n)) st.shift.setZero();
    if (n > st.max_shift) st.shift *= st.max_shift / n;
  }
  // 5. Leg inverse kinematics toward the shifted root.
  legStep(st.shift);
  // The new references are reached at the end of the next control period. Guard: a reference
  // is finite and within its joint's limits, whatever the state fed the stabilizer.
  ramp_t0 = s.getTime();
  for (size_t i = 0; i < pd.size(); ++i) {
    const Joint& j = robot.joints[robot.jointOfCoordinate(static_cast<int>(i))];
    double& q = st.q_ref[static_cast<Eigen::Index>(i)];
    if (!std::isfinite(q)) q = pd[i].q_next;
    q = std::clamp(q, j.lower, j.upper);
    pd[i].q_des = pd[i].q_next;
    pd[i].q_next = q;
  }
}

// Steps the integrator to the period's end t, accumulating the period means over its internal
// steps. One restart of the integrator (order 1, a new Jacobian) on failure before giving up with
// the plant's time and the robot's tilt rather than the integrator's message alone.
void Plant::Impl::stepTo(double t) {
  while (integ->getTime() < t) {
    try {
      const double t0 = integ->getTime();
      integ->stepTo(t);
      if (config.period_mean_sensors && integ->getTime() > t0) {
        // The trapezoid over this internal step (its end already realized by the integrator):
        // the steps are short where the state, and so the contact forces, change fast.
        readInstant(integ->getState(), &step_end);
        const double w = 0.5 * (integ->getTime() - t0) / period;
        for (size_t k = 0; k < means.wrench_S.size(); ++k)
          means.wrench_S[k] += w * (step_start.wrench_S[k] + step_end.wrench_S[k]);
        means.tau += w * (step_start.tau + step_end.tau);
        means.a_I += w * (step_start.a_I + step_end.a_I);
        std::swap(step_start, step_end);
      }
    } catch (const std::exception& e) {
      if (retried_step)
        throw std::runtime_error("Plant: the simulation failed at plant time " +
                                 std::to_string(plantTime(integ->getState())) + " s (base tilt " +
                                 std::to_string(baseTiltDeg()) + " degrees): " + e.what());
      retried_step = true;
      ++stats.failed_step;
      integ->updAdvancedState().invalidateAllCacheAtOrAbove(SimTK::Stage::Dynamics);
      integ->reinitialize();
    }
  }
}

void Plant::Impl::advance() {
  ++period_index;
  const double t_next = static_cast<double>(period_index) * period;
  if (config.period_mean_sensors) {
    for (auto& w : means.wrench_S) w.setZero();
    means.tau.setZero();
    means.a_I.setZero();
    readInstant(integ->getState(), &step_start);
  }
  stepTo(t_next);
  retried_step = false;
  if (stab.running) stabilize(integ->getState());
  // A restart (order 1, a new Jacobian: the plant's, or 87 evaluations of the dynamics) only
  // for a force jump; a joint's small stick/slip jump is left to the error control (with friction
  // on every joint, restarting on each came every 1.7 periods and cost 2/3 of the plant's time).
  bool small_jump = false;
  if (updateFriction(integ->getState(), &small_jump)) {
    SimTK::State& s = integ->updAdvancedState();
    s.invalidateAllCacheAtOrAbove(SimTK::Stage::Dynamics);
    integ->reinitialize();
  } else if (small_jump) {
    integ->updAdvancedState().invalidateAllCacheAtOrAbove(SimTK::Stage::Dynamics);
  }
}

void Plant::Impl::placeAndSettle() {
  means.wrench_S.assign(feet.size(), Eigen::Matrix<double, 6, 1>::Zero());
  means.tau = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(pd.size()));
  step_start = step_end = means;
  // The first sample's "period" is the initial instant.
  if (config.period_mean_sensors) readInstant(integ->getState(), &means);
  const long n = std::lround(config.settle_time / period);
  // Base damping with a time constant of 1/20 s for the whole robot's translation and rotation.
  const double m = std::max(robot.totalMass(), 1e-3);
  settle_c_lin = 20.0 * m;
  settle_c_ang = 20.0 * m * 0.1;
  base_damping = n > 0;
  settling = true;
  // Hold the base damped for the first half of the settling time, then let it go.
  const long release = (n * 1) / 2;
  // The stabilizer starts when the base is released (the damping would carry its moments).
  stab.running = stab.on && n == 0;
  // The joints' friction waits for the release: the joints come to rest under the PD and gravity
  // alone, then each friction is anchored where its joint is, sticking and unloaded. With it from
  // the start, the posture's sag under gravity broke the joints loose and they crept, stick and
  // slip, through the whole damped half (friction on every joint: 1.5 times the settling's
  // evaluations, 1.8 times its Jacobians; docs/plant.md, "The settling").
  std::vector<FrictionJoint> held;
  if (n > 0) std::swap(held, friction);
  for (long i = 0; i < n; ++i) {
    if (i == release) {
      friction = std::move(held);
      for (FrictionJoint& fj : friction) {
        fj.anchor = integ->getState().getQ()[fj.q];
        fj.slipping = false;
      }
      stab.running = stab.on;
    }
    if (i == release && base_damping) {
      base_damping = false;
      SimTK::State& s = integ->updAdvancedState();
      s.invalidateAllCacheAtOrAbove(SimTK::Stage::Dynamics);
      integ->reinitialize();
    }
    advance();
  }
  base_damping = false;
  settling = false;
  settling_work = integratorTotals();
  t_offset = static_cast<double>(period_index) * period;
  settled.t = integ->getState().getTime();
  settled.y = integ->getState().getY();
  settled.feet = feet;
  settled.friction = friction;
  settled.pd = pd;
  settled.stab = stab;
  settled.ramp_t0 = ramp_t0;
  settled.period_index = period_index;
  settled.means = means;
  stats = PlantRestarts{};  // the settling's are not the run's
  startSettled();
}

// The run starts at the settled state, the integrator restarted there (a reinitialization keeps
// no history: a restart continues exactly as a new plant does).
void Plant::Impl::startSettled() {
  feet = settled.feet;
  friction = settled.friction;
  pd = settled.pd;
  stab = settled.stab;
  ramp_t0 = settled.ramp_t0;
  period_index = settled.period_index;
  means = settled.means;
  sample = 0;
  SimTK::State& s = integ->updAdvancedState();
  s.setTime(settled.t);
  s.updY() = settled.y;
  sb.system.realize(s, SimTK::Stage::Velocity);
  s.invalidateAllCacheAtOrAbove(SimTK::Stage::Dynamics);
  integ->reinitialize();
  ++stats.run;
  integ_at_start = integratorTotals();
}

Eigen::Matrix<double, 6, 1> Plant::Impl::sensorWrench(int k, const SimTK::State& s) const {
  SimTK::SpatialVec F;
  footWrenchW(k, s, &F);
  const Eigen::Isometry3d X_WB = toEigen(sb.bodies[feet[k].body].getBodyTransform(s));
  const Eigen::Isometry3d X_WS = X_WB * feet[k].X_BS;
  const Eigen::Vector3d f_W = toEigen(F[1]);
  const Eigen::Vector3d tau_So_W =
      toEigen(F[0]) - (X_WS.translation() - X_WB.translation()).cross(f_W);
  Eigen::Matrix<double, 6, 1> w;
  w.head<3>() = X_WS.linear().transpose() * f_W;
  w.tail<3>() = X_WS.linear().transpose() * tau_So_W;
  return w;
}

Eigen::Vector3d Plant::Impl::specificForce(const SimTK::State& s) const {
  const SimTK::MobilizedBody& mb = sb.bodies[imu_body];
  const Eigen::Matrix3d R_IW = (toEigen(mb.getBodyRotation(s)) * X_BI.linear()).transpose();
  const Eigen::Vector3d a_W =
      toEigen(mb.findStationAccelerationInGround(s, toSim(Eigen::Vector3d(X_BI.translation()))));
  return R_IW * (a_W - Eigen::Vector3d(0, 0, -config.gravity));
}

void Plant::Impl::readInstant(const SimTK::State& s, SensorMeans* r) const {
  sb.system.realize(s, SimTK::Stage::Acceleration);
  for (size_t k = 0; k < feet.size(); ++k) r->wrench_S[k] = sensorWrench(static_cast<int>(k), s);
  for (size_t i = 0; i < pd.size(); ++i) r->tau[static_cast<Eigen::Index>(i)] = pdTorque(pd[i], s);
  r->a_I = specificForce(s);
}

void Plant::Impl::sampleInto(SensorFrame* sensors, TruthFrame* truth) {
  SimTK::State& s = integ->updAdvancedState();
  sb.system.realize(s, SimTK::Stage::Acceleration);
  const double t = static_cast<double>(sample) * period;
  const int n = robot.dof();
  const bool period_means = config.period_mean_sensors;
  if (sensors) {
    if (sensors->q.size() != n || sensors->wrenches.size() != layout.force_sensors.size())
      sensors->resize(layout);
    sensors->t = t;
    // First-order low-pass of the encoder difference (exact for a constant input over a period).
    const double lp = noise.velocity_cutoff > 0
                          ? 1.0 - std::exp(-2.0 * M_PI * noise.velocity_cutoff * period)
                          : 0.0;
    for (int i = 0; i < n; ++i) {
      const PdJoint& p = pd[i];
      double q = s.getQ()[p.q] + gauss(noise.encoder_noise);
      if (noise.encoder_resolution > 0)
        q = std::round(q / noise.encoder_resolution) * noise.encoder_resolution;
      sensors->q[i] = q;
      if (noise.velocity_cutoff > 0) {
        if (!have_q_read) {
          q_read_prev[i] = q;
          dq_filtered[i] = s.getU()[p.u];  // the controller starts with the robot at rest
        }
        dq_filtered[i] += lp * ((q - q_read_prev[i]) / period - dq_filtered[i]);
        q_read_prev[i] = q;
        sensors->dq[i] = dq_filtered[i] + gauss(noise.velocity_noise);
      } else {
        sensors->dq[i] = s.getU()[p.u] + gauss(noise.velocity_noise);
      }
      const double tau_true = period_means ? means.tau[i] : pdTorque(p, s);
      double tau = torque_gain[i] * tau_true + torque_bias[i] + gauss(noise.torque_noise);
      const double effort = robot.joints[robot.jointOfCoordinate(i)].effort;
      if (std::isfinite(effort) && effort > 0) tau = std::clamp(tau, -effort, effort);
      sensors->tau[i] = tau;
    }
    have_q_read = true;
    for (size_t k = 0; k < feet.size(); ++k) {
      const Eigen::Matrix<double, 6, 1> w_S =
          period_means ? means.wrench_S[k] : sensorWrench(static_cast<int>(k), s);
      WrenchReading& w = sensors->wrenches[k];
      w.f_S = w_S.head<3>();
      w.tau_S = w_S.tail<3>();
      w.f_S += ft_force_offset[k];
      w.tau_S += ft_torque_offset[k];
      for (int i = 0; i < 3; ++i) w.f_S[i] += gauss(noise.ft_force_noise);
      for (int i = 0; i < 3; ++i) w.tau_S[i] += gauss(noise.ft_torque_noise);
      if (noise.ft_force_range > 0)
        w.f_S = w.f_S.cwiseMax(-noise.ft_force_range).cwiseMin(noise.ft_force_range);
      if (noise.ft_torque_range > 0)
        w.tau_S = w.tau_S.cwiseMax(-noise.ft_torque_range).cwiseMin(noise.ft_torque_range);
    }
    const SimTK::MobilizedBody& mb = sb.bodies[imu_body];
    const Eigen::Isometry3d X_WI = toEigen(mb.getBodyTransform(s)) * X_BI;
    const Eigen::Matrix3d R_IW = X_WI.linear().transpose();
    Eigen::Quaterniond q_WI(X_WI.linear());
    if (noise.orientation_noise > 0) {
      Eigen::Vector3d e;
      for (int i = 0; i < 3; ++i) e[i] = gauss(noise.orientation_noise);
      if (e.norm() > 0)
        q_WI = q_WI * Eigen::Quaterniond(Eigen::AngleAxisd(e.norm(), e.normalized()));
    }
    sensors->imu.q_WI = q_WI.normalized();
    sensors->imu.w_WI_I = R_IW * toEigen(mb.getBodyAngularVelocity(s));
    sensors->imu.a_I = period_means ? means.a_I : specificForce(s);
    sensors->imu.w_WI_I += gyro_bias;
    sensors->imu.a_I += accel_bias;
    for (int i = 0; i < 3; ++i) sensors->imu.w_WI_I[i] += gauss(noise.gyro_noise);
    for (int i = 0; i < 3; ++i) sensors->imu.a_I[i] += gauss(noise.accel_noise);
    // The offsets and biases walk on to the next sample.
    const double sqrt_T = std::sqrt(period);
    for (size_t k = 0; k < feet.size(); ++k)
      for (int i = 0; i < 3; ++i) {
        ft_force_offset[k][i] += gauss(noise.ft_force_drift * sqrt_T);
        ft_torque_offset[k][i] += gauss(noise.ft_torque_drift * sqrt_T);
      }
    for (int i = 0; i < 3; ++i) gyro_bias[i] += gauss(noise.gyro_bias_walk * sqrt_T);
    for (int i = 0; i < 3; ++i) accel_bias[i] += gauss(noise.accel_bias_walk * sqrt_T);
  }
  if (truth) {
    truth->t = t;
    truth->contacts.clear();
    for (size_t i = 0; i < ext.size(); ++i) {
      const ExtForce& e = ext[i];
      if (!e.spec.active(t)) continue;
      ContactTruth ct;
      ct.contact = static_cast<int>(i);
      ct.body = e.body;
      ct.p_BC = e.p_B;
      ct.p_WC = toEigen(sb.bodies[e.body].findStationLocationInGround(s, toSim(e.p_B)));
      ct.f_W = toEigen(forceW(e, s, t));
      truth->contacts.push_back(ct);
    }
    truth->X_WB = toEigen(sb.bodies[0].getBodyTransform(s));
  }
}

// ---------------------------------------------------------------------------------------------
// Plant

Plant::Plant(const RobotModel& robot, const PlantConfig& config)
    : impl_(std::make_unique<Impl>(robot, config)) {
  impl_->build();
  impl_->placeAndSettle();
}

Plant::~Plant() = default;

void Plant::restart(std::uint64_t seed, const std::vector<ExternalForce>& contacts) {
  impl_->setContacts(contacts);
  impl_->config.seed = seed;
  impl_->drawRunNoise();
  impl_->startSettled();
}

const SensorLayout& Plant::layout() const { return impl_->layout; }
const RobotModel& Plant::robot() const { return impl_->robot; }
const PlantConfig& Plant::config() const { return impl_->config; }
double Plant::time() const { return static_cast<double>(impl_->sample) * impl_->period; }

void Plant::step(SensorFrame* sensors, TruthFrame* truth) {
  impl_->sampleInto(sensors, truth);
  impl_->advance();
  ++impl_->sample;
}

void Plant::run(double t_end, std::vector<SensorFrame>* sensors, std::vector<TruthFrame>* truth) {
  SensorFrame s;
  TruthFrame tr;
  while (time() < t_end - 1e-9 * impl_->period) {
    step(sensors ? &s : nullptr, truth ? &tr : nullptr);
    if (sensors) sensors->push_back(s);
    if (truth) truth->push_back(tr);
  }
}

RobotState Plant::trueState() const {
  RobotState x;
  detail::readState(impl_->robot, impl_->sb, impl_->integ->getState(), &x);
  return x;
}

const std::vector<PlantGains::Gain>& Plant::gains() const { return impl_->gains; }
const PlantRestarts& Plant::restarts() const { return impl_->stats; }
const PlantIntegratorStats& Plant::settlingStats() const { return impl_->settling_work; }
PlantIntegratorStats Plant::integratorStats() const {
  PlantIntegratorStats d = impl_->integratorTotals();
  d -= impl_->integ_at_start;
  return d;
}

Eigen::MatrixXd Plant::dynamicsJacobian(bool finite_difference) const {
  const Impl& m = *impl_;
  SimTK::State s = m.integ->getState();
  m.sb.system.realize(s, SimTK::Stage::Velocity);
  const int ny = s.getNY();
  Eigen::MatrixXd J(ny, ny);
  if (!finite_difference) {
    m.sizeJacobianScratch(s);
    m.stiffJacobian(s, J.data(), ny, ny);
    return J;
  }
  const SimTK::Vector y0 = s.getY();
  SimTK::Vector y = y0;
  for (int j = 0; j < ny; ++j) {
    const double h = 1e-7 * std::max(1.0, std::abs(y0[j]));
    Eigen::VectorXd f[2];
    for (int side = 0; side < 2; ++side) {
      y[j] = y0[j] + (side == 0 ? h : -h);
      s.updY() = y;
      m.sb.system.realize(s, SimTK::Stage::Acceleration);
      f[side] = Eigen::Map<const Eigen::VectorXd>(&s.getYDot()[0], ny);
    }
    y[j] = y0[j];
    J.col(j) = (f[0] - f[1]) / (2.0 * h);
  }
  return J;
}
const Eigen::VectorXd& Plant::postureQ() const { return impl_->q_des; }

Eigen::VectorXd Plant::references() const {
  Eigen::VectorXd q(static_cast<Eigen::Index>(impl_->pd.size()));
  for (size_t i = 0; i < impl_->pd.size(); ++i)
    q[static_cast<Eigen::Index>(i)] = impl_->pd[i].q_next;
  return q;
}

PlantStabilizerReading Plant::stabilizer() const {
  const StabilizerState& st = impl_->stab;
  PlantStabilizerReading r;
  r.running = st.running;
  r.dcm_gain = st.k_dcm;
  r.margin = st.margin;
  r.single_foot_margin = st.margin_single;
  r.rocking_frequency = st.rocking;
  r.p_ref = st.p_ref;
  r.zmp = st.zmp;
  r.d_hat = st.d_hat;
  r.com_model = st.c_model;
  r.dcm_model = st.omega > 0 ? Eigen::Vector2d(st.c_model + st.v_model / st.omega) : st.c_model;
  r.zmp_desired = st.zmp_des;
  r.shift = st.shift;
  return r;
}
const std::vector<int>& Plant::footBodies() const { return impl_->foot_bodies; }
const std::vector<Eigen::Vector3d>& Plant::footPoints(int k) const {
  return impl_->feet.at(k).points_B;
}

}  // namespace proprio
