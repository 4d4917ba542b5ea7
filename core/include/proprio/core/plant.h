#pragma once
/// @file
/// The simulation plant: a Simbody humanoid that stands on a floor under joint position control,
/// is pushed by external forces, and reports only what a real robot's sensors see (SensorFrame),
/// with ground truth on a separate channel (TruthFrame).
///
/// World frame W (the observer relies on it): the floor is the plane z = 0, z up, gravity
/// -9.81 m/s^2 along z. The robot starts in the configured posture with the root body level (its
/// orientation the identity, x forward), its lowest foot contact point at z = 0 and the origin of
/// W midway (in x-y) between the two sole frames (frames whose name contains "sole" on the foot
/// bodies; the centroid of a foot's contact points when it has none). With compliant feet the
/// soles sink slightly into the floor at equilibrium (about PlantContact::sink).
/// The posture is held by the PD controller during PlantConfig::settle_time; the settled state is t
/// = 0, and external forces are defined on that clock. The joints' friction (JointFriction) acts
/// from the base's release on (PlantConfig::settle_time): the joints first settle under the PD and
/// gravity alone, then each friction starts sticking and unloaded where its joint came to rest.
///
/// Foot bodies are the bodies that own the force/torque sensor frames. Only they touch the floor.
/// External forces act from plant time 0 on (never during settling). A fixed-base robot (loaded
/// with floating_base = false) has its root welded at the identity, is not placed, and has no
/// force sensors unless PlantConfig::force_sensors names some.
///
/// What the plant knows and the observer does not: joint friction, the floor model, and (when the
/// observer gets perturbModel()'s model) the exact mass properties.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "proprio/core/multibody.h"
#include "proprio/core/robot_model.h"
#include "proprio/core/sensors.h"

namespace proprio {

/// Friction of one joint, acting in the plant only (the observer's model does not know it).
/// Sliding: -coulomb * sign(dq) - viscous * dq. Sticking (true stiction): the joint holds any
/// load up to static_friction without moving (a stiff spring-damper anchored where the joint
/// stuck), so that load does not show in the motor torque.
struct JointFriction {
  double coulomb = 0.0;          ///< N m (N for a prismatic joint)
  double viscous = 0.0;          ///< N m s/rad
  double static_friction = 0.0;  ///< N m; >= coulomb (0 = no stiction)
  /// Stiffness of the stiction spring, N m/rad; 0 = auto: 20 times the joint's PD kp (the PD then
  /// sees about 5 % of a load that friction holds).
  double stiffness = 0.0;
};

/// An external contact force on the robot.
///
/// Time profile (plant time, t = 0 after settling): an envelope s(t) that is 0 before `start`,
/// rises linearly to 1 over `ramp` seconds, stays 1, falls linearly to 0 over the last `ramp`
/// seconds before `end`, and is 0 after `end`. The force is s(t) * f(t) where f(t) = f, or, when
/// `turns`, f(t) = f + u (turn_to - f) with u = (t - start) / (end - start) (the direction turns
/// linearly toward turn_to and the magnitude interpolates too).
struct ExternalForce {
  std::string link;  ///< URDF link (a merged link is fine) the force acts on
  Eigen::Vector3d p_L = Eigen::Vector3d::Zero();  ///< application point, in the link frame L
  Eigen::Vector3d f = Eigen::Vector3d::Zero();    ///< force on the robot, in W (or L, see below)
  bool in_link_frame = false;  ///< f and turn_to are in L (they follow the link) instead of W
  double start = 0.0;          ///< s, >= 0
  double end = std::numeric_limits<double>::infinity();  ///< s, > start (infinite: never ends)
  double ramp = 0.0;                                     ///< s, >= 0
  bool turns = false;                                    ///< needs a finite end
  Eigen::Vector3d turn_to = Eigen::Vector3d::Zero();

