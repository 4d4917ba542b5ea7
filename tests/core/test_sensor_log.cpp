// The sensor log CSV format: write, read back exactly, errors that name file, line and column.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "proprio/core/sensor_log.h"
#include "support/test_support.h"

namespace proprio {
namespace {

SensorLayout layout() {
  SensorLayout l;
  l.joints = {"r_knee", "l_knee"};
  l.force_sensors = {{"rf", "r_foot_ft_sensor"}, {"lf", "l_foot_ft_sensor"}};
  l.imu_frame = "imu_link";
  return l;
}

std::vector<SensorFrame> frames() {
  std::vector<SensorFrame> out;
  for (int i = 0; i < 3; ++i) {
    SensorFrame f;
    f.resize(layout());
    f.t = 0.005 * i;
    f.q << 0.1 / 3 + i, -M_PI;
    f.dq << 1e-300, -0.0;
    f.tau << 1.0 / 7.0, 12345.678901234567;
    f.wrenches[0].f_S << 1, 2, 3 + i;
    f.wrenches[1].tau_S << -0.1, 0.2, std::sqrt(2.0);
    f.imu.q_WI = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d::UnitZ()));
    f.imu.w_WI_I << 0.01, 0.02, 0.03;
    f.imu.a_I << 0, 0, 9.81;
    out.push_back(f);
  }
  return out;
}

TEST(SensorLog, HeaderNamesTheColumns) {
  std::ostringstream out;
  writeSensorLog(out, layout(), {});
  std::istringstream in(out.str());
  std::string line, header;
  while (std::getline(in, line))
    if (line[0] != '#') header = line;
  EXPECT_EQ(header,
            "t,q_r_knee,dq_r_knee,tau_r_knee,q_l_knee,dq_l_knee,tau_l_knee,rf_fx,rf_fy,rf_fz,"
            "rf_tx,rf_ty,rf_tz,lf_fx,lf_fy,lf_fz,lf_tx,lf_ty,lf_tz,imu_qw,imu_qx,imu_qy,imu_qz,"
            "imu_wx,imu_wy,imu_wz,imu_ax,imu_ay,imu_az");
}

TEST(SensorLog, RoundTripIsExact) {
  const std::string path = test::makeTempDir("sensor_log") + "/log.csv";
  writeSensorLog(path, layout(), frames());
  const SensorLog log = readSensorLog(path);
  EXPECT_EQ(log.layout.joints, layout().joints);
  ASSERT_EQ(log.layout.force_sensors.size(), 2u);
  EXPECT_EQ(log.layout.force_sensors[0].frame, "r_foot_ft_sensor");
  EXPECT_EQ(log.layout.imu_frame, "imu_link");
  ASSERT_EQ(log.frames.size(), 3u);
  const std::vector<SensorFrame> written = frames();
  for (size_t i = 0; i < 3; ++i) {
    const SensorFrame& a = written[i];
    const SensorFrame& b = log.frames[i];
    EXPECT_EQ(a.t, b.t);
    EXPECT_EQ(a.q, b.q);
    EXPECT_EQ(a.dq, b.dq);
    EXPECT_EQ(a.tau, b.tau);
    for (int k = 0; k < 2; ++k) {
      EXPECT_EQ(a.wrenches[k].f_S, b.wrenches[k].f_S);
      EXPECT_EQ(a.wrenches[k].tau_S, b.wrenches[k].tau_S);
    }
    EXPECT_EQ(a.imu.q_WI.coeffs(), b.imu.q_WI.coeffs());
    EXPECT_EQ(a.imu.w_WI_I, b.imu.w_WI_I);
    EXPECT_EQ(a.imu.a_I, b.imu.a_I);
  }
  // Writing what was read gives the same bytes.
  std::ostringstream once, twice;
  writeSensorLog(once, layout(), frames());
  writeSensorLog(twice, log.layout, log.frames);
  EXPECT_EQ(once.str(), twice.str());
}

TEST(SensorLog, ColumnsAreMatchedByNameInAnyOrder) {
  std::istringstream in(
      "extra,imu_az,imu_ay,imu_ax,imu_wz,imu_wy,imu_wx,imu_qz,imu_qy,imu_qx,imu_qw,tau_j,dq_j,q_j,"
      "t\n"
      "7,9.8,0,0,0,0,0,0,0,0,1,0.5,0.25,0.125,1.5\n");
  const SensorLog log = readSensorLog(in, "user.csv");
  ASSERT_EQ(log.layout.joints, std::vector<std::string>{"j"});
  EXPECT_TRUE(log.layout.force_sensors.empty());
  EXPECT_EQ(log.ignored_columns, std::vector<std::string>{"extra"});
  ASSERT_EQ(log.frames.size(), 1u);
  EXPECT_EQ(log.frames[0].t, 1.5);
  EXPECT_EQ(log.frames[0].q[0], 0.125);
  EXPECT_EQ(log.frames[0].tau[0], 0.5);
  EXPECT_EQ(log.frames[0].imu.a_I.z(), 9.8);
}

std::string errorOf(const std::string& text) {
  std::istringstream in(text);
  try {
    readSensorLog(in, "bad.csv");
  } catch (const SensorLogError& e) {
    return e.what();
  }
  return "";
}

