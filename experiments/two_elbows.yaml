# Two simultaneous contacts (issue 9): the paper's pulls of about 26 N on both elbow links at the
# same time, in the paper's posture (experiments/paper_sim_elbows.yaml): the left one in a fixed
# direction, the right one turning down; they overlap from 2 to 8 s. No sensor noise, exact model,
# compliant feet. The single-contact observer sees their sum; the multi-contact estimator splits it.
# Keys: docs/scenario.md.
#
#   proprio run experiments/two_elbows.yaml --out out/two_elbows
description: both elbow links pulled at the same time (multi-contact against single)

robot:
  urdf: ../models/proprio_humanoid/urdf/proprio_humanoid.urdf
  # As paper_sim_elbows.yaml: bent knees, the arms forward, slightly out and bent.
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
  duration: 10.0
  rate: 200
  seed: 2018
  feet: compliant
  soles: sink           # the 1 mm sink these figures were made on (default: rubber)

sensors:
  noise: none
  period_means: false   # instantaneous readings, as the acceleration residual expects

contacts:
  - name: left elbow
    link: l_elbow_link
    point: [0.0, 0.0308, -0.08]    # on the outer side of the link's mesh
    force: [-15.0, 18.0, -12.0]    # 26.3 N, pulling back, out and down, fixed in the world
    start: 1.0
    end: 8.0
    ramp: 0.5
  - name: right elbow
    link: r_elbow_link
    point: [0.0, -0.0308, -0.08]
    force: [-15.0, -18.0, -12.0]   # 26.3 N ...
    turn_to: [-5.0, -12.0, -24.0]  # ... turning down to 27.3 N
    start: 2.0
    end: 9.0
    ramp: 0.5

observer:
  threshold: 1.5%        # of the robot's weight (paper)
  residual: acceleration
  isolation: paper
  rows: chain
  surface: mesh
  selection: pull        # the simulated forces pull
  joint_threshold: 0.05  # N m: no noise, exact model
  filter_cutoff: 40      # Hz: no noise, a short filter delay

estimators: [single, multi]

multicontact:
  solver: ceres          # Ipopt (solver: ipopt) gives the same estimates here, far slower
  max_contacts: 4
  direction: pull
  time_budget_ms: 0      # no time budget: estimates_multi.csv reproduces bit for bit