  /// The force vector (in W or L as configured) at time t, envelope included. Cost: O(1).
  Eigen::Vector3d at(double t) const;
  /// True while s(t) > 0.
  bool active(double t) const;
};

/// Concrete noise figures (standard deviations of zero-mean Gaussian draws unless noted). "Per
/// run" figures are drawn once from the seed at construction; "walk" figures are random walks
/// b_{k+1} = b_k + sigma sqrt(T) n_k (units per sqrt(s)) starting at the per-run draw.
struct NoiseFigures {
  double encoder_resolution = 0.0;  ///< rad (m) per count; q is rounded to it (0 = none)
  double encoder_noise = 0.0;       ///< rad
  /// Joint velocity. velocity_cutoff = 0: the true rate plus velocity_noise. velocity_cutoff > 0:
  /// what a joint controller computes from the encoder, the backward difference of successive
  /// (quantized) q readings through a first-order low-pass of this cutoff (Hz), plus
  /// velocity_noise.
  double velocity_noise = 0.0;   ///< rad/s
  double velocity_cutoff = 0.0;  ///< Hz
  /// Motor torque from current: tau_read = (1 + g_j) tau + b_j + noise, with a per-run gain error
  /// g_j (std torque_gain_error, a fraction) and offset b_j (std torque_bias) per joint.
  double torque_noise = 0.0;       ///< N m
  double torque_bias = 0.0;        ///< N m, std of a per-joint constant offset drawn once
  double torque_gain_error = 0.0;  ///< std of the per-joint relative gain error drawn once
  double ft_force_noise = 0.0;     ///< N
  double ft_torque_noise = 0.0;    ///< N m
  /// Force/torque sensor offsets: per run (per sensor and axis) and their slow drift (walk).
  double ft_force_offset = 0.0;   ///< N
  double ft_torque_offset = 0.0;  ///< N m
  double ft_force_drift = 0.0;    ///< N / sqrt(s)
  double ft_torque_drift = 0.0;   ///< N m / sqrt(s)
  double gyro_noise = 0.0;        ///< rad/s
  double accel_noise = 0.0;       ///< m/s^2
  /// IMU biases (per axis): turn-on (per run) and in-run random walk.
  double gyro_bias = 0.0;          ///< rad/s
  double gyro_bias_walk = 0.0;     ///< rad/s / sqrt(s)
  double accel_bias = 0.0;         ///< m/s^2
  double accel_bias_walk = 0.0;    ///< m/s^2 / sqrt(s)
  double orientation_noise = 0.0;  ///< rad, a random small rotation per sample
  /// Ranges: readings are clipped to +-range per component (0 = no range). Motor torque readings
  /// are always clipped to the joint's URDF effort limit when it is finite (the drive's current
  /// range); the plant does not limit the torque the joint actually gets.
  double ft_force_range = 0.0;   ///< N
  double ft_torque_range = 0.0;  ///< N m
};

/// Sensor noise: a preset plus per-channel overrides.
///
/// Presets: `none` (all zero) and `realistic`, figures of an HRP-4-class robot (where each
/// magnitude comes from: docs/sensors.md):
///  - encoders: 2^17 counts per revolution (17-bit absolute encoder on the joint side, 4.8e-5
///    rad per count), noise 0;
///  - joint velocity: the backward difference of the encoder readings through a 50 Hz first-order
///    low-pass (no added noise);
///  - motor torque from current: noise 0.1 N m, per-joint offset std 0.2 N m, per-joint gain
///    error std 5 %;
///  - force/torque sensors: noise 0.3 N and 0.02 N m, offsets 0.5 N and 0.02 N m per run,
///    drifting 0.002 N/sqrt(s) and 1e-4 N m/sqrt(s) (0.12 N and 0.006 N m in an hour);
///  - gyro: noise 1e-3 rad/s, turn-on bias 2e-3 rad/s, bias walk 2e-6 rad/s/sqrt(s);
///  - accelerometer: noise 0.01 m/s^2, turn-on bias 0.02 m/s^2, bias walk 2e-5 m/s^2/sqrt(s);
///  - orientation noise 1e-3 rad; no ranges.
/// Every draw comes from one std::mt19937_64 seeded with PlantConfig::seed.
struct NoiseConfig {
  enum class Preset { kNone, kRealistic };
  Preset preset = Preset::kNone;
  std::optional<double> encoder_resolution, encoder_noise, velocity_noise, torque_noise,
      torque_bias, ft_force_noise, ft_torque_noise, gyro_noise, accel_noise, orientation_noise;
  std::optional<double> velocity_cutoff, torque_gain_error, ft_force_offset, ft_torque_offset,
      ft_force_drift, ft_torque_drift, gyro_bias, gyro_bias_walk, accel_bias, accel_bias_walk,
      ft_force_range, ft_torque_range;

