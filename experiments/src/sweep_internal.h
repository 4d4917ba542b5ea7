#pragma once
// Internal to the sweep: the rows of results.csv and timing.csv as the summary, the figures and
// the merge read them, and the writer of a sweep's output folder (shared by `proprio sweep` and
// `proprio sweep-merge`, so both write the same bytes from the same rows).

#include <Eigen/Core>
#include <iosfwd>
#include <limits>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "proprio/core/observer.h"
#include "proprio/core/robot_model.h"
#include "proprio/experiments/sweep.h"

namespace proprio::detail {

/// The columns of results.csv (docs/sweep.md).
extern const char* const kSweepResultsHeader;
extern const char* const kSweepTimingHeader;

/// One row of results.csv: one true contact of one trial as one estimator saw it.
struct SweepRow {
  int trial = 0;
  std::string robot, mode;
  int count = 0;    ///< contacts in the trial
  int contact = 0;  ///< index of the contact in the trial
  std::string posture, link;
  Eigen::Vector3d p_L = Eigen::Vector3d::Zero();  ///< true point in the link frame, m
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();  ///< true force, N
  std::string estimator, est_link;
  double force_error = 0.0;  ///< N; NaN when no estimate was matched
  double point_error = 0.0;  ///< m; NaN unless the point was found on the true link
  bool isolated = false, found = false, identifiable = false;
  std::string cause;  ///< ok, not_detected, wrong_link, line_missed, not_identifiable, stance_lost,
                      ///< error, invalid_trial
  int iterations = 0;
  /// Dynamic mode, per trial: what the plant really did over the hold (from the run's start):
  /// the largest base tilt (degrees) and the largest lift and slip of a sole point (mm); NaN in
  /// static mode and for an invalid trial.
  double plant_tilt_deg = std::numeric_limits<double>::quiet_NaN();
  double plant_lift_mm = std::numeric_limits<double>::quiet_NaN();
  double plant_slip_mm = std::numeric_limits<double>::quiet_NaN();
  std::string note;  ///< the error message (no commas or newlines)

  std::string csvLine() const;
};

/// One row of timing.csv: the update time of one estimator on one trial.
struct SweepTiming {
  int trial = 0;
  std::string estimator;
  double seconds = 0.0;
  std::string csvLine() const;
};

/// What sweep.json records about a (partial, sharded) run.
struct SweepMeta {
  std::string file, hash, robot_name, urdf, mode, description;
  std::vector<std::pair<std::string, std::string>> packages;
  std::vector<std::string> estimators;
  int trials = 0;
  Shard shard;
  int first = 0, last = 0;                ///< the shard's trials [first, last)
  std::vector<std::pair<int, int>> done;  ///< ranges [a, b) of finished trials
  bool complete = false;
  double force_min = 0.0, force_max = 0.0;
  double wall_seconds = 0.0, cpu_seconds = 0.0;
  int jobs = 1;
};

/// FNV-1a 64 of the text, in hex.
std::string hashText(const std::string& text);

/// Writes results.csv, timing.csv, summary.md, summary.json, sweep.json and (plots) the figures;
/// returns summary.md's text. Rows must be sorted by trial.
std::string writeSweepOutputs(const std::string& dir, const SweepMeta& meta,
                              const std::vector<SweepRow>& rows,
                              const std::vector<SweepTiming>& timing, const RobotModel& robot,
                              bool plots);

/// Reads a folder written by writeSweepOutputs. @throws SweepError naming the file.
void readSweepOutputs(const std::string& dir, SweepMeta* meta, std::vector<SweepRow>* rows,
                      std::vector<SweepTiming>* timing);

/// The `multi` estimator (sweep_multi.cpp). @throws std::invalid_argument for a bad option or an
/// unknown solver (naming it).
std::unique_ptr<SweepEstimator> makeMultiSweepEstimator(const SweepEstimatorSpec& spec,
                                                        const SweepEstimatorContext& context);

/// Isolation rate per true link (body name) of one estimator.
std::map<std::string, double> isolationRates(const std::vector<SweepRow>& rows,
                                             const std::string& estimator);

/// The figures (SVG text).
std::string pointErrorCdfSvg(const std::vector<SweepRow>& rows,
                             const std::vector<std::string>& estimators);
std::string successByCountSvg(const std::vector<SweepRow>& rows,
                              const std::vector<std::string>& estimators);
std::string successByForceSvg(const std::vector<SweepRow>& rows,
                              const std::vector<std::string>& estimators, double f_min,
                              double f_max);
std::string isolabilitySvg(const RobotModel& robot, const std::vector<SweepRow>& rows,
                           const std::string& estimator);

}  // namespace proprio::detail
