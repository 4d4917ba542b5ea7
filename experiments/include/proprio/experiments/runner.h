#pragma once
/// @file
/// `proprio run` and `proprio replay`: simulate a scenario (or read a recorded sensor log), run the
/// observer variants on the sensor stream and write the outputs of docs/scenario.md into a folder:
/// estimates.csv (and estimates_<variant>.csv), truth.csv, sensors.csv, metrics.json, force.svg
/// and robot.svg (and per-variant figures); with the multi-contact estimator estimates_multi.csv,
/// force_multi.svg and robot_multi.svg; view.html (the run in 3-D, experiments/view.h).

#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "proprio/core/observer.h"
#include "proprio/experiments/metrics.h"
#include "proprio/experiments/scenario.h"

namespace proprio {

/// What a run writes and prints besides its files.
struct RunOptions {
  std::string out_dir;                     ///< created when missing
  bool progress = true;                    ///< a progress line on stderr, rewritten in place
  bool summary = true;                     ///< the summary table on `summary_stream` at the end
  bool plots = true;                       ///< force*.svg and robot*.svg
  bool view = true;                        ///< view.html (experiments/view.h)
  std::ostream* summary_stream = nullptr;  ///< nullptr: std::cout
  /// The first stream event (StreamEvents) is an error naming the sensor log's line and column
  /// (`--strict`).
  bool strict = false;
};

/// Faults of the sensor stream seen by the observers (Estimate::faults), counted per sample and
/// kind, and a log's cut last line (SensorLog::truncated_line).
struct StreamEvents {
  int invalid_value = 0;  ///< samples with a NaN or infinite channel (or a bad quaternion)
  int repeated_time = 0;  ///< samples dropped for a repeated time stamp
  int backward_time = 0;  ///< samples with a time stamp before the previous one
  int gap = 0;            ///< samples after missing ones
  int saturated = 0;      ///< samples with a channel at its range
  int restarts = 0;       ///< filter restarts (long gaps, clock jumps)
  int truncated_lines = 0;
  /// The first event, "<sensor log>:<line>: column '<name>': <what>" ("" when none).
  std::string first;
  int total() const {
    return invalid_value + repeated_time + backward_time + gap + saturated + truncated_lines;
  }
};

/// One observer variant's outcome.
struct VariantResult {
  std::string name;            ///< "" without observer_variants
  std::string estimates_file;  ///< file name in the output folder
  ObserverConfig config;
  double threshold = 0.0;  ///< N
  Metrics metrics;
};

/// The multi-contact estimator's outcome (it runs on the first variant's observer).
struct MultiResult {
  std::string solver;
  std::string estimates_file;  ///< "estimates_multi.csv"
  std::string variant;         ///< the observer variant whose residual it reads ("" without)
  mc::MultiContactConfig config;
  MultiMetrics metrics;
  /// The first variant's single-contact estimates scored the same way (at most one contact per
  /// sample), for the side-by-side table.
  MultiMetrics single_metrics;
};

/// The outcome of a run or replay.
struct RunResult {
  std::string out_dir;
  std::string source;  ///< scenario file or log file
  int samples = 0;
  double rate = 0.0;  ///< Hz
  std::vector<std::string> contact_names;
  std::vector<VariantResult> variants;
  std::string view_file;             ///< view.html's path; empty when not written
  size_t view_bytes = 0;             ///< its size
  double view_seconds = 0.0;         ///< wall time to write it
  bool single = true;                ///< the single observer's outputs were written
  std::optional<MultiResult> multi;  ///< when the multi-contact estimator ran
  StreamEvents events;
};

/// Parses and validates the scenario file, loads its robot, then simulates and estimates. Nothing
/// is written before the scenario, the robot, the plant and every observer are set up.
/// @throws ScenarioError, LoadError or std::invalid_argument (bad input, naming it), or
///   std::runtime_error when an output cannot be written.
RunResult runScenarioFile(const std::string& scenario_path, const RunOptions& options);

/// As runScenarioFile(), for a parsed scenario (validated here against its robot).
RunResult runScenario(Scenario scenario, const RunOptions& options);

/// What `proprio replay` needs.
struct ReplayOptions {
  std::string log;                              ///< sensor log (docs/sensor_log.md)
  std::string urdf;                             ///< the robot
  std::map<std::string, std::string> packages;  ///< package name -> folder
  /// Optional scenario file whose `observer`, `observer_variants`, `estimators` and
  /// `multicontact` sections configure the estimators (its other sections are checked but not
  /// used); empty: the single observer with its defaults.
  std::string scenario;
  /// Sample rate, Hz; 0: from the log's median time step (rounded to a whole Hz when within 1e-6).
  double rate = 0.0;
};

/// Reads the log, loads the robot, runs the observer variants. Writes estimates*.csv,
/// metrics.json (without truth metrics) and the figures; no truth.csv or sensors.csv.
/// @throws SensorLogError, LoadError, ScenarioError or std::invalid_argument on bad input.
RunResult replayLog(const ReplayOptions& replay, const RunOptions& options);

/// The short table printed at the end of a run: one row per variant (detection delay, false alarm
/// and missed rates, isolation accuracy, force and point errors, found rate, update time), then
/// per contact the true link and the link each variant found most often; with the multi-contact
/// estimator, per contact the single observer and the multi-contact estimator side by side (link,
/// force, found and point figures), the count accuracy and the solve times.
std::string summaryTable(const RunResult& result);

}  // namespace proprio