  static NoiseConfig none();
  static NoiseConfig realistic();
  /// The preset's figures with the overrides applied. @throws std::invalid_argument on a
  /// negative figure (naming it).
  NoiseFigures figures() const;
};

/// Floor contact (compliant feet). Each foot touches the floor at a set of points (the bottom
/// vertices of the foot's convex hull unless given); per point a Hunt-Crossley normal force
/// fn = k d (1 + c d_dot) (d penetration) and elastic friction with true stiction: a tangential
/// spring-damper to an anchor, saturated at mu_static fn while sticking and at
/// (mu_dynamic + mu_viscous |v|) fn while slipping. The robot can tip and slip.
struct PlantContact {
  /// Normal stiffness per point, N/m; 0 = auto: weight / (number of points * sink), or, with
  /// sole_modulus > 0, a rubber pad under each sole: the feet's summed support area A (the 2D
  /// hulls of their points) times sole_modulus / sole_thickness, shared by the points
  /// (docs/plant.md gives the values and sources).
  double stiffness = 0.0;
  double sink = 1e-3;  ///< m, the auto stiffness's static sink depth
  /// E of a rubber sole of Shore A 60-65, Pa (Gent's relation: 3.6-4.3 MPa; docs/plant.md). The
  /// scenarios' default soles (`simulation.soles: rubber`, with period-mean sensors) and the push
  /// table's.
  static constexpr double kRubberModulus = 4e6;
  /// E, Pa (0 = off, the 1 mm sink; rubber: kRubberModulus, the scenarios' default)
  double sole_modulus = 0.0;
  double sole_thickness = 5e-3;  ///< t, m
  double dissipation = 100.0;    ///< c, s/m (Hunt-Crossley; docs/plant.md)
  double mu_static = 0.9;
  double mu_dynamic = 0.7;
  double mu_viscous = 0.0;  ///< s/m
  /// Tangential (stiction) spring per point, N/m; 0 = the normal stiffness, or with rubber soles
  /// their shear stiffness, a third of the normal one (G = E / 3 for an incompressible solid).
  double tangential_stiffness = 0.0;
  /// N: a point's stick/slip transition restarts the implicit integrator only when its tangential
  /// force jumps by more than this; 0 = auto: PlantConfig::accuracy times the tangential
  /// stiffness (the force of a stretch equal to the accuracy, in m, as a joint's tolerance is its
  /// PD torque at a deflection equal to the accuracy, in rad).
  double jump_tolerance = 0.0;
  /// Contact points per foot body, keyed by the URDF link (or frame) of the foot body, points in
  /// that link's frame. Feet not listed get points from their mesh hull.
  std::map<std::string, std::vector<Eigen::Vector3d>> points;
  /// Bottom hull vertices within this height of the lowest one are contact candidates (m).
  double mesh_tolerance = 1e-3;
  /// At most this many points per foot from the mesh (the candidates' 2D hull, subsampled).
  int max_points_per_foot = 8;
};

/// PD position control, per independent joint: tau = kp (q_des - q) - kd dq (mimic joints
/// follow their masters and get no PD). The motor torque sensor reads this tau. Auto gains from the
/// model at the posture:
///   kp_j = max(kp_min, stiffness_factor * g * m_j r_j, omega_min^2 * Ieff_j)
///   kd_j = 2 damping_ratio sqrt(kp_j * Id_j)
/// where m_j r_j is the largest static moment the joint holds (the outboard subtree's mass times
/// its centre of mass's distance from the axis, or, for joints between the root and a foot, the
/// same for the rest of the robot pivoting on the standing foot), Ieff_j = 1 / (M^-1)_jj the
/// effective inertia of the joint's motion (floating base, feet free), and Id_j the larger of
/// Ieff_j and the inertia about the axis of the side the joint moves (the outboard subtree, or
/// the rest of the robot for leg joints) with the implicit integrator, Ieff_j with the explicit
/// ones. Tested to hold the project's 40 kg model and the 65 kg JVRC-1 upright untuned.
struct PlantGains {
  double stiffness_factor = 30.0;  ///< static deflection under gravity <= 1/factor rad
  double damping_ratio = 0.7;
  double omega_min = 20.0;  ///< rad/s
  double kp_min = 1.0;      ///< N m/rad
  struct Gain {
    double kp = 0.0, kd = 0.0;
  };
  std::map<std::string, Gain> overrides;  ///< by joint name
};

/// Standing stabilizer of the plant's controller (floating-base robots with two or more feet on
/// compliant floors; nothing happens otherwise). It only moves the PD references q_des, once per
/// control period, from what a real controller reads: the foot force/torque sensors (without
/// their noise, so the run does not depend on the noise draws), the joint encoders and the IMU
/// (the true state here). The motor torques carry its effect, so an observer that models the
/// PD-controlled robot needs no knowledge of it.
///
/// The scheme is ZMP/DCM feedback for position-controlled humanoids (Kajita et al., "Biped walking
/// stabilization based on linear inverted pendulum tracking", IROS 2010; Englsberger et al.'s
/// divergent component of motion) with a CoM admittance, reduced to standing:
///  0. standing posture: before the simulation starts, leg inverse kinematics moves the root
///     (the feet where they stand) until the posture's CoM is over p_ref, the centre of the
///     feet's support polygon (the configured posture's arms, torso and head are kept);
///  1. measured ZMP p from the foot wrenches (total centre of pressure on the floor z = 0);
///  2. external-moment estimate as a ZMP offset from the linear inverted pendulum (LIPM)
///     p = c - c_ddot / omega^2 + d, omega^2 = g / z_c: d_hat = LPF(p - c + c_ddot / omega^2)
///     (c, c_ddot the CoM and its acceleration; first-order LPF, time constant disturbance_time);
///  3. an internal LIPM (c_m, v_m) whose DCM xi = c_m + v_m / omega is driven to its equilibrium
///     with the push, xi_eq = p_ref - d_hat (the robot leans into a sustained push until its ZMP
///     is back at p_ref), by the ZMP p_des = xi + d_hat + dcm_gain (xi - xi_eq), moved toward
///     p_ref until it is inside the support polygon shrunk by `margin` from an edge that spans two
///     feet (toe and heel lines) and by `single_foot_margin` from an edge along one foot (its
///     outer side: a ZMP there unloads the other foot, which then slides);
///     c_m_ddot = omega^2 (c_m - p_des + d_hat); the model stays capturable: xi + d_hat is held
///     inside the feet's hull (beyond it no ZMP holds the push: the real robot falls while the
///     model leans at that limit, bounded, instead of diverging);
///  4. CoM servo (the admittance that moves the CoM against the push): the root shift s is
///     corrected each period by the error between c_m + lag v_m and the CoM of the reference
///     posture (forward kinematics with the feet fixed), so the posture's CoM follows the model
///     whatever the legs' mass share; lag = kd / kp of the legs' PD plus one period leads the
///     servo's ramp-following delay; |s| <= max_shift (plus, with com_time > 0, an integral of
///     the measured CoM's error);
///  5. leg inverse kinematics (one damped Gauss-Newton step per period on each leg's joints, the
///     leg's 6xN Jacobian in the root frame, damping 1 cm, at most 0.05 rad per step): every
///     foot keeps its orientation relative to the root and its distance from the hip while the
///     root moves by s, so the soles stay flat, the torso upright, and a straight leg pivots
///     about its ankle without bending the knee (no singular step).
/// Every reference is finite and within its joint's limits (a non-finite step or state is
/// dropped). The new references are ramped over the next control period (first-order hold), so the
/// PD torque stays continuous and the implicit integrator is not restarted. It starts when the
/// settling releases the base.
///
/// Auto gains (0 = auto) from the loaded robot: z_c the CoM height at the posture, omega =
/// sqrt(g / z_c) (3.6 rad/s for the project's robot, 3.3 for JVRC-1); disturbance_time two
/// control periods (the F/T wrench is read without noise; a sustained push ramped over 0.5 s
/// needs a ZMP excursion of at least d' / omega, d' = f h / (m g T_ramp), and every period of
/// estimation lag adds d' T to it); dcm_gain 0.75 / (omega lag), the DCM loop's bandwidth at
/// three quarters of the legs' servo bandwidth, and at most omega_r / (2 omega), half the soles'
/// slowest rocking mode omega_r (the rigid robot tipping about the support centre against the
/// soles' normal stiffness, less gravity), within [1, 8]: with rubber soles 2.5 on the project's
/// robot, 2.25-2.5 on JVRC-1 (omega_r 94 and 58 rad/s do not bind; a higher gain brings the
/// model's ZMP to its bound sooner in a ramp, closer to the time-optimal bang-bang law, but
/// through the servo lag it oscillates, and it costs the implicit integrator more work; at
/// 0.6 / (omega lag) the elbow pair toppled both robots in the paper posture, at 0.68 both held);
/// with the default 1 mm
/// sink omega_r is 9.8 and 8.7 rad/s and the gain 1.37 and 1.30 (a DCM loop near the rocking mode
/// drives it: at 3.3 the soak's robot rocked heel to toe between pushes until one toppled it);
/// margin a fifth of the narrowest foot dimension (2 cm on the project's robot, 1.7 cm on JVRC-1:
/// the real ZMP runs up to 1.5 cm ahead of the model's through the servo lag, and a foot rolls once
/// its CoP is within about 8 mm of the edge); single_foot_margin two fifths of it (4 cm, 3.4 cm:
/// the far foot keeps about a quarter of the weight); max_shift 0.2 z_c; lag from the PD gains,
/// which come from the mass (PlantGains). The mass cancels out of the LIPM.
///
/// Limits (docs/plant.md): the push table of issue 8 (40 N at shoulder height, 2 x 30 N on the
/// elbows, 8 directions, both robots and postures) is what it was designed against.
struct PlantStabilizer {
  bool enabled = true;
  double disturbance_time = 0.0;    ///< s, LPF of the external-moment estimate (0 = auto)
  double com_time = 0.0;            ///< s, integral time on the measured CoM (0 = none)
  double dcm_gain = 0.0;            ///< k of the DCM feedback (0 = auto, see above)
  double margin = 0.0;              ///< m kept free from an edge spanning two feet (0 = auto)
  double single_foot_margin = 0.0;  ///< m kept free from an edge along one foot (0 = auto)
  double max_shift = 0.0;           ///< m, largest root shift (0 = auto: 0.2 of the CoM height)
};

/// What the stabilizer computed in the last control period (W, x-y; PlantStabilizer's symbols),
/// for logs and tests: what a real controller would publish.
struct PlantStabilizerReading {
  bool running = false;
  double dcm_gain = 0, margin = 0, single_foot_margin = 0;
  double rocking_frequency = 0;  ///< rad/s, the soles' slowest rocking mode (caps the auto gain)
  Eigen::Vector2d p_ref = Eigen::Vector2d::Zero();        ///< the support centre
  Eigen::Vector2d zmp = Eigen::Vector2d::Zero();          ///< measured, from the foot wrenches
  Eigen::Vector2d d_hat = Eigen::Vector2d::Zero();        ///< the push as a ZMP offset
  Eigen::Vector2d com_model = Eigen::Vector2d::Zero();    ///< the internal LIPM's CoM
  Eigen::Vector2d dcm_model = Eigen::Vector2d::Zero();    ///< and its DCM
  Eigen::Vector2d zmp_desired = Eigen::Vector2d::Zero();  ///< after the support clamp
  Eigen::Vector2d shift = Eigen::Vector2d::Zero();        ///< the root shift
};

/// The implicit integrator's restarts (order 1, a new Jacobian: the plant's, about 14 evaluations'
/// worth, or with PlantConfig::Jacobian::kFiniteDifference about 90 evaluations of the dynamics)
/// since the settling ended, by cause, and the stick/slip
/// transitions left to its error control (a force jump below the tolerance; PlantContact, the
/// joints' JointFriction).
struct PlantRestarts {
  long run = 0;             ///< the run's start (construction, Plant::restart)
  long foot = 0;            ///< a foot point's stick/slip with a tangential jump above tolerance
  long joint = 0;           ///< a joint's stick/slip with a torque jump above tolerance
  long failed_step = 0;     ///< a failed step retried
  long foot_absorbed = 0;   ///< foot transitions below the tolerance (no restart)
  long joint_absorbed = 0;  ///< joint transitions below the tolerance (no restart)
};

/// The integrator's work since the run started (the end of the settling or the last
/// Plant::restart; CPodes' statistics): what the plant's speed is made of. The dynamics cost about
/// the same per evaluation; a restart adds a Jacobian (the plant's, or a finite-difference one of
/// one evaluation per state variable), and the implicit integrator refreshes it every 50 steps and
/// after a Newton failure.
struct PlantIntegratorStats {
  long steps = 0;                 ///< steps taken
  long attempts = 0;              ///< steps attempted (taken plus failed)
  long error_failures = 0;        ///< steps failing the error test
  long convergence_failures = 0;  ///< steps whose Newton iteration failed to converge
  long realizations = 0;          ///< evaluations of the dynamics (Newton, Jacobians, projections)
  long iterations = 0;            ///< Newton iterations
  /// The plant's own Jacobians of the dynamics (PlantConfig::Jacobian::kPlant; CPodes'
  /// finite-difference ones are counted in `realizations`, one per state variable each).
  long jacobians = 0;
  /// LU factorizations of the Newton matrix I - gamma J (the plant's CPodes driver only; Simbody's
  /// integrators report 0): one whenever the step size or order changes gamma by more than 30 %,
  /// every 20 steps, and with each new Jacobian.
  long setups = 0;

