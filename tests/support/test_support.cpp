#include "support/test_support.h"

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace proprio::test {

std::string ownModelUrdf() {
  return std::string(PROPRIO_MODELS_DIR) + "/proprio_humanoid/urdf/proprio_humanoid.urdf";
}

std::string jvrcUrdf() { return std::string(PROPRIO_SHARED_DIR) + "/models/jvrc1/urdf/jvrc1.urdf"; }

std::string jvrcPackageDir() { return std::string(PROPRIO_SHARED_DIR) + "/models/jvrc1"; }

std::string makeTempDir(const std::string& prefix) {
  static std::atomic<int> counter{0};
  const auto dir = std::filesystem::temp_directory_path() /
                   (prefix + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

std::string readFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void writeFile(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::runtime_error("cannot write " + path);
  out << text;
}

}  // namespace proprio::test
