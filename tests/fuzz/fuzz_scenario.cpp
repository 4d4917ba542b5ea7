// libFuzzer harness: scenario YAML bytes in, parsed and validated against the project's robot.
// Every input either gives a scenario or is refused with a ScenarioError naming the file and the
// line; anything else is a finding.

#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "proprio/core/urdf_loader.h"
#include "proprio/experiments/scenario.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // With its meshes: the contact-point checks (distance to the link's surface, inside another
  // link's cover) run on every input that names a contact.
  static const proprio::RobotModel robot = proprio::loadUrdf(
      std::string(PROPRIO_MODELS_DIR) + "/proprio_humanoid/urdf/proprio_humanoid.urdf");
  const std::string yaml(reinterpret_cast<const char*>(data), size);
  try {
    proprio::Scenario s = proprio::parseScenarioString(yaml, "fuzz.yaml", PROPRIO_FUZZ_FIXTURES);
    proprio::validateScenario(&s, robot);
    (void)proprio::toPlantConfig(s, robot);
    for (const auto& v : s.variants) (void)proprio::toObserverConfig(v.observer, s.simulation.rate);
  } catch (const proprio::ScenarioError& e) {
    proprio::fuzz::checkRefusal(e.what(), "fuzz.yaml");
  }
  return 0;
}
