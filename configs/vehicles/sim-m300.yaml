# The simulator's M300-like quadrotor with the under-slung wind barrel (windd sim --airframe m300).
# What a user would know about the vehicle: its mass on a scale, the rotor count, the
# thrust-stand curve of the paper (Eq. 2) and a PWM curve fitted assuming RPM ∝ throttle.
# The simulator's hidden truth (per-rotor thrust errors, drag, inertia, ...) is not here.
name: sim-m300
mass_kg: 6.5
rotors: 4
thrust:
  source: rpm
  rpm:
    rpm_max: 9551.1           # Ω = RPM / rpm_max = RPM × 1.047e-4
    coefficients_n: [0.01315, 11.34, 207.0]
  pwm:
    pwm_min_us: 1100
    pwm_max_us: 1950
    coefficients_n: [0.01315, 4.7628, 36.5148]
observer:
  gain_kg_s: [13.0, 13.0, 13.0]   # time constant m/k ≈ 0.5 s
# Its IMU is a thermally calibrated, warmed-up one: the accelerometer repeats to about
# 1.5 mg from flight to flight (windd's default, 4 mg, is for an IMU nobody measured).
uncertainty:
  accel_repeat_m_s2: 0.015
