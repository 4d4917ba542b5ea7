# Three simultaneous contacts (issue 9): pushes on the outer side of both elbow links and on the
# front of the head, in overlapping windows that arrive one by one (1, 2.5, 4 s) and leave one by
# one (7, 8.5, 10 s); all three act from 4 to 7 s. The elbow pushes point inwards and cancel each
# other's sideways pull on the robot while both act. No sensor noise, exact model, compliant feet,
# the paper's posture. Keys: docs/scenario.md.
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

sensors:
  noise: none

# Pushes along the inward normal of the link's cover at the point (frame: link, they follow it).
contacts:
  - name: left elbow
    link: l_elbow_link
    point: [0.00221, 0.03196, -0.04583]
    force: [0.0, -20.0, 0.0]
    frame: link
    start: 1.0
    end: 7.0
    ramp: 0.3
  - name: head
    link: head_link
    point: [0.1005, -0.0048, 0.1201]   # the forehead
    force: [-15.0, 0.0, 0.0]
    frame: link
    start: 2.5
    end: 8.5
    ramp: 0.3
  - name: right elbow
    link: r_elbow_link
    point: [-0.00221, -0.03196, -0.04583]
    force: [0.0, 20.0, 0.0]
    frame: link
    start: 4.0
    end: 10.0
    ramp: 0.3

observer:
  threshold: 1.5%
  residual: acceleration
  isolation: robust      # sideways pushes on a bent arm: the search goes past quiet joints
  rows: chain
  surface: mesh
  selection: push
  joint_threshold: 0.05
  filter_cutoff: 40

multicontact:
  solver: ipopt
  max_contacts: 4
  direction: push
  time_budget_ms: 0
