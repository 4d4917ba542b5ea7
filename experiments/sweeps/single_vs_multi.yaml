# Single against multi-contact estimation (in the manner of Han and Kim 2023, who ran 10,000
# trials per contact count): 1-3 contacts of 10-40 N on different links, each trial a plant run
# (settle, ramp, hold) with realistic sensor noise, joint friction and 5 % model error; both
# estimators on the same sensor streams. Keys: docs/sweep.md.
#
#   proprio sweep experiments/sweeps/single_vs_multi.yaml --out out/single_vs_multi --jobs 2
description: Dynamic, realistic noise, friction, 5 % model error, 1-3 contacts of 10-40 N, single and multi.
robot:
  urdf: ../../models/proprio_humanoid/urdf/proprio_humanoid.urdf
trials: 300
seed: 2023
mode: dynamic
contacts:
  counts: [1, 2, 3]
  links: all
  different_links: true
  force: {min: 10, max: 40, direction: push, cone: 30}
postures:
  named:
    standing: {}
    arms_forward: {r_shoulder_pitch: -0.5, l_shoulder_pitch: -0.5, r_elbow: -0.5, l_elbow: -0.5}
  random: {share: 0.5, fraction: 0.3}
sensors: {noise: realistic}
model_error: 5
friction:
  "*": {coulomb: 0.1, viscous: 0.05, static: 0.15}
dynamic: {rate: 200, settle: 0.5, quiet: 0.6, ramp: 0.2, hold: 0.5}
estimators:
  - name: single
    type: single
    observer: {isolation: robust, selection: push, rows: all, tare: 0.5}
  - name: multi_ceres
    type: multi
    solver: ceres
    observer: {isolation: robust, tare: 0.5}
    multicontact: {direction: push, max_contacts: 3}
