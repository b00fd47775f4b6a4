# paper-realizable landing on what its UAVs can sense: each UAV estimates its platform with a
# Kalman filter (constant-acceleration model) from relative fixes of a downward camera: 10 Hz,
# 100 ms latency, 5 cm noise, a 60 deg cone below the UAV, 5 % of the fixes lost; each fix is
# fused at its capture time. Touchdown mode (the landing is the deck event); the platforms are
# cars (a kinematic bicycle with the Jackal's 2 m/s and 2.5 m/s^2) and the commands are held
# within the vehicle limits (control.saturate).
#
#   uavland run examples/paper-realizable-sensing.yaml
#   uavland robustness examples/paper-realizable-sensing.yaml --trials 200 --seed 1 --out study
#
# The sensing seed is the trial's disturbance seed (sensing.seed: null), so every trial of a
# study draws its own fixes. The filter's process noise is one per pair: pair 0's platform
# manoeuvres less than pair 1's (horizontal acceleration RMS 0.10 against 0.16 m/s^2 before
# touchdown), and one q for both leaves pair 0's filter conservative (its NEES below the
# chi-square band). docs/practice.md, "Sensing and estimation".
name: paper-realizable-sensing
workspace: [210, 150, 120]
pairs:
- uav:
    position: [30, 20, 100]
    velocity: [0, 0, 0]
    radius: 1
  platform:
    position: [30, 20, 10]
    velocity: [0, 0, 0]
    radius: 4
  target:
    position: [200, 130, 10]
    radius: 3
- uav:
    position: [10, 100, 100]
    velocity: [0, 0, 0]
    radius: 1
  platform:
    position: [20, 100, 10]
    velocity: [0, 0, 0]
    radius: 4
  target:
    position: [200, 40, 10]
    radius: 3
obstacles:
- center: [150, 100, 21]
  radius: 20
- center: [80, 80, 21]
  radius: 20
gains:
  beta: 0.1736
  gamma: 0.01351
  alpha: 0.1311
  varsigma: 1.306
  zeta: 0.01672
  psi: 0.0137
  kappa: 5
  delta_uav: [0.1104, 0.2016, 0.5497]
  delta_platform: [0.4411, 1.141, 72.96]
simulation:
  t_end: 400
  law: exact
  rtol: 1.0e-08
  atol: 1.0e-10
pairing: fixed
vehicles:
  uav:
    preset: crazyflie
    max_accel: 9.32
    max_speed: 3
  platform:
    preset: jackal
    max_accel: 2.5
    max_speed: 2
control:
  rate: 50
  delay: 0
  saturate: true
  dropout: 0
disturbances:
  seed: 0
  sensor_noise:
    uav:
      position: 0
      velocity: 0
    platform:
      position: 0
      velocity: 0
  wind:
    mean: [0, 0, 0]
    drag: 0
    gust_std: 0
    gust_time: 1
  mismatch:
    uav_mass_ratio: 1
    platform_mass_ratio: 1
    uav_damping: 0
    platform_damping: 0
attraction:
  uav_weight: 0.7014
  uav_radius: 0.7734
  platform_weight: 0.4405
  platform_radius: 2.327
avoid_other_platforms: false
platform_motion: free
landing:
  mode: touchdown
  max_vertical_speed: 1
  max_horizontal_speed: 0.5
  max_tilt: 15
  descent:
    capture_radius: 0.3
    capture_speed: 0.3
    capture_height: 5
    speed: 0.3
    gain: 2
    align_radius: 2
    align_speed: 1
  quiescent:
    roll: 2.5
    pitch: 1.5
    heave_rate: 1
plant:
  uav:
    model: point-mass
    vehicle: crazyflie
    inner_rate: 500
    max_tilt: 45
    max_saturation_time: 2
  platform:
    model: car
    car:
      wheelbase: 0.5
      max_steer: 0.6
      max_steer_rate: 1.5
      max_speed: 2
      max_accel: 2.5
      max_brake: 2.5
      step: 0.005
sensing:
  fix:
    rate: 10
    latency: 0.1
    jitter: 0
    jitter_kind: uniform
    noise: 0.05
    dropout: 0.05
    outlier_rate: 0
    outlier_size: 0
    half_angle: 60
  own:
    position_noise: 0
    velocity_noise: 0
    correlation_time: 0
  filter:
    model: ca
    process_noise: [0.00012, 0.0007]
    gate: 0.999
    lost_timeout: 1
    ignore_latency: false
    use_link_velocity: true
    initial_std: [1, 1, 1]
    reacquire_std: [0, 1, 1]
