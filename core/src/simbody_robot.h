#pragma once
// Internal: the Simbody system built from a RobotModel, shared by the observer's model
// (multibody.cpp) and the simulation plant. Never include from a public header.
#ifdef NDEBUG
#error "Simbody headers must not be compiled with NDEBUG (Debian's Simbody State layout differs)"
#endif

#include <Simbody.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "proprio/core/multibody.h"
#include "proprio/core/robot_model.h"

namespace proprio::detail {

inline SimTK::Vec3 toSim(const Eigen::Vector3d& v) { return SimTK::Vec3(v.x(), v.y(), v.z()); }
inline Eigen::Vector3d toEigen(const SimTK::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }
SimTK::Rotation toSim(const Eigen::Matrix3d& R);
Eigen::Matrix3d toEigen(const SimTK::Rotation& R);
SimTK::Transform toSim(const Eigen::Isometry3d& X);
Eigen::Isometry3d toEigen(const SimTK::Transform& X);

struct BuildOptions {
  /// Give massless moving bodies a tiny mass (forward dynamics needs a non-singular M).
  bool regularize_massless = false;
  /// Mass multiplier and COM offsets per body (model error); empty = exact.
  std::vector<double> mass_scale;
  std::vector<Eigen::Vector3d> com_offset_B;
};

/// The Simbody image of a RobotModel. Non-copyable (subsystems refer to the system).
struct SimbodyRobot {
  SimTK::MultibodySystem system;
  SimTK::SimbodyMatterSubsystem matter;
  SimTK::GeneralForceSubsystem forces;
  std::vector<SimTK::MobilizedBody> bodies;  ///< by RobotModel body index
  // Filled by indexState() after realizeTopology/Model:
  std::vector<int> joint_q, joint_u;  ///< Simbody q and u index of joint k's mobility
  int base_q = -1, base_u = -1;       ///< first q/u of the free mobilizer (floating base)
  int nu = 0;                         ///< Simbody mobilities (6 + all joints incl. mimic)

  SimbodyRobot() : matter(system), forces(system) {}
  SimbodyRobot(const SimbodyRobot&) = delete;
  SimbodyRobot& operator=(const SimbodyRobot&) = delete;
};

/// Adds bodies, mobilizers and mimic couplers. Add forces, then call system.realizeTopology()
/// and indexState().
void buildSimbodyRobot(const RobotModel& robot, const BuildOptions& options, SimbodyRobot* out);

/// Reads q/u indices from a state realized to Model stage.
void indexState(const RobotModel& robot, const SimTK::State& state, SimbodyRobot* sb);

/// Writes positions and velocities (mimic joints follow their masters). Does not realize.
void writeState(const RobotModel& robot, const SimbodyRobot& sb, const RobotState& x,
                SimTK::State* state);

/// Reads the project's state back (independent coordinates) from a Simbody state.
void readState(const RobotModel& robot, const SimbodyRobot& sb, const SimTK::State& state,
               RobotState* x);

}  // namespace proprio::detail
