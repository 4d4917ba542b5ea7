#include "proprio/experiments/model_paths.h"

#include <cstdlib>

namespace proprio {

std::string defaultModelsDir() {
  if (const char* env = std::getenv("PROPRIO_MODELS_DIR")) return env;
#ifdef PROPRIO_MODELS_DIR
  return PROPRIO_MODELS_DIR;
#else
  return "models";
#endif
}

std::string ownRobotUrdf() {
  return defaultModelsDir() + "/proprio_humanoid/urdf/proprio_humanoid.urdf";
}

}  // namespace proprio