TEST(SensorLog, ErrorsNameFileLineAndColumn) {
  std::ostringstream good;
  writeSensorLog(good, layout(), frames());
  std::string text = good.str();
  // Corrupt the second field of the first data row (line 5: 4 comment/header lines before it).
  const size_t row = text.find('\n', text.find("\nt,") + 1) + 1;
  const size_t comma = text.find(',', row);
  text.replace(comma + 1, text.find(',', comma + 1) - comma - 1, "abc");
  const std::string e = errorOf(text);
  EXPECT_NE(e.find("bad.csv:6:2"), std::string::npos) << e;
  EXPECT_NE(e.find("q_r_knee"), std::string::npos) << e;

  EXPECT_NE(errorOf("").find("bad.csv"), std::string::npos);
  EXPECT_NE(errorOf("q_j,dq_j,tau_j\n").find("missing column 't'"), std::string::npos);
  const std::string imu = "imu_qw,imu_qx,imu_qy,imu_qz,imu_wx,imu_wy,imu_wz,imu_ax,imu_ay,imu_az";
  EXPECT_NE(errorOf("t,q_j," + imu + "\n").find("q_j"), std::string::npos);
  EXPECT_NE(errorOf("t,rf_fx," + imu + "\n").find("rf_fy"), std::string::npos);
  EXPECT_NE(errorOf("t,t," + imu + "\n").find("duplicated"), std::string::npos);
  const std::string good_row = "0,1,0,0,0,0,0,0,0,0,9.81\n";
  // A short row that is not the last is an error (the last one is a cut line, below).
  EXPECT_NE(errorOf("t," + imu + "\n1,2\n" + good_row).find("bad.csv:2: expected 11 fields"),
            std::string::npos);
  // A last line with a bad field before its last one, or too many fields, was not cut short.
  EXPECT_NE(
      errorOf("t," + imu + "\n" + good_row + "1,x,0,0,0,0,0,0,0,0,9.81\n").find("bad.csv:3:2"),
      std::string::npos);
  EXPECT_NE(errorOf("t," + imu + "\n" + good_row + "1,1,0,0,0,0,0,0,0,0,9.81,5\n")
                .find("bad.csv:3: expected 11 fields, got 12"),
            std::string::npos);
  EXPECT_NE(errorOf("t,imu_qw\n").find("imu_qx"), std::string::npos);
}

// The robot's logger stopped mid-write: every complete sample is read, the cut line is reported
// with its line and column, whether the cut falls between fields or inside a number.
TEST(SensorLog, LastLineCutShortKeepsEveryCompleteSample) {
  std::ostringstream good;
  writeSensorLog(good, layout(), frames());
  const std::string text = good.str();
  const size_t last_row = text.rfind('\n', text.size() - 2) + 1;
  const int last_line = 8;  // 4 comment lines, the header, 3 rows
  struct Cut {
    std::string text;
    int column;
  };
  const size_t seventh_comma = [&] {
    size_t p = last_row;
    for (int i = 0; i < 7; ++i) p = text.find(',', p) + 1;
    return p;
  }();
  const std::vector<Cut> cuts{
      {text.substr(0, seventh_comma), 8},      // after a comma: the 8th field is empty
      {text.substr(0, seventh_comma - 1), 8},  // between fields: 7 of 29 fields
      {text.substr(0, seventh_comma - 1) + "\n", 8},
      {text.substr(0, seventh_comma) + "1.5e", 8},  // inside a number, at its exponent
  };
  for (const Cut& c : cuts) {
    std::istringstream in(c.text);
    const SensorLog log = readSensorLog(in, "cut.csv");
    ASSERT_EQ(log.frames.size(), 2u) << c.text.substr(last_row);
    EXPECT_EQ(log.lines, (std::vector<int>{6, 7}));
    EXPECT_EQ(log.truncated_line, last_line);
    EXPECT_EQ(log.truncated_column, c.column) << c.text.substr(last_row);
    EXPECT_NE(log.truncated_message.find("cut.csv:8:8: last line cut short"), std::string::npos)
        << log.truncated_message;
    EXPECT_EQ(log.frames[1].t, frames()[1].t);
  }
  // A complete log has no cut line.
  std::istringstream in(text);
  const SensorLog log = readSensorLog(in, "good.csv");
  EXPECT_EQ(log.frames.size(), 3u);
  EXPECT_EQ(log.truncated_line, 0);
}

// nan and inf are numbers to the reader: the observer flags them (test_observer_faults).
TEST(SensorLog, NanAndInfAreRead) {
  std::vector<SensorFrame> f = frames();
  f[1].tau[0] = std::numeric_limits<double>::quiet_NaN();
  f[2].wrenches[1].f_S[2] = std::numeric_limits<double>::infinity();
  std::ostringstream out;
  writeSensorLog(out, layout(), f);
  std::istringstream in(out.str());
  const SensorLog log = readSensorLog(in, "nan.csv");
  ASSERT_EQ(log.frames.size(), 3u);
  EXPECT_TRUE(std::isnan(log.frames[1].tau[0]));
  EXPECT_TRUE(std::isinf(log.frames[2].wrenches[1].f_S[2]));
}

}  // namespace
}  // namespace proprio
