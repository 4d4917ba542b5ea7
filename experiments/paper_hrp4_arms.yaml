# The paper's real-robot experiment (Ito et al., Fig. 5-7) on a simulated HRP-4-class robot made
# to look real: pushes of about 30 N in turn on the right elbow, the right shoulder (upper arm),
# the left elbow and the left shoulder, with realistic sensor noise, joint friction (high on the
# elbows, where it hides the torque of a push) and 5 % error in the observer's mass model. The
# same sensor stream goes through the paper's isolation and the robust one. Keys: docs/scenario.md.
#
#   proprio run experiments/paper_hrp4_arms.yaml --out out/paper_hrp4
description: Ito et al. HRP-4 experiment, Fig. 5-7 (pushes on elbows and shoulders)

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

# The paper's estimator alone: its figures stay the paper's. The multi-contact estimator on this
# kind of stream: experiments/two_elbows.yaml, three_contacts.yaml, two_contacts_hrp4.yaml.
estimators: [single]

simulation:
  duration: 29.0
  rate: 200
  seed: 1
  feet: compliant
  soles: sink           # the 1 mm sink these figures were made on (default: rubber)
  joint_friction:
    "*": {coulomb: 0.1, static: 0.15, viscous: 0.05}
    r_elbow: {coulomb: 2.0, static: 3.0, viscous: 0.3}
    l_elbow: {coulomb: 2.0, static: 3.0, viscous: 0.3}
  model_error: 5      # percent, in the observer's model only

sensors:
  noise: realistic
  period_means: false   # instantaneous readings, as the acceleration residual expects

# Pushes normal to the front of the link (frame: link, so they follow the link).
contacts:
  - name: right elbow
    link: r_elbow_link
    point: [0.0328, 0.0, -0.08]
    force: [-30.0, 0.0, 0.0]
    frame: link
    start: 1.5
    end: 6.5
    ramp: 0.5
  - name: right shoulder
    link: r_shoulder_yaw_link
    point: [0.0389, 0.0, -0.10]
    force: [-30.0, 0.0, 0.0]
    frame: link
    start: 8.5
    end: 13.5
    ramp: 0.5
  - name: left elbow
    link: l_elbow_link
    point: [0.0328, 0.0, -0.08]
    force: [-30.0, 0.0, 0.0]
    frame: link
    start: 15.5
    end: 20.5
    ramp: 0.5
  - name: left shoulder
    link: l_shoulder_yaw_link
    point: [0.0389, 0.0, -0.10]
    force: [-30.0, 0.0, 0.0]
    frame: link
    start: 22.5
    end: 27.5
    ramp: 0.5

observer:
  threshold: 1.5%
  residual: acceleration
  rows: chain
  surface: mesh
  selection: push        # a person pushes
  release_ratio: 0.8     # hysteresis against noise
  debounce: 2
  joint_threshold: 0.8   # N m, above friction, noise and the torque bias (0.2 N m std)
  tare: 1.0              # s standing still before the first push: calibrates the model's offset

# One run, two observers on the same sensor stream: estimates_paper.csv, estimates_robust.csv
# (estimates.csv is the first), metrics.json with both and, per contact, the link each found.
observer_variants:
  - name: paper
    isolation: paper
  - name: robust
    isolation: robust
    joint_friction: {r_elbow: 3.0, l_elbow: 3.0}   # N m, identified static friction