  /// Field by field: the work of several runs (`+=`), of a stretch of one (`-=` its start).
  PlantIntegratorStats& operator+=(const PlantIntegratorStats& o) {
    steps += o.steps;
    attempts += o.attempts;
    error_failures += o.error_failures;
    convergence_failures += o.convergence_failures;
    realizations += o.realizations;
    iterations += o.iterations;
    jacobians += o.jacobians;
    setups += o.setups;
    return *this;
  }
  PlantIntegratorStats& operator-=(const PlantIntegratorStats& o) {
    steps -= o.steps;
    attempts -= o.attempts;
    error_failures -= o.error_failures;
    convergence_failures -= o.convergence_failures;
    realizations -= o.realizations;
    iterations -= o.iterations;
    jacobians -= o.jacobians;
    setups -= o.setups;
    return *this;
  }
};

struct PlantConfig {
  double rate = 200.0;  ///< control and sensor rate, Hz
  std::uint64_t seed = 1;
  enum class Feet { kCompliant, kWelded };
  /// kWelded welds each foot body to the floor at its initial pose (soles at z = 0).
  Feet feet = Feet::kCompliant;
  std::map<std::string, double> posture;  ///< joint name -> rad (m); joints not named: 0
  /// s of settling before t = 0 (not reported): the PD holds the posture while the base is damped
  /// toward rest (time constant 0.05 s) for the first half, then released. The joints' friction
  /// and the stabilizer act from the release on, each friction anchored where its joint came to
  /// rest (sticking, unloaded).
  double settle_time = 2.0;
  std::map<std::string, JointFriction> joint_friction;  ///< by joint name
  std::vector<ExternalForce> contacts;
  NoiseConfig noise;
  /// Empty = default: r_foot_ft_sensor and l_foot_ft_sensor when the model has both; otherwise
  /// one per foot body, the foot bodies being those whose mesh comes within
  /// PlantContact::mesh_tolerance of the lowest point of the robot in the posture, and the frame
  /// the first frame on that body whose name contains "ft", "fsensor" or "force" (the body's own
  /// frame when none), the sensor named after the frame.
  std::vector<ForceSensorSpec> force_sensors;
  /// Empty = default: "imu_link" if present, else the first frame on the root body whose name
  /// contains "imu" or "gyro", else the root link.
  std::string imu_frame;
  PlantContact contact;
  PlantGains gains;
  PlantStabilizer stabilizer;
  /// Simbody integrator. kCPodes (implicit BDF with Newton iterations) takes steps of up to a
  /// control period through the stiff PD and contact; the explicit, error-controlled ones are
  /// slower (their step is bounded by the stiffest joint) and get PD damping computed on the
  /// effective joint inertia only. All use `accuracy` and never step past a control period.
  enum class Integrator { kCPodes, kRungeKuttaMerson, kRungeKutta3, kSemiExplicitEuler2 };
  Integrator integrator = Integrator::kCPodes;
  /// The Newton matrix's Jacobian for kCPodes. kFiniteDifference: Simbody's CPodesIntegrator,
  /// one evaluation of the dynamics per state variable (87 on the project's robot). kPlant: the
  /// plant drives CPodes itself and builds the Jacobian from what it knows is stiff (the PD
  /// gains, the joints' friction, the sole points' contact springs and dampers, through the
  /// point Jacobians and the constrained M^-1; gravity, Coriolis and the contact geometry's own
  /// change neglected): the Newton iterations converge to the same tolerance, so the trajectory
  /// differs from kFiniteDifference's only within the integrator's accuracy (docs/plant.md).
  enum class Jacobian { kFiniteDifference, kPlant };
  Jacobian jacobian = Jacobian::kPlant;
  double accuracy = 1e-3;  ///< the integrator's relative error tolerance
  /// The integrator's largest internal step, s (at most a control period); 0 = auto: with
  /// Jacobian::kPlant a whole period while one step spans it and half a period while the error
  /// control takes shorter ones (tried whole again after 20 periods of two steps at the cap), a
  /// whole period otherwise. At half a period the steps tile the period instead of the last one
  /// being cut short by the stop at the control instant, so the Newton matrix keeps its step size
  /// and is refactorized about half as often (docs/plant.md, "Steps that tile the period").
  double max_step = 0.0;
  /// Period-mean sensors: the force/torque sensors, the motor torque readings and the
  /// accelerometer report their mean over the control period that ends at the sample, as an
  /// oversampling sensor with a boxcar decimation filter or a delta-velocity IMU delivers; noise
  /// and offsets are added to the mean as before. Encoders, joint rates, gyro and orientation stay
  /// instantaneous (an observer differences them). The mean is the trapezoid rule over the
  /// integrator's own internal steps (short where the state and so the contact forces change
  /// fast): no extra integrator steps, the trajectory is the same bits as without it, and the cost
  /// is one realization per period (the scenarios' default, `sensors.period_means`). false =
  /// every reading at the sample instant (the paper files). On the rubber soles, whose points lift
  /// and slip inside a period under a push, the instantaneous readings alias those events into the
  /// residual; with noise the period means keep the multi-contact estimator's figures
  /// (docs/scenario.md), and without noise the momentum residual with its model at the midpoint
  /// (ObserverConfig::model_at_midpoint) removes the events entirely (docs/plant.md, "Sensor
  /// timing").
  bool period_mean_sensors = false;
  double gravity = 9.81;
};

/// The force sensors a Plant uses when PlantConfig::force_sensors is empty (see there), for the
/// robot in `posture` (joint name -> position; joints not listed at 0): r_foot_ft_sensor and
/// l_foot_ft_sensor when the model has both, else one per foot body (within mesh_tolerance of the
/// lowest point). Empty for a fixed-base robot or when no foot is found. The scenario parser uses
/// it too, so a scenario runs with the sensors the plant would pick.
/// @throws std::invalid_argument (RobotModel::jointIndex) for a posture joint the robot lacks.
std::vector<ForceSensorSpec> defaultForceSensors(
    const RobotModel& robot, const std::map<std::string, double>& posture,
    double mesh_tolerance = PlantContact{}.mesh_tolerance);

/// The simulated robot. Owns a Simbody system built from the exact RobotModel.
class Plant {
 public:
  /// Builds the plant, places the robot (see the file comment) and settles it for
  /// config.settle_time. Cost: the settling simulation (about settle_time / 15 of wall time for
  /// the project's 37-DoF humanoid with the default integrator).
  /// @throws std::invalid_argument naming the value for: an unknown joint, link or frame name, a
  ///   bad rate, friction (static < coulomb, negative), an external force profile (end <= start,
  ///   negative start or ramp, turns without a finite end), a negative noise figure, a floating
  ///   base robot without force sensors.
  Plant(const RobotModel& robot, const PlantConfig& config);
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;

