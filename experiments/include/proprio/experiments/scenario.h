#pragma once
/// @file
/// An experiment as a researcher writes it: a YAML scenario file (robot, simulation, sensors,
/// contacts, observer and its variants). Parsing checks syntax, key names and value types;
/// validation checks the names against the loaded robot. Both refuse bad input with a
/// ScenarioError whose message names the file, the line and the key, so that nothing runs
/// half-way. Every key is documented in docs/scenario.md.

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "proprio/core/observer.h"
#include "proprio/core/plant.h"
#include "proprio/core/robot_model.h"
#include "proprio/multicontact/estimator.h"

namespace proprio {

/// Bad scenario input. The message reads "FILE:LINE: KEY: what is wrong (hint: ...)".
class ScenarioError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A 6-axis force/torque sensor of the robot: its name (log column prefix) and the URDF link
/// (frame) it measures in.
struct ScenarioForceSensor {
  std::string name;
  std::string link;
};

/// `robot:` section.
struct ScenarioRobot {
  std::string urdf;  ///< absolute path (resolved against the scenario file's folder)
  /// package name -> absolute folder (resolved against the scenario file's folder).
  std::map<std::string, std::string> packages;
  std::map<std::string, double> posture;  ///< joint name -> rad; joints not listed are at 0
  /// The foot sensors; empty when the file does not list them (validateScenario() fills
  /// those the plant would detect: defaultForceSensors() in plant.h).
  std::vector<ScenarioForceSensor> force_sensors;
  std::string imu_link;  ///< empty when not given (see resolveSensors())
};

/// `simulation:` section.
struct ScenarioSimulation {
  enum class Feet { kCompliant, kWelded };
  double duration = 0.0;  ///< s
  double rate = 1000.0;   ///< Hz
  std::uint64_t seed = 1;
  Feet feet = Feet::kCompliant;
  /// Joint name -> friction (plant only); the key "*" applies to every joint not listed.
  std::map<std::string, JointFriction> joint_friction;
  double model_error = 0.0;  ///< percent, given to the observer's model only
  /// The plant's standing stabilizer (PlantStabilizer; on by default, see docs/scenario.md).
  bool stabilizer = true;
  /// The compliant feet's soles (PlantContact, docs/plant.md): rubber pads (sole_modulus 4 MPa,
  /// the default: the pushes of docs/plant.md's push table lift no sole edge by 2 mm) or the 1 mm
  /// sink (PlantContact's own default, which the shipped files name to keep their figures).
  enum class Soles { kSink, kRubber };
  Soles soles = Soles::kRubber;
};

/// `sensors:` section.
struct ScenarioSensors {
  enum class Noise { kNone, kRealistic };
  Noise noise = Noise::kNone;
  /// Per-channel standard deviations that override the preset (channel -> value, see
  /// noiseChannels()).
  std::map<std::string, double> noise_overrides;
  /// The F/T sensors, motor torques and accelerometer report their mean over the control period
  /// (PlantConfig::period_mean_sensors); false = the instantaneous readings (the paper files).
  bool period_means = true;
};

/// One external force of `contacts:`.
struct ScenarioContact {
  std::string name;  ///< for reports; defaults to the link name
  std::string link;
  Eigen::Vector3d p_L = Eigen::Vector3d::Zero();  ///< application point in the link frame, m
  Eigen::Vector3d f = Eigen::Vector3d::Zero();    ///< N, in W or in the link frame (in_link_frame)
  bool in_link_frame = false;                     ///< `frame: link`: the force turns with the link
  double start = 0.0;                             ///< s
  double end = 0.0;                               ///< s
  double ramp = 0.0;                              ///< s, rise and fall time
  /// The force turns linearly (in direction and magnitude) from `f` to this over [start, end].
  std::optional<Eigen::Vector3d> turn_to;
};

/// `observer:` keys (and the overrides of an `observer_variants:` entry); unset keys keep the
/// observer's defaults (or the base section's values, for a variant).
struct ScenarioObserver {
  std::optional<double> threshold_abs;    ///< N (`threshold: 6.0`)
  std::optional<double> threshold_ratio;  ///< of m g (`threshold: 1.5%`)
  std::optional<std::string> residual;    ///< acceleration | momentum
  /// The momentum residual's model at the period's midpoint (ObserverConfig::model_at_midpoint);
  /// a scenario's parser sets it to sensors.period_means when `observer:` does not name it
  /// (modelAtMidpoint).
  std::optional<bool> midpoint;
  std::optional<std::string> isolation;   ///< paper | robust
  std::optional<std::string> rows;        ///< chain | all
  std::optional<std::string> surface;     ///< mesh | hull | subtree
  std::optional<std::string> selection;   ///< push | pull | nearest
  std::optional<double> release_ratio;    ///< release below release_ratio * threshold
  std::optional<int> debounce;            ///< samples above threshold before a detection
  std::optional<double> filter_cutoff;    ///< Hz, cut-off of the differentiator (> 0)
  std::optional<double> filter_damping;   ///< damping ratio of the differentiator
  std::optional<bool> delay_matching;     ///< low-pass every signal like the acceleration
  std::optional<double> momentum_gain;    ///< 1/s, gain of the momentum observer
  std::optional<double> tare;             ///< s, standstill calibration window at the start
  std::optional<double> joint_threshold;  ///< N m, isolation threshold of every joint
  /// N m by joint name, override joint_threshold.
  std::optional<std::map<std::string, double>> joint_thresholds;
  /// N m by joint name: identified friction (robust isolation raises thresholds to it).
  std::optional<std::map<std::string, double>> joint_friction;
  std::optional<double> friction_margin;  ///< robust: threshold >= margin * friction
  /// N m/rad by joint name: position-control stiffness (robust thresholds).
  std::optional<std::map<std::string, double>> joint_stiffness;
  std::optional<double> stiffness_deflection;  ///< rad, deflection the stiffness turns into torque

