# The published protocol (Vorndamme et al. 2017: 3000 single contacts spread over the humanoid's
# surface by area, then 5000 contact pairs, perfect measurements) on the project's robot: static,
# no noise, exact model, the standing posture. Keys: docs/sweep.md.
#
#   proprio sweep experiments/sweeps/surface_static.yaml --out out/surface_static --jobs 2
description: Single contacts spread by area, then pairs on different links; perfect measurements, static.
robot:
  urdf: ../../models/proprio_humanoid/urdf/proprio_humanoid.urdf
trials: 8000
seed: 2017
mode: static
contacts:
  counts: {1: 3000, 2: 5000}
  links: all
  different_links: true
  force: {min: 10, max: 40, direction: push, cone: 30}
estimators:
  - {name: single_paper, type: single, observer: {isolation: paper, selection: push}}
  - {name: single_robust, type: single, observer: {isolation: robust, selection: push, rows: all}}
  - {name: multi_ceres, type: multi, solver: ceres, observer: {isolation: robust},
     multicontact: {direction: push, max_contacts: 3}}
