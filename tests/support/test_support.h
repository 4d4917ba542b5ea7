#pragma once
// Shared helpers for the tests: where the robots live, loading them once, temporary folders.

#include <string>

namespace proprio::test {

/// The project's own humanoid (models/proprio_humanoid).
std::string ownModelUrdf();
/// JVRC-1 from ../shared (a real robot someone else made; never copied into the repository).
std::string jvrcUrdf();
std::string jvrcPackageDir();
/// A fresh empty folder under the system temp dir, unique per call.
std::string makeTempDir(const std::string& prefix);
/// The whole content of the file at `path` (empty when it cannot be read).
std::string readFile(const std::string& path);
/// Writes `text` to `path`.
void writeFile(const std::string& path, const std::string& text);

}  // namespace proprio::test
