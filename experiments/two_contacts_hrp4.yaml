# Two simultaneous 30 N contacts made to look real (issue 9), as experiments/paper_hrp4_arms.yaml:
# realistic sensor noise, joint friction (3 N m stiction on the elbows, 0.15 N m elsewhere), 5 %
# error in the observer's mass model and a standstill calibration (tare) over the first second.
# Both elbow links are pushed inwards on their outer side (the right one from 1.5 s, the left one
# from 3 s, both until 8 s, then the left one alone until 9.5 s): together they squeeze the robot
# without pushing it over. Keys: docs/scenario.md.
#
#   proprio run experiments/two_contacts_hrp4.yaml --out out/two_contacts_hrp4
description: two 30 N pushes at once, realistic noise, friction, 5 % mass error, tare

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
  duration: 10.5
  rate: 200
  seed: 1
  feet: compliant
  joint_friction:
    "*": {coulomb: 0.1, static: 0.15, viscous: 0.05}
    r_elbow: {coulomb: 2.0, static: 3.0, viscous: 0.3}
    l_elbow: {coulomb: 2.0, static: 3.0, viscous: 0.3}
  model_error: 5      # percent, in the observer's model only

sensors:
  noise: realistic

contacts:
  - name: right elbow
    link: r_elbow_link
    point: [-0.00221, -0.03196, -0.04583]
    force: [0.0, 30.0, 0.0]
    frame: link
    start: 1.5
    end: 8.0
    ramp: 0.5
  - name: left elbow
    link: l_elbow_link
    point: [0.00221, 0.03196, -0.04583]
    force: [0.0, -30.0, 0.0]
    frame: link
    start: 3.0
    end: 9.5
    ramp: 0.5

observer:
  threshold: 1.5%
  residual: acceleration
  isolation: robust
  rows: chain
  surface: mesh
  selection: push        # a person pushes
  release_ratio: 0.8     # hysteresis against noise
  debounce: 2
  joint_threshold: 0.8   # N m, above friction, noise and the torque bias (0.2 N m std)
  joint_friction: {r_elbow: 3.0, l_elbow: 3.0}   # N m, identified static friction
  tare: 1.0              # s standing still before the first push: calibrates the model's offset

multicontact:
  solver: ipopt
  max_contacts: 4
  direction: push
  friction_cone: true    # a hand pushing on a cover: inside a cone of mu 0.7
  mu: 0.7