  const SensorLayout& layout() const;
  const RobotModel& robot() const;
  const PlantConfig& config() const;
  /// Time of the next sample (0 right after construction).
  double time() const;
  double period() const { return 1.0 / config().rate; }

  /// Writes the sample at time() (sensors after noise; ground truth), then advances the simulation
  /// one control period. Either pointer may be null. Cost: one control period of simulation
  /// (about 0.3 ms for the project's humanoid, 17x faster than real time on the development
  /// machine); resizes *sensors only when its sizes do not match the layout.
  void step(SensorFrame* sensors, TruthFrame* truth);

  /// Starts the run over at t = 0 from the state settling reached at construction, with another
  /// noise seed and other external forces: the samples are the same bits as those of a Plant
  /// constructed with config.seed = seed and config.contacts = contacts (the settling depends on
  /// neither, so it is not repeated). Cost: the per-run noise draws, no simulation.
  /// @throws std::invalid_argument as the constructor for a bad force (the plant is unchanged).
  void restart(std::uint64_t seed, const std::vector<ExternalForce>& contacts);

  /// Advances until time() >= t_end, appending samples. Cost: (t_end - time()) of simulation.
  void run(double t_end, std::vector<SensorFrame>* sensors, std::vector<TruthFrame>* truth);

  /// The true state now (at time()).
  RobotState trueState() const;
  /// The PD gains by independent coordinate.
  const std::vector<PlantGains::Gain>& gains() const;
  /// Desired posture by independent coordinate.
  const Eigen::VectorXd& postureQ() const;
  /// The PD references the joints reach at the end of the current control period (by independent
  /// coordinate): the posture, moved by the stabilizer. Always finite and within the joints'
  /// limits. Cost: one vector of dof().
  Eigen::VectorXd references() const;
  /// Integrator restarts by cause since the settling ended.
  const PlantRestarts& restarts() const;
  /// The integrator's work since the run started (steps, Newton iterations, evaluations).
  PlantIntegratorStats integratorStats() const;
  /// The integrator's work in the settling at construction (Plant::restart does not repeat it, so
  /// it stays): with integratorStats(), what a trial that settles a plant of its own costs.
  const PlantIntegratorStats& settlingStats() const;
  /// Diagnostics: the Jacobian of the dynamics d(ydot)/dy at the current state, y = Simbody's
  /// (q with the base's quaternion first, then u): the plant's own (PlantConfig::Jacobian::kPlant)
  /// or, with `finite_difference`, central differences of the full dynamics.
  Eigen::MatrixXd dynamicsJacobian(bool finite_difference) const;
  /// The stabilizer's last computation (running false when it is off or not yet started).
  PlantStabilizerReading stabilizer() const;
  /// Indices of the foot bodies, one per force sensor (same order).
  const std::vector<int>& footBodies() const;
  /// Contact points of foot k in its body frame.
  const std::vector<Eigen::Vector3d>& footPoints(int k) const;

