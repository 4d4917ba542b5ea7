#include "proprio/core/model_error.h"

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

namespace proprio {

RobotModel perturbModel(const RobotModel& exact, double percent, std::uint64_t seed) {
  if (!(percent >= 0.0 && percent < 100.0))
    throw std::invalid_argument("perturbModel: percent must be in [0, 100), got " +
                                std::to_string(percent));
  RobotModel out = exact;
  if (percent == 0.0) return out;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> sym(-1.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double p = percent / 100.0;
  for (Body& body : out.bodies) {
    // Draw every number for every body so one body's change does not shift the others' draws.
    const double scale = 1.0 + p * sym(rng);
    Eigen::Vector3d dir(normal(rng), normal(rng), normal(rng));
    const double len = p * unit(rng);
    if (body.inertia.mass <= 0.0) continue;
    double size = 0.1;
    if (!body.mesh_B.vertices.empty()) {
      Eigen::Vector3d lo = body.mesh_B.vertices.front(), hi = lo;
      for (const auto& v : body.mesh_B.vertices) {
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      size = (hi - lo).norm();
    }
    if (dir.norm() > 0) dir.normalize();
    body.inertia.mass *= scale;
    body.inertia.I_BBcm_B *= scale;
    body.inertia.p_BBcm += len * size * dir;
  }
  return out;
}

}  // namespace proprio
