#pragma once
/// @file
/// The standing-push table of issue 8: a robot in a posture is pushed horizontally from 8
/// directions (at shoulder height on the torso, or on both elbows at once), with the plant's
/// stabilizer on or off; per case the largest base tilt and the largest motion of a sole contact
/// point (lifting or slipping) over the run, measured on the plant's true state.

#include <map>
#include <string>
#include <vector>

#include "proprio/core/plant.h"
#include "proprio/core/robot_model.h"
#include "proprio/experiments/postures.h"

namespace proprio {

enum class PushSite {
  kShoulder,  ///< one force on the torso at the height of the shoulder joints, midway between them
  kElbows,    ///< one force on each elbow link (at the elbow joint's origin), the same vector
};
const char* toString(PushSite site);

struct PushCase {
  PushSite site = PushSite::kShoulder;
  double direction_deg = 0.0;  ///< direction of the force in the floor plane: 0 = +x (forward)
  double force_N = 40.0;       ///< per force
  double ramp_s = 0.5;
  double hold_s = 10.0;
  double start_s = 0.2;
  bool stabilizer = true;
  std::map<std::string, double> posture;
  /// Everything else (posture, contacts and the stabilizer switch are set). Rubber soles
  /// (PlantContact::kRubberModulus, 4 MPa, docs/plant.md): with the default 1 mm sink a foot rolls
  /// onto its edge as soon as its CoP leaves the middle third of the sole.
  PlantConfig base = [] {
    PlantConfig b;
    b.contact.sole_modulus = PlantContact::kRubberModulus;
    return b;
  }();
};

struct PushResult {
  double max_tilt_rad = 0.0;       ///< largest rotation of the root body from its pose at t = 0
  double max_sole_motion_m = 0.0;  ///< largest 3D displacement of a sole contact point from t = 0
  double max_sole_lift_m = 0.0;    ///< largest rise of a sole contact point
  double max_sole_slip_m = 0.0;    ///< largest horizontal displacement of a sole contact point
  bool fell = false;               ///< the tilt exceeded 0.5 rad
  double wall_s = 0.0;
  /// Holds by the criterion: no sole point moved more than 2 mm.
  bool held(double tolerance_m = 2e-3) const { return max_sole_motion_m <= tolerance_m; }
};

/// What a plant's robot really did since a reference instant, from its true state: the largest
/// rotation of the root body and the largest motion of a sole contact point (Plant::footPoints),
/// lifting or slipping. The push table and the sweep's dynamic trials measure with it.
class PlantMotion {
 public:
  /// The reference: the plant's state now; the maxima start at 0.
  void start(const Plant& plant);
  /// Takes the plant's state now into the maxima.
  void sample(const Plant& plant);

  double max_tilt_rad = 0.0;       ///< largest rotation of the root body from the reference
  double max_sole_motion_m = 0.0;  ///< largest 3D displacement of a sole contact point
  double max_sole_lift_m = 0.0;    ///< largest rise of a sole contact point
  double max_sole_slip_m = 0.0;    ///< largest horizontal displacement of a sole contact point

 private:
  void soles(const Plant& plant, const RobotState& x, std::vector<Eigen::Vector3d>* p_W) const;
  Eigen::Matrix3d R0_ = Eigen::Matrix3d::Identity();
  std::vector<Eigen::Vector3d> p0_, p_;
};

/// The force(s) of a case on `robot` (link names and points found from the joint names: the
/// shoulder joints are the first joints named "*shoulder*" of each arm, the elbow joints the first
/// "*elbow*"). @throws std::invalid_argument when the robot has no such joints.
std::vector<ExternalForce> pushForces(const RobotModel& robot, const PushCase& c);

/// Runs one case (settling, then start_s + ramp_s + hold_s of simulation).
PushResult runPush(const RobotModel& robot, const PushCase& c);

}  // namespace proprio