  struct Impl;  ///< opaque (Simbody lives in plant.cpp)

 private:
  std::unique_ptr<Impl> impl_;
};

namespace detail {

/// Whether CPodes' vector arithmetic on Simbody's vectors (N_VLinearSum, N_VScale, N_VAbs) runs as
/// proprio's raw loops in this process (core/src/ cpodes_vector_ops.cpp: libproprio_core's
/// definitions come before libSimTKmath's in the link order, and the loops are on). The results are
/// the same bits either way; off, the plant is slower (N_VLinearSum alone was 14% of a dynamic
/// sweep's instructions).
bool fastCPodesVectorOps();
/// Switches the loops off or back on for the whole process (for tests comparing trajectories);
/// PROPRIO_CPODES_FAST_VECTOR_OPS=0 in the environment starts the process with them off.
void setFastCPodesVectorOps(bool on);

/// checkCPodesVectorOps's findings.
struct CPodesVectorOpsCheck {
  bool cpodes_vectors = false;  ///< CPodes handed its Jacobian callback its vectors
  int compared = 0;             ///< operations on CPodes' vectors compared
  int fast = 0;                 ///< of which the fast loops took
  int identical = 0;            ///< of which the next definition, the table and the loop agreed
  int forward_cases = 0;        ///< vectors the loops must refuse
  int forwarded = 0;            ///< of which the loops refused
  /// Of those, the ones whose forwarded result can be compared with the library's (strided and
  /// partly overlapping; Simbody asserts on a mis-sized vector and cannot take a foreign one).
  int forward_compared = 0;
  int forward_identical = 0;  ///< of which the forwarded result was the library's
};
/// Runs CPodes on a small linear system and compares, on the vectors it hands its Jacobian
/// callback, every fast loop's result with Simbody's own (the next definition of the entry point
/// and the ops table's function) to the bit; then checks that the loops refuse strided,
/// mis-sized, partly overlapping and foreign vectors.
CPodesVectorOpsCheck checkCPodesVectorOps();

}  // namespace detail

}  // namespace proprio
