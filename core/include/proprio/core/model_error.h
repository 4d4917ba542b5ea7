#pragma once
/// @file
/// Model error: the observer's model may differ from the plant. perturbModel() returns a copy of
/// the exact model with perturbed mass properties; the plant keeps the exact one.

#include <cstdint>

#include "proprio/core/robot_model.h"

namespace proprio {

/// A copy of `exact` whose link mass properties are perturbed by up to `percent` %:
///  - each body's mass is scaled by 1 + U(-p, p) / 100 and its rotational inertia by the same
///    factor (a uniformly scaled density keeps the inertia consistent with the mass);
///  - each body's centre of mass moves by a random vector of length U(0, p) / 100 times the body's
///    size (the diagonal of its mesh's bounding box; 0.1 m when it has no mesh), in a uniformly
///    random direction; the rotational inertia about the new centre of mass is kept.
/// Massless bodies stay massless. Kinematics, meshes, frames and names are unchanged. The draws
/// come from std::mt19937_64(seed), bodies in order, so the result is a pure function of the
/// arguments. percent = 0 returns an exact copy. Cost: O(bodies + mesh vertices).
/// @throws std::invalid_argument when percent is negative or >= 100 (a mass could vanish).
RobotModel perturbModel(const RobotModel& exact, double percent, std::uint64_t seed);

}  // namespace proprio