  /// This section with every key set in `over` replaced.
  ScenarioObserver mergedWith(const ScenarioObserver& over) const;
};

/// One entry of `observer_variants:`.
struct ScenarioVariant {
  std::string name;
  ScenarioObserver observer;  ///< `observer:` merged with the entry's overrides
};

/// `estimators:` which estimators run on the sensor stream.
struct ScenarioEstimators {
  bool single = true;  ///< the single-contact observer (every variant)
  bool multi = true;   ///< the multi-contact estimator, on the first variant's observer
};

/// `multicontact:` keys; unset keys keep MultiContactConfig's and SolverOptions' defaults.
struct ScenarioMultiContact {
  /// A registered solver (proprio/solvers/registry.h). Ceres by default: on these problems it
  /// reaches Ipopt's optimum (tests/multicontact) in a fraction of the time.
  std::string solver = "ceres";
  std::optional<int> max_contacts;
  std::optional<bool> friction_cone;
  std::optional<double> mu;
  std::optional<std::string> direction;  ///< push | pull | either
  std::optional<double> regularization;  ///< rho, relative to the row weights
  /// Relative bound on the motor torques' gain error (MultiContactConfig::torque_gain_error);
  /// unset: from sensors.noise (toMultiContactConfig).
  std::optional<double> torque_gain_error;
  std::optional<int> max_iterations;
  std::optional<double> tolerance;
  std::optional<double> time_budget_ms;
  /// Solver name -> its own options (key -> value as written), e.g. {"ipopt": {"linear_solver":
  /// "mumps"}}; only the chosen solver's map reaches it.
  std::map<std::string, std::map<std::string, std::string>> solver_options;
};

/// A whole scenario file.
struct Scenario {
  std::string file;  ///< the path it was read from, as given
  ScenarioRobot robot;
  ScenarioSimulation simulation;
  ScenarioSensors sensors;
  std::vector<ScenarioContact> contacts;
  ScenarioObserver observer;
  /// The observer configurations to run, each on the same sensor stream. Without
  /// `observer_variants:` a single variant with an empty name and `observer`.
  std::vector<ScenarioVariant> variants;
  ScenarioEstimators estimators;
  ScenarioMultiContact multicontact;
  /// Line (1-based) of every key path that was read, e.g. "contacts[1].link" -> 12.
  std::map<std::string, int> lines;

