#pragma once
/// @file
/// What a real humanoid gives the estimator (one SensorFrame per control sample), and what only a
/// simulator knows (TruthFrame), kept on separate channels.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace proprio {

/// A 6-axis force/torque sensor: its name (log column prefix) and the URDF frame it measures in.
struct ForceSensorSpec {
  std::string name;
  std::string frame;  ///< URDF link (or merged frame) the sensor frame S is
};

/// What the estimator is told about the robot's sensors.
struct SensorLayout {
  std::vector<std::string> joints;             ///< independent joints, in coordinate order
  std::vector<ForceSensorSpec> force_sensors;  ///< usually one per foot
  std::string imu_frame;                       ///< URDF frame of the IMU (in the base link)
};

/// A force/torque reading in the sensor frame S: the wrench the floor side exerts on the robot
/// side, torque about the sensor origin.
struct WrenchReading {
  Eigen::Vector3d f_S = Eigen::Vector3d::Zero();
  Eigen::Vector3d tau_S = Eigen::Vector3d::Zero();
};

/// An IMU reading in its frame I.
struct ImuReading {
  Eigen::Quaterniond q_WI = Eigen::Quaterniond::Identity();  ///< orientation of I in W
  Eigen::Vector3d w_WI_I = Eigen::Vector3d::Zero();          ///< angular velocity, in I
  Eigen::Vector3d a_I = Eigen::Vector3d::Zero();  ///< specific force (acceleration - g), in I
};

/// One control sample: joint encoders and rates, motor torques, foot F/T sensors, base IMU.
/// Vectors are in the layout's order (independent joints; force sensors).
struct SensorFrame {
  double t = 0.0;
  Eigen::VectorXd q, dq, tau;
  std::vector<WrenchReading> wrenches;
  ImuReading imu;

  void resize(const SensorLayout& layout);
};

/// The channels of a SensorFrame, numbered as the observer reports input faults
/// (Estimate::fault_channel): 0 the time stamp; then per layout joint i, 1 + 3 i (q), 2 + 3 i
/// (dq), 3 + 3 i (tau); then per force sensor s, 6 channels (fx fy fz tx ty tz) from
/// 1 + 3 joints + 6 s; then the IMU's 10 (qw qx qy qz wx wy wz ax ay az).
int sensorChannelCount(const SensorLayout& layout);
/// The sensor log column of a channel (docs/sensor_log.md): "t", "q_<joint>", "<sensor>_fx",
/// "imu_qw", ...; "?" for an index out of range.
std::string sensorChannelName(const SensorLayout& layout, int channel);

/// Ground truth of one external contact at one sample.
struct ContactTruth {
  int contact = -1;                                ///< index of the contact in the scenario
  int body = -1;                                   ///< index into RobotModel::bodies
  Eigen::Vector3d p_BC = Eigen::Vector3d::Zero();  ///< contact point in the body (link) frame
  Eigen::Vector3d p_WC = Eigen::Vector3d::Zero();  ///< contact point in W
  Eigen::Vector3d f_W = Eigen::Vector3d::Zero();   ///< force applied on the robot, in W
};

/// Ground truth at one sample: the active contacts (possibly none) and the base pose.
struct TruthFrame {
  double t = 0.0;
  std::vector<ContactTruth> contacts;
  Eigen::Isometry3d X_WB = Eigen::Isometry3d::Identity();
};

}  // namespace proprio
