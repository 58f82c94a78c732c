# The simulator's small (~1.5 kg, 10-inch) quadrotor without barrel (windd sim --airframe small).
# Estimator-facing description only; the simulator's hidden truth is not here.
name: sim-small
mass_kg: 1.5
rotors: 4
thrust:
  source: rpm
  rpm:
    rpm_max: 12000.0
    coefficients_n: [0.005, 0.6, 15.6]
  pwm:
    pwm_min_us: 1000
    pwm_max_us: 2000
    coefficients_n: [0.005, 0.6, 15.6]
observer:
  gain_kg_s: [3.0, 3.0, 3.0]   # time constant m/k ≈ 0.5 s
# Its IMU is a thermally calibrated, warmed-up one: the accelerometer repeats to about
# 1.5 mg from flight to flight (windd's default, 4 mg, is for an IMU nobody measured).
uncertainty:
  accel_repeat_m_s2: 0.015
