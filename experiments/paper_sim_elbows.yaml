# The paper's simulation experiment (Ito et al., Fig. 2-4): pulling forces of 25-30 N on the left
# elbow link (fixed direction, 2-10 s), then on the right elbow link (direction turning down,
# 22-40 s), fixed contact points, no sensor noise, exact model. Keys: docs/scenario.md.
#
#   proprio run experiments/paper_sim_elbows.yaml --out out/paper_sim
description: Ito et al. simulation, Fig. 2-4 (left then right elbow link, pulling)

robot:
  urdf: ../models/proprio_humanoid/urdf/proprio_humanoid.urdf
  # Standing with bent knees, the arms forward, slightly out and bent, as HRP-4 in the paper.
  # With the elbows forward of the chest, no joint axis of the arm chains lies on a line of
  # action (a quiet joint stops the paper's isolation search short of the elbow).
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
  force_sensors:
    - {name: r_foot_ft_sensor, link: r_foot_ft_sensor}
    - {name: l_foot_ft_sensor, link: l_foot_ft_sensor}
  imu_link: imu_link

# The paper's estimator alone: its figures stay the paper's. The multi-contact estimator on this
# kind of stream: experiments/two_elbows.yaml, three_contacts.yaml, two_contacts_hrp4.yaml.
estimators: [single]

simulation:
  duration: 42.0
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
    start: 2.0
    end: 10.0
    ramp: 0.5
  - name: right elbow
    link: r_elbow_link
    point: [0.0, -0.0308, -0.08]
    force: [-15.0, -18.0, -12.0]   # 26.3 N ...
    turn_to: [-5.0, -12.0, -24.0]  # ... turning down to 27.3 N
    start: 22.0
    end: 40.0
    ramp: 0.5

observer:
  threshold: 1.5%        # of the robot's weight (paper)
  residual: acceleration # the paper's
  isolation: paper
  rows: chain
  surface: mesh
  selection: pull        # the simulated forces pull
  joint_threshold: 0.05  # N m: no noise, exact model
  filter_cutoff: 40      # Hz: no noise, so a short filter delay (1 sample)
