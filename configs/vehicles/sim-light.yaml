# The simulator's light (~2.6 kg) lab quadrotor: 0.35 m half-diagonal X frame, 10-inch props,
# no barrel (windd sim --airframe light). What a user would know about the vehicle: its mass
# on a scale, the rotor count, a thrust-stand curve of one motor and propeller, and a PWM
# curve fitted assuming RPM ∝ throttle. The simulator's hidden truth is not here.
name: sim-light
mass_kg: 2.6
rotors: 4
thrust:
  source: rpm
  rpm:
    rpm_max: 10500.0
    coefficients_n: [0.004, 0.25, 17.0]
  pwm:
    pwm_min_us: 1000
    pwm_max_us: 2000
    coefficients_n: [0.004, 0.25, 17.0]
observer:
  gain_kg_s: [5.2, 5.2, 5.2]   # time constant m/k = 0.5 s
# Its IMU is a thermally calibrated, warmed-up one: the accelerometer repeats to about
# 1.5 mg from flight to flight (windd's default, 4 mg, is for an IMU nobody measured).
uncertainty:
  accel_repeat_m_s2: 0.015
