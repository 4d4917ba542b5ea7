#pragma once
/// @file
/// The sensor log: a CSV file with one row per control sample, the same format a user records on a
/// real robot and the simulation plant writes. Specified in docs/sensor_log.md:
///
///   - Lines starting with '#' are comments. The writer starts with `# proprio sensor log v1`, then
///     one `# force_sensor <name> <frame>` per force/torque sensor and `# imu_frame <frame>`; a
///     reader takes a sensor's frame from these lines and defaults it to the sensor's name.
///   - The first other line is the header: comma-separated column names, then one row per sample.
///   - Columns: `t` (s); per independent joint `q_<joint>` (rad or m), `dq_<joint>` (rad/s or m/s),
///     `tau_<joint>` (motor torque, N m or N); per force/torque sensor `<sensor>_fx`, `_fy`,
///     `_fz` (N), `_tx`, `_ty`, `_tz` (N m): the wrench the floor side exerts on the robot side, in
///     the sensor frame, torque about its origin; the IMU `imu_qw`, `imu_qx`, `imu_qy`, `imu_qz`
///     (orientation of the IMU frame in W), `imu_wx`, `imu_wy`, `imu_wz` (angular velocity in the
///     IMU frame, rad/s), `imu_ax`, `imu_ay`, `imu_az` (specific force a - g in the IMU frame,
///     m/s^2).
///   - Columns are matched by name, in any order; joints and sensors take the order of their first
///     column. Other columns are ignored (reported in SensorLog::ignored_columns).
///   - The writer prints numbers with %.17g, so a log read back gives the same doubles.

#include <iosfwd>
#include <stdexcept>
#include <string>
#include <vector>

#include "proprio/core/sensors.h"

namespace proprio {

/// A malformed log: the message names the file, the line and the column.
class SensorLogError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A log in memory.
struct SensorLog {
  SensorLayout layout;
  std::vector<SensorFrame> frames;
  std::vector<std::string> ignored_columns;
  std::vector<int> lines;  ///< per frame, its line in the file (1-based)
  /// The last sample line, when it is cut short (the logger stopped mid-write: too few fields or
  /// a field that is not a number) is not a frame: its line (0 = none), the column where it goes
  /// wrong (1-based) and what is wrong, "<file>:<line>:<column>: ...". The frames before it are
  /// all read.
  int truncated_line = 0;
  int truncated_column = 0;
  std::string truncated_message;
};

/// Writes a log row by row (streaming). Cost per row: O(columns) formatting; no allocation beyond
/// the stream's.
class SensorLogWriter {
 public:
  /// Writes the comment lines and the header.
  SensorLogWriter(std::ostream& out, const SensorLayout& layout);
  /// @throws std::invalid_argument when the frame's sizes do not match the layout.
  void write(const SensorFrame& frame);

 private:
  std::ostream& out_;
  SensorLayout layout_;
};

/// Writes a whole log. @throws std::invalid_argument on a frame of the wrong size.
void writeSensorLog(std::ostream& out, const SensorLayout& layout,
                    const std::vector<SensorFrame>& frames);
/// Writes a whole log to a file. @throws SensorLogError when the file cannot be written.
void writeSensorLog(const std::string& path, const SensorLayout& layout,
                    const std::vector<SensorFrame>& frames);

/// Reads a log file. @throws SensorLogError naming the file, line and column for: an unreadable
/// file, a missing header, a missing `t` column, a joint without all of q_/dq_/tau_, a sensor
/// without all six wrench columns, a missing IMU column, a duplicated column, a row (other than
/// the last, see SensorLog::truncated_line) with the wrong number of fields, or a field that is
/// not a number. `nan` and `inf` are numbers (the observer flags them).
SensorLog readSensorLog(const std::string& path);
/// Reads a log from a stream; messages name `source_name` as the file.
SensorLog readSensorLog(std::istream& in, const std::string& source_name);

}  // namespace proprio
