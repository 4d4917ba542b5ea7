# Two simultaneous 30 N contacts made to look real (issue 9), as experiments/paper_hrp4_arms.yaml:
# realistic sensor noise, joint friction (0.15 N m stiction on every joint), 5 %
# error in the observer's mass model and a standstill calibration (tare) over the first second.
# The left elbow link is pushed from behind (from 1.5 s), the right one from the front (from 3 s),
# both until 8 s, then the right one alone until 9.5 s. Keys: docs/scenario.md.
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
  soles: sink           # the 1 mm sink these figures were made on (default: rubber)
  joint_friction:
    "*": {coulomb: 0.1, static: 0.15, viscous: 0.05}
  model_error: 5      # percent, in the observer's model only

sensors:
  noise: realistic
  period_means: false   # instantaneous readings, as the acceleration residual expects

# Pushes of 30 N into the covers (27 N into the surface, 13 N along it, loading the elbow joint;
# frame: link, they follow the links): the back of the left elbow link, the front of the right one.
contacts:
  - name: left elbow
    link: l_elbow_link
    point: [-0.03196, 0.00195, -0.09583]
    force: [25.968, -6.258, 13.58]
    frame: link
    start: 1.5
    end: 8.0
    ramp: 0.5
  - name: right elbow
    link: r_elbow_link
    point: [0.03196, -0.00195, -0.09583]
    force: [-27.691, -0.616, -11.436]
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
  tare: 1.0              # s standing still before the first push: calibrates the model's offset
  # The residual's delay is 2 zeta / omega_c + T / 2: 4.7 samples at the default 15 Hz, 2.6 at
  # 30 Hz, so the multi-contact count follows the arrivals and departures within 3 samples
  # (measured +2, -2, +3, -1 with multicontact.torque_gain_error and the debounce of new
  # contacts; +5, 0, +5, +5 at 15 Hz before them). The price: near two of the crossings the count
  # flickers once for 2-4 samples (8 count changes for 4 true ones, none more than 5 samples from
  # a crossing); the single observer's false alarms are 1.1 % (1.5 % at 15 Hz).
  filter_cutoff: 30

multicontact:
  solver: ceres          # Ipopt (solver: ipopt) gives the same estimates here, far slower
  max_contacts: 4
  direction: push
  # Noise and model error: a stronger force regularization keeps the near-degenerate directions
  # of the stacked problem from fitting the noise.
  regularization: 1.0e-3
  # The drives' 5 % gain error (sensors.noise: realistic), two standard deviations: the torque it
  # leaves on the joints that carry the pushes (legs, chest) is no evidence of a contact.
  torque_gain_error: 0.1
