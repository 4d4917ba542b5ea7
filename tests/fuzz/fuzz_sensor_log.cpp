// libFuzzer harness: sensor-log (CSV) bytes in. Every input either gives frames that match the
// header's layout or is refused with a SensorLogError naming the file and the line; anything else
// is a finding.

#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "fuzz_support.h"
#include "proprio/core/sensor_log.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    const proprio::SensorLog log = proprio::readSensorLog(in, "fuzz.csv");
    const auto n = static_cast<Eigen::Index>(log.layout.joints.size());
    for (const auto& f : log.frames)
      if (f.q.size() != n || f.dq.size() != n || f.tau.size() != n ||
          f.wrenches.size() != log.layout.force_sensors.size())
        proprio::fuzz::fail("a frame does not match the log's layout", "");
  } catch (const proprio::SensorLogError& e) {
    proprio::fuzz::checkRefusal(e.what(), "fuzz.csv");
  }
  return 0;
}
