#pragma once
/// @file
/// `proprio inspect`: what a loaded robot model holds, for a person (text) or a program (JSON).

#include <string>

#include "proprio/core/robot_model.h"

namespace proprio {

/// Overall numbers of a model at the zero posture.
struct ModelSummary {
  int dof = 0;              ///< independent joint coordinates (mimic joints and base not counted)
  double total_mass = 0.0;  ///< kg
  /// m: highest minus lowest z of all body meshes placed by RobotModel::bodyPosesInRoot at q = 0;
  /// 0 when the model has no mesh.
  double height = 0.0;
  int triangles = 0;  ///< over all body meshes
};

/// Computes the ModelSummary. Cost: one pass over all mesh vertices.
ModelSummary summarize(const RobotModel& model);

/// A report a person reads: name, DoF, mass, height, base, the kinematic tree indented (bodies with
/// the joints that move them, merged links with their fixed joints), per body its mass, mesh
/// triangles and hull faces, and the model's warnings.
std::string inspectText(const RobotModel& model);

/// One JSON object (pretty-printed) with `name`, `source`, `dof`, `nv`, `total_mass` (kg), `height`
/// (m), `floating_base`, `links` (one per body: `name`, `mass`, `triangles`, `hull_faces`,
/// `merged_links`, `parent_joint`), `joints` (moving joints: `name`, `type`, `parent`, `child`,
/// `mimic` (master joint name or null), `multiplier`, `offset`, `coordinate`, `lower`, `upper`;
/// infinite limits are null), `fixed_joints` (`name`, `parent`, `child`) and `warnings`.
std::string inspectJsonString(const RobotModel& model);

}  // namespace proprio
