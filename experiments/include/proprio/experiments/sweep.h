#pragma once
/// @file
/// `proprio sweep` and `proprio sweep-merge`: benchmark campaigns of thousands of random contacts
/// (links, points by area, forces, postures, noise, model error, friction), every estimator on
/// the same draws, one machine (worker threads) or a Slurm job array (shards) merging to the same
/// result. The sweep file and the outputs are documented in docs/sweep.md.
///
/// Reproducibility: trial k's random draws come from trialSeed(sweep.seed, k) alone, its rows
/// depend on nothing else, so results.csv is the same whatever the shard, the job count or the
/// machine (timings, which are not reproducible, go to timing.csv).

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "proprio/core/robot_model.h"
#include "proprio/core/sensors.h"
#include "proprio/experiments/scenario.h"

namespace proprio {

/// Bad sweep input or command-line arguments (the message names the file, line and key, or the
/// argument). Same format as ScenarioError.
class SweepError : public ScenarioError {
 public:
  using ScenarioError::ScenarioError;
};

/// One estimator of `estimators:`.
struct SweepEstimatorSpec {
  std::string name;  ///< column value and file suffix (letters, digits, '_', '-')
  std::string type;  ///< "single" or "multi" (or a type registered with registerSweepEstimator)
  ScenarioObserver observer;  ///< the observer (the single estimator, or multi's residual)
  std::string solver;         ///< multi: the solver's registered name
  /// multi: the estimator's keys (max_contacts, direction, friction_cone, mu, ...), as text.
  std::map<std::string, std::string> options;
  int line = 0;  ///< line of the entry in the sweep file
};

/// A posture of `postures.named:`.
struct SweepPosture {
  std::string name;
  std::map<std::string, double> joints;  ///< joint name -> rad (unlisted: robot.posture, else 0)
};

/// A whole sweep file.
struct Sweep {
  std::string file;  ///< as given
  std::string text;  ///< the file's content (its hash identifies the sweep for merging)
  Scenario base;     ///< robot, sensors (file, lines and where() for messages)
  std::string description;
  int trials = 0;
  std::uint64_t seed = 1;
  enum class Mode { kStatic, kDynamic } mode = Mode::kStatic;
  /// contact count -> share (normalized to sum 1). Trials are assigned to counts in blocks by
  /// cumulative share (trial k has the count whose block holds k), so the numbers are exact.
  std::map<int, double> counts{{1, 1.0}};
  /// Link names or globs ('*', '?'); empty: every body with a cover (mesh).
  std::vector<std::string> links;
  bool different_links = true;                ///< the contacts of one trial are on different links
  double force_min = 10.0, force_max = 40.0;  ///< N
  enum class Direction { kPush, kPull } direction = Direction::kPush;
  double cone_deg = 30.0;  ///< half-angle of the cone about the inward (push) / outward normal
  std::vector<SweepPosture> postures;  ///< named ones
  double random_share = 0.0;           ///< share of trials with a random posture
  double random_fraction = 0.5;        ///< of each joint's range about the range's middle
  /// Joints (names or globs) a random posture moves; empty: every joint not between the root and
  /// a foot (the robot keeps standing on its legs).
  std::vector<std::string> random_joints;
  double model_error = 0.0;  ///< percent (the observer's model; one draw from `seed`)
  /// Joint friction (plant in dynamic mode; hidden torque in static mode); "*" = every joint.
  std::map<std::string, JointFriction> friction;
  int window = 2;       ///< static: samples of the stationary window each estimator sees
  double rate = 200.0;  ///< Hz (observer; the plant in dynamic mode)
  double settle = 0.5, quiet = 0.3, ramp = 0.2, hold = 0.5;  ///< dynamic phases, s
  /// Dynamic mode: the plant's soles (as the scenario key simulation.soles; rubber with period-mean
  /// sensors, as a scenario's defaults); none: PlantConfig's default (the 1 mm sink, instantaneous
  /// readings).
  std::optional<ScenarioSimulation::Soles> soles;
  std::vector<SweepEstimatorSpec> estimators;
};

/// Parses a sweep from YAML text (relative paths against base_dir; messages name `file`).
/// @throws SweepError (a ScenarioError) naming the file, line and key.
Sweep parseSweepString(const std::string& yaml, const std::string& file,
                       const std::string& base_dir);
/// Reads and parses a sweep file. @throws SweepError as parseSweepString or when unreadable.
Sweep parseSweepFile(const std::string& path);

/// What every plant of a dynamic sweep shares: the rate, the settling and the soles of
/// `dynamic:`, `soles` as a scenario's simulation.soles with its sensors (rubber:
/// PlantContact::kRubberModulus and period-mean sensors; sink: the 1 mm sink, instantaneous
/// readings); without `soles` PlantConfig's own (the 1 mm sink, instantaneous readings). Each
/// trial adds its seed, posture, contacts, joint friction, noise and sensor frames.
PlantConfig sweepPlantConfig(const Sweep& sweep);

/// The seed of trial k: a mix of the sweep's seed and k only (splitmix64).
std::uint64_t trialSeed(std::uint64_t sweep_seed, std::uint64_t trial);

/// One estimated contact, as the sweep scores it.
struct SweepContactGuess {
  int body = -1;
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();
  Eigen::Vector3d p_BC = Eigen::Vector3d::Zero();  ///< in the body frame
  bool point_found = false;
  bool identifiable = true;
};

/// An estimator's answer for one sample.
struct SweepOutput {
  bool detected = false;
  /// The observer says the robot no longer stands on still soles (EstimateStatus::kStanceLost):
  /// a dynamic trial's robot tipping or falling. Its contacts are scored `stance_lost`.
  bool stance_lost = false;
  std::vector<SweepContactGuess> contacts;  ///< capacity reserved by the estimator
  int iterations = 0;                       ///< solver iterations (0 for the single observer)
  double seconds = 0.0;                     ///< time of this update
};

/// What a sweep estimator gets at construction.
struct SweepEstimatorContext {
  const RobotModel* model = nullptr;  ///< the observer's model (with the sweep's model error)
  const SensorLayout* layout = nullptr;
  double rate = 200.0;  ///< Hz
  /// Static mode: the robot is held at its posture, it does not stand on its own, so the
  /// observer's stance check (ObserverConfig::stance_check) is off.
  bool held = false;
  /// Standard deviation of the motor torques' relative gain error the trials' sensors simulate
  /// (dynamic mode: the plant's, from `sensors.noise`, 0.05 for the realistic preset; static
  /// frames carry none: 0). The multi estimator's torque_gain_error defaults to twice it.
  double torque_gain_error = 0.0;
  /// The trials' sensors report their period's mean (PlantConfig::period_mean_sensors: dynamic
  /// mode on rubber soles, sweepPlantConfig; static frames: false). The momentum residual's model
  /// at the midpoint follows it, as in a scenario (modelAtMidpoint, sweepObserverConfig).
  bool period_mean_sensors = false;
};

/// The observer configuration of a sweep estimator (the single observer, or multi's residual):
/// its `observer:` keys, the stance check off when the robot is held (static mode), and without
/// `midpoint` the momentum residual's model at the period's midpoint for period-mean sensors
/// (context.period_mean_sensors, modelAtMidpoint).
ObserverConfig sweepObserverConfig(const SweepEstimatorSpec& spec,
                                   const SweepEstimatorContext& context);

/// The multi estimator's configuration from its `multicontact:` keys (docs/sweep.md): the time
/// budget off unless given, and without `torque_gain_error` twice context.torque_gain_error, as a
/// scenario's default (an explicit value, 0 included, wins).
/// @throws std::invalid_argument naming a bad key or value, or a default of 1 or more.
mc::MultiContactConfig sweepMultiContactConfig(const SweepEstimatorSpec& spec,
                                               const SweepEstimatorContext& context);

/// The plug-in point of the sweep: any estimator that reads SensorFrames and returns contacts.
/// `single` (the core Observer) and `multi` (the multi-contact estimator over a solver) are two;
/// registerSweepEstimator() adds more. One instance per worker thread.
class SweepEstimator {
 public:
  virtual ~SweepEstimator() = default;
  /// Before each trial (filters, detection and tracking state forgotten).
  virtual void reset() = 0;
  /// One sample. May throw: the sweep then marks the trial failed with the message.
  virtual void update(const SensorFrame& frame, SweepOutput* out) = 0;
};

using SweepEstimatorFactory = std::function<std::unique_ptr<SweepEstimator>(
    const SweepEstimatorSpec& spec, const SweepEstimatorContext& context)>;
/// Registers an estimator type. @throws std::invalid_argument when the type is taken or empty.
void registerSweepEstimator(const std::string& type, SweepEstimatorFactory factory);
/// The registered types, sorted ("single" always; "multi" when the multi-contact estimator is
/// built in).
std::vector<std::string> sweepEstimatorTypes();
/// @throws SweepError naming the unknown type (with the registered ones) or a bad option.
std::unique_ptr<SweepEstimator> makeSweepEstimator(const SweepEstimatorSpec& spec,
                                                   const SweepEstimatorContext& context);

/// `--shard K/N`: trials [K T / N, (K + 1) T / N).
struct Shard {
  int index = 0, count = 1;
};
/// Parses "K/N" (0 <= K < N). @throws SweepError naming the text.
Shard parseShard(const std::string& text);

struct SweepOptions {
  std::string out_dir;
  int jobs = 1;
  Shard shard;
  bool progress = true;
  bool plots = true;
  std::ostream* summary_stream = nullptr;  ///< the summary table; nullptr: std::cout
  /// Set to stop early (SIGINT): finished trials are written as a valid, partial result.
  const volatile bool* stop = nullptr;
  /// Stop after this many trials of the shard (tests; 0 = all).
  int max_trials = 0;
};

struct SweepResult {
  int trials_planned = 0;  ///< in the shard
  int trials_done = 0;
  bool complete = false;
  double wall_seconds = 0.0;
  double trials_per_second = 0.0;  ///< per job
  double cpu_seconds = 0.0;        ///< process CPU time of the trial loop
  /// Dynamic mode: simulated seconds (settle to the end of the hold) per CPU second; 0 in static.
  double realtime_factor = 0.0;
  /// Dynamic mode: seconds the plants actually simulated (a job settles one plant per named
  /// posture and restarts it for each trial on it; a random posture settles its own), and those
  /// per CPU second.
  double plant_seconds = 0.0;
  double plant_realtime_factor = 0.0;
  /// Dynamic mode: the workers' CPU seconds inside the plants (construction and settling,
  /// restarts, steps; their threads' CPU clocks), and plant_seconds per those: the plants' own
  /// speed, without the estimators, the scoring and the output.
  double plant_cpu_seconds = 0.0;
  double plant_own_realtime_factor = 0.0;
  /// Per worker thread: the trials it ran and its own CPU time (CLOCK_THREAD_CPUTIME_ID). With
  /// free cores each worker's CPU time is close to the wall time; one far below says it waited.
  std::vector<int> worker_trials;
  std::vector<double> worker_cpu_seconds;
  std::string summary;  ///< summary.md's text
};

/// Runs (the shard of) a sweep file and writes results.csv, timing.csv, summary.md,
/// summary.json, sweep.json and the figures into options.out_dir. Nothing is written before the
/// sweep, the robot and every estimator are set up.
SweepResult runSweepFile(const std::string& path, const SweepOptions& options);
SweepResult runSweep(const Sweep& sweep, const SweepOptions& options);

/// Merges shard folders into `out_dir`: the rows sorted by trial, the summary and figures
/// recomputed. @throws SweepError when the folders come from different sweeps, a trial appears
/// twice, or a folder lacks its files.
SweepResult mergeSweeps(const std::vector<std::string>& dirs, const std::string& out_dir,
                        bool plots = true, std::ostream* summary_stream = nullptr);

}  // namespace proprio
