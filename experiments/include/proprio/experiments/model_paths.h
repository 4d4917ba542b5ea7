#pragma once
#include <string>

namespace proprio {

/// Folder of the project's own robot models: $PROPRIO_MODELS_DIR, else the source tree's models/.
std::string defaultModelsDir();
/// The project's own HRP-4-class humanoid.
std::string ownRobotUrdf();

}  // namespace proprio
