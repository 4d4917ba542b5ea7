#pragma once
/// @file
/// Evaluation of an observer run against the simulator's ground truth (docs/scenario.md,
/// "metrics.json").
///
/// Per sample the truth is "in contact" when the norm of the total true external force exceeds the
/// observer's detection threshold; a truth window is a maximal run of such samples, attributed to
/// the contact with the largest force in it. A run of detected samples belongs to the window it
/// overlaps (or the nearest window within `association_margin` samples); the window's detection
/// starts at the first and ends at the last sample of its runs.

#include <Eigen/Core>
#include <string>
#include <vector>

#include "proprio/core/estimate.h"
#include "proprio/core/robot_model.h"
#include "proprio/core/sensors.h"
#include "proprio/multicontact/estimator.h"

namespace proprio {

/// Median and a high percentile of a sample set; NaN when the set is empty.
struct Stat {
  int count = 0;
  double median = 0.0;
  double p90 = 0.0;
  double p99 = 0.0;
  double max = 0.0;
};
/// Order statistics of `values` (linear interpolation between order statistics).
Stat computeStat(std::vector<double> values);

/// One truth window and its detection.
struct WindowMetrics {
  int contact = -1;             ///< dominant contact (scenario index)
  int truth_start = 0;          ///< first sample in contact
  int truth_end = 0;            ///< last sample in contact
  double truth_start_t = 0.0;   ///< s
  double truth_end_t = 0.0;     ///< s
  bool detected = false;        ///< a detection run belongs to the window
  int detect_start = -1;        ///< first detected sample of the window's runs
  int detect_end = -1;          ///< last detected sample of the window's runs
  int fragments = 0;            ///< detection runs in the window
  int start_delay_samples = 0;  ///< detect_start - truth_start
  int end_delay_samples = 0;    ///< detect_end - truth_end
  double start_delay_s = 0.0;
  double end_delay_s = 0.0;
};

/// Per scenario contact: samples detected inside its windows.
struct ContactMetrics {
  int contact = -1;
  std::string name;               ///< scenario name
  std::string true_link;          ///< body the force acts on
  int samples = 0;                ///< detected samples inside its windows
  std::string link_found;         ///< body isolated most often ("" when none)
  double link_found_share = 0.0;  ///< share of `samples` isolated to link_found
  double isolation_accuracy = 0.0;
  Stat force_error;  ///< N
  double found_rate = 0.0;
  Stat point_error;  ///< m
};

/// Everything metrics.json reports for one observer variant.
struct Metrics {
  bool has_truth = false;
  int samples = 0;
  int inside_samples = 0;   ///< truth in contact
  int outside_samples = 0;  ///< truth not in contact
  int detected_samples = 0;
  /// Samples with EstimateStatus::kStanceLost (the robot not standing on still soles): never
  /// detected, counted apart.
  int stance_lost_samples = 0;
  double threshold = 0.0;  ///< N
  double period = 0.0;     ///< s
  std::vector<WindowMetrics> windows;
  Stat start_delay_s;               ///< over detected windows
  Stat end_delay_s;                 ///< over detected windows
  double false_alarm_rate = 0.0;    ///< detected outside / outside
  double missed_rate = 0.0;         ///< undetected inside / inside
  double isolation_accuracy = 0.0;  ///< correct link / detected inside
  Stat force_error;                 ///< N, ||f_est - f_true|| over detected inside
  double found_rate = 0.0;          ///< point found / detected inside
  Stat point_error;                 ///< m, in the link frame, when found on the correct link
  Stat update_seconds;              ///< Estimate::update_seconds over all samples
  std::vector<ContactMetrics> contacts;
};

/// Computes the metrics. `truth` may be empty (a replayed log): then only the detection count and
/// the update time are filled. Contact names index the scenario contacts.
/// @pre truth is empty or truth.size() == estimates.size().
/// @param association_margin samples within which a detection run outside every window still
///   belongs to the nearest one.
Metrics computeMetrics(const RobotModel& robot, const std::vector<Estimate>& estimates,
                       const std::vector<TruthFrame>& truth,
                       const std::vector<std::string>& contact_names, double threshold,
                       double period, int association_margin = 50);

/// The estimated contact that stands for a true one at a sample.
struct ContactMatch {
  int index = -1;        ///< into MultiEstimate::contacts, -1 when none is left
  bool on_link = false;  ///< on the true contact's link (a match); else the nearest left over
};

/// Per sample and true contact (scenario index), the estimated contact matched to it. A true
/// contact is *active* when its own force exceeds the threshold; inactive ones get none. Matching
/// is one to one, the strongest true contact first: an estimated contact on the true contact's
/// link (the one with the nearest point in the link frame when several are); a true contact left
/// without one then gets the nearest (in W) estimated contact still free, with on_link false.
/// @pre truth.size() == estimates.size().
std::vector<std::vector<ContactMatch>> matchContacts(
    const std::vector<mc::MultiEstimate>& estimates, const std::vector<TruthFrame>& truth,
    int num_contacts, double threshold);

/// A change of the true contact count (one contact's force crossing the threshold) and the
/// estimated count's change to the same value nearest to it.
struct CountChange {
  int sample = 0;  ///< first sample at the new true count
  double t = 0.0;
  int from = 0, to = 0;
  bool followed = false;  ///< the estimated count changed to `to` within 50 samples
  int delay_samples = 0;  ///< estimated change sample - true change sample
};

/// Per true contact, over the detected samples in which it is active.
struct MultiContactMetrics {
  int contact = -1;
  std::string name;
  std::string true_link;
  int active_samples = 0;      ///< samples in which its force exceeds the threshold
  int samples = 0;             ///< of those, detected
  double link_accuracy = 0.0;  ///< an estimated contact on its link (matched) / samples
  /// N, ||f_est - f_true|| with the estimate matchContacts() gives, ||f_true|| without one (the
  /// contact was missed).
  Stat force_error;
  double found_rate = 0.0;         ///< matched with a point on the mesh / samples
  Stat point_error;                ///< m, in the link frame, matched and found
  double identifiable_rate = 0.0;  ///< matched and identifiable / matched
};

/// Everything metrics.json reports for the multi-contact estimator (or, for the side-by-side
/// table, for the single observer's estimates read as at most one contact per sample).
struct MultiMetrics {
  bool has_truth = false;
  int samples = 0;
  int detected_samples = 0;
  double threshold = 0.0;
  double count_accuracy = 0.0;  ///< samples whose estimated count equals the true one / samples
  std::vector<CountChange> count_changes;
  std::vector<MultiContactMetrics> contacts;
  Stat update_seconds;  ///< MultiEstimate::update_seconds over all samples
  Stat solve_seconds;   ///< MultiEstimate::solve_seconds over samples with a solve
  Stat iterations;      ///< over samples with a solve
  std::vector<std::pair<std::string, int>> statuses;  ///< MultiStatus name -> samples
};

/// A single-contact estimate as a multi-contact one (a contact when detected and isolated).
mc::MultiEstimate asMultiEstimate(const Estimate& single);

/// Computes the multi-contact metrics; `truth` may be empty (replay: counts and times only).
/// @pre truth is empty or truth.size() == estimates.size().
MultiMetrics computeMultiMetrics(const RobotModel& robot,
                                 const std::vector<mc::MultiEstimate>& estimates,
                                 const std::vector<TruthFrame>& truth,
                                 const std::vector<std::string>& contact_names, double threshold);

/// The metrics as a JSON object, pretty-printed (NaN as null; times in s, forces in N, distances
/// in m), as metrics.json holds them per variant.
std::string metricsJsonString(const Metrics& metrics);

}  // namespace proprio
