# Collision-aware MPPI controller (telekit.control). One block per component; every key is
# optional (defaults = the dataclasses in telekit/control/config.py) and unknown keys are errors.
# Paper values: N_p = 400, H = 24, dt = 0.02 s, d_a = 0.4 m, k_att = 0.2. Others follow cuRobo's
# particle_mpc.yml (see shared/design/ANCHORS.md) and were tuned on the valve scene.
mppi:
  particles: 400            # N_p
  horizon: 24               # H
  dt_s: 0.02                # 50 Hz
  iterations: 1
  temperature: 0.1          # softmax temperature, relative to median(cost) - min(cost)
  step_size_mean: 0.9
  step_size_cov: 0.5
  init_std_rad_s2: 4.0
  min_std_rad_s2: 0.5       # covariance floor
  max_std_rad_s2: 8.0
  noise_knots: 5
  seed: 0
  resample_noise: false     # true: a fresh seeded noise bank every cycle (docs/eval.md)
limits:
  max_velocity_rad_s: 2.0
  max_acceleration_rad_s2: 12.0
costs:
  tracking:                 # (i)
    weight_position: 100.0
    weight_roll: 10.0
    weight_axis: 5.0
    approach_axis_body: [1.0, 0.0, 0.0]
    terminal_scale: 5.0
  joint_limits:             # (ii)
    weight: 5000.0
    position_margin_rad: 0.1
    velocity_margin_rad_s: 0.2
    acceleration_margin_rad_s2: 1.0
  smoothness:               # (iii)
    weight_acceleration: 0.02
    weight_jerk: 1.0e-5
  self_collision:           # (iv) arm-arm sphere pairs and arm spheres vs body boxes
    weight: 5000.0
    activation_m: 0.02
    horizon_stride: 2
  world_collision:          # (iv) arm spheres vs the distance field
    weight: 10000.0
    activation_m: 0.10
    horizon_stride: 2
    approach_activation_m: 0.05   # η while the tool is within approach_radius_m of {G}
    approach_radius_m: 0.4
  terminal:
    weight_velocity: 10.0
assist:                     # Eq. (pf)
  activation_radius_m: 0.4
  k_att: 0.2
  accumulate: false         # true: Eq. (pf) every cycle on the tracked reference (docs/control.md)
  claw_open_fraction: 0.9   # the field draws the claw in only while it is open
safety:
  cycle_budget_s: 0.02      # over budget: execute the previous plan shifted by one step
  max_field_age_s: 2.0
  resync_threshold_rad: 0.15
  mode_blend_s: 0.5
