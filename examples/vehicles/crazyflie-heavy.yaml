# A Crazyflie carrying a 15 g payload: RotorPy 3.0.0's rotorpy/vehicles/crazyflie_params.py
# (uavland.plants.quadrotor_params.CRAZYFLIE) with mass 0.045 kg in place of 0.03 kg, the
# inertia and everything else unchanged. Thrust/weight 1.30 (the shipped Crazyflie: 1.95).
#
#   plant: {uav: {model: quadrotor, vehicle: vehicles/crazyflie-heavy.yaml}}
#   uavland fly RUN --vehicle examples/vehicles/crazyflie-heavy.yaml
#
# Keys and units are RotorPy's quad_params (kg, m, kg m^2, N/(rad/s)^2, s, rad/s); a relative
# path in a scenario is taken from the scenario file's folder (docs/practice.md).
mass: 0.045
Ixx: 1.43e-5
Iyy: 1.43e-5
Izz: 2.89e-5
Ixy: 0.0
Iyz: 0.0
Ixz: 0.0
num_rotors: 4
rotor_pos:                      # m, body frame; 0.043 m arms on the diagonals
  r1: [0.030405591590739998, 0.030405591590739998, 0.0]
  r2: [0.030405591590739998, -0.030405591590739998, 0.0]
  r3: [-0.030405591590739998, -0.030405591590739998, 0.0]
  r4: [-0.030405591590739998, 0.030405591590739998, 0.0]
rotor_directions: [1, -1, 1, -1]
rI: [0, 0, 0]
c_Dx: 0.0
c_Dy: 0.0
c_Dz: 0.0
k_eta: 2.3e-08
k_m: 7.8e-10
k_d: 10.2506e-07
k_z: 7.553e-07
k_h: 0.0
k_flap: 0.0
tau_m: 0.072
rotor_speed_min: 0
rotor_speed_max: 2500
motor_noise_std: 0.0
k_w: 200
k_v: 10
kp_att: 310
kd_att: 57.0