  /// "FILE:LINE: KEY" for a key path (the nearest enclosing key that has a line).
  std::string where(const std::string& key) const;
};

/// The noise channels `sensors.noise` accepts as overrides (the fields of NoiseFigures).
const std::vector<std::string>& noiseChannels();

/// The sensor noise `sensors:` simulates: its preset with every per-channel override (the plant's
/// NoiseConfig; the sweep's too).
NoiseConfig scenarioNoise(const ScenarioSensors& sensors);

/// The default of `multicontact.torque_gain_error` for a scenario or a sweep that sets none: two
/// standard deviations of the torque gain error the sensors simulate (NoiseFigures'
/// torque_gain_error; 0 for exact sensors), so that a run with the realistic preset gets no
/// phantom contacts from the gain error.
/// @throws std::invalid_argument when that bound is not below 1 (a simulated gain error of 50 %
/// or more), naming it and asking for an explicit multicontact.torque_gain_error.
double defaultTorqueGainBound(double simulated_gain_error);

/// The plant's sole modulus for a choice of soles (PlantContact::sole_modulus, docs/plant.md): 0
/// for the 1 mm sink, PlantContact::kRubberModulus for rubber; what `simulation.soles` and a
/// sweep's `dynamic.soles` set, whatever PlantContact's own default.
double soleModulus(ScenarioSimulation::Soles soles);

/// The plant configuration of a validated scenario (`joint_friction: {"*": ...}` expanded over
/// the robot's joints). Model error is not part of it: the caller gives
/// perturbModel(robot, simulation.model_error, simulation.seed) to the observer only.
PlantConfig toPlantConfig(const Scenario& scenario, const RobotModel& robot);

/// The observer configuration of one variant at the given sample rate (Hz).
ObserverConfig toObserverConfig(const ScenarioObserver& observer, double rate);

/// Whether the momentum residual takes its model at the period's midpoint
/// (ObserverConfig::model_at_midpoint, ScenarioObserver::midpoint): an explicit `midpoint` wins,
/// else it follows the sensors, on for period-mean readings (the discrete identity of a period's
/// mean, docs/scenario.md). The one rule of a scenario's `observer:` (its `sensors.period_means`)
/// and of a sweep's estimators (their plant's sensors, sweepObserverConfig).
bool modelAtMidpoint(bool period_mean_sensors, const std::optional<bool>& midpoint);

/// The multi-contact estimator's configuration. Without `multicontact.direction` the first
/// variant's observer `selection` decides (push -> push, pull -> pull (the observer's default),
/// nearest -> either). Without `multicontact.torque_gain_error` the bound is two standard
/// deviations of the gain error `sensors.noise` simulates (0.1 for the realistic preset, 0 for
/// none). @throws ScenarioError when that default is 1 or more and the estimator runs.
mc::MultiContactConfig toMultiContactConfig(const Scenario& scenario);

/// Parses a scenario from YAML text. Relative paths are resolved against `base_dir`; messages
/// name `file`.
/// @throws ScenarioError on malformed YAML, an unknown key, a missing required key, a value of
///   the wrong type or out of range, an unknown solver (with the registered ones), naming the
///   file, line and key.
Scenario parseScenarioString(const std::string& yaml, const std::string& file,
                             const std::string& base_dir);

/// Reads and parses a scenario file (relative paths resolved against its folder).
/// @throws ScenarioError as parseScenarioString(), or when the file cannot be read.
Scenario parseScenarioFile(const std::string& path);

/// How far (m) a contact's point may lie from its link's mesh: the meshes' own faceting error is
/// well under it, and a point farther off would make its point error meaningless.
inline constexpr double kSurfaceTolerance = 0.005;

/// Checks every name of the scenario against the robot: posture and friction joints (moving, not
/// mimic, posture within limits), contact links, force-sensor links, the IMU link; fills the
/// defaults of `robot.force_sensors` and `robot.imu_link` (imu_link, else the root link). Checks
/// that each contact's point is where the world can touch the robot: within kSurfaceTolerance of
/// its link's mesh (the message gives the nearest surface point) and, at the scenario's posture,
/// not inside another link's cover (skipped for a robot without meshes).
/// @throws ScenarioError naming the file, line and key, with the nearest valid name as a hint.
void validateScenario(Scenario* scenario, const RobotModel& robot);

}  // namespace proprio
