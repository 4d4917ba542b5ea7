# Three simultaneous contacts (issue 9): pushes on both elbow links (the left one from behind, the
# right one from the front) and on the forehead, in overlapping windows that arrive one by one
# (1, 2.5, 4 s) and leave one by one (7, 8.5, 10 s); all three act from 4 to 7 s. No sensor noise,
# exact model, compliant feet, the paper's posture. Keys: docs/scenario.md.
#
#   proprio run experiments/three_contacts.yaml --out out/three_contacts
description: both elbows and the head pushed, arriving and leaving one by one

robot:
  urdf: ../models/proprio_humanoid/urdf/proprio_humanoid.urdf
  posture:
    r_hip_pitch: -0.3
    r_knee: 0.6
    r_ankle_pitch: -0.3
    l_hip_pitch: -0.3
    l_knee: 0.6
    l_ankle_pitch: -0.3
    r_shoulder_pitch: -0.5
    l_shoulder_pitch: -0.5
    r_shoulder_roll: -0.2
    l_shoulder_roll: 0.2
    r_elbow: -0.5
    l_elbow: -0.5

simulation:
  duration: 11.0
  rate: 200
  seed: 2018
  feet: compliant
  soles: sink           # the 1 mm sink these figures were made on (default: rubber)

sensors:
  noise: none
  period_means: false   # instantaneous readings, as the acceleration residual expects

# Pushes into the link covers (frame: link, they follow the links): 25 N into the back of the left
# elbow link and the front of the right one, 20 N into the forehead, each with a component along
# the surface that loads the link's own joint (10 N, 5 N on the head).
contacts:
  - name: left elbow
    link: l_elbow_link
    point: [-0.03196, 0.00195, -0.09583]
    force: [24.181, -5.254, 10.615]
    frame: link
    start: 1.0
    end: 7.0
    ramp: 0.3
  - name: head
    link: head_link
    point: [0.10049, -0.00478, 0.1201]   # the forehead
    force: [-17.868, 1.617, -10.155]
    frame: link
    start: 2.5
    end: 8.5
    ramp: 0.3
  - name: right elbow
    link: r_elbow_link
    point: [0.03196, -0.00195, -0.09583]
    force: [-25.506, -0.034, -8.628]
    frame: link
    start: 4.0
    end: 10.0
    ramp: 0.3

observer:
  threshold: 1.5%
  residual: acceleration
  isolation: robust      # the search goes past quiet joints
  rows: chain
  surface: mesh
  selection: push
  joint_threshold: 0.05
  filter_cutoff: 40

multicontact:
  solver: ceres          # Ipopt (solver: ipopt) gives the same estimates here, far slower
  max_contacts: 4
  direction: push
  time_budget_ms: 0
