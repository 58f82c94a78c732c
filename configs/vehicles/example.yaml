# Example vehicle file: every key windd reads, with its unit and default.
# Copy it, fill in your airframe, and check it with:
#   windd check-config --vehicle my-vehicle.yaml
# A key that is not listed here is refused, as is a value of the wrong type or range
# (the error names the key's full path; exit code 78).

# Free-text name, written into calibrated models; a model made for another name is refused.
name: example-quad

# Take-off mass (kg), everything included. Mass enters the force balance directly: an error
# of 1 % in mass is a force error of about 0.1 N per m/s² of acceleration.
mass_kg: 2.4

# Number of rotors whose thrust is summed (the thrust input must report this many values).
rotors: 4

thrust:
  # Which input gives thrust:
  #   rpm    — per-rotor RPM from ESC telemetry (ESC_TELEMETRY_1_TO_4, ESC_STATUS): best
  #   pwm    — per-rotor PWM from SERVO_OUTPUT_RAW through the pwm curve: when no ESC RPM
  #   thrust — a total thrust in N reported directly (logs from tools that estimate it)
  source: rpm

  # Per-rotor static thrust curve (a thrust stand, or the propeller maker's data):
  #   T_i = c0 + c1 Ω + c2 Ω² + ...  (N),  Ω = RPM / rpm_max
  # Give exactly one of rpm_max or omega_per_rpm (Ω = RPM × omega_per_rpm).
  rpm:
    coefficients_n: [0.0, 0.8, 14.5]   # ascending powers, 1 to 6 numbers, N
    rpm_max: 11000                     # RPM at Ω = 1

  # PWM → per-rotor thrust (used when source is pwm):
  #   T_i = c0 + c1 t + c2 t² + ...  (N),  t = (PWM − pwm_min_us) / (pwm_max_us − pwm_min_us)
  # t is clipped to [0, 1].
  pwm:
    coefficients_n: [0.0, 2.0, 9.5]
    pwm_min_us: 1100                  # µs, 500..2500 (default 1000)
    pwm_max_us: 1940                  # µs, > pwm_min_us (default 2000)

observer:
  # Disturbance-observer gain per axis, K = diag(kx, ky, kz) in kg/s. Each axis low-passes
  # the external force with time constant mass / k. Must satisfy k ≤ mass × rate_hz.
  # Leave it out to use time_constant_s on every axis.
  gain_kg_s: [4.8, 4.8, 4.8]
  # Time constant (s) used when gain_kg_s is absent (default 0.5).
  time_constant_s: 0.5
  # How the horizontal force is measured: thrust-free (default) leaves out the body-z part,
  # the only one the thrust model enters, so thrust-curve error (propeller inflow, air
  # density) does not tilt into the horizontal wind in dynamic flight; full is the paper's
  # R (m a_imu + u_f e3). A model is calibrated with one and refuses the other.
  horizontal_input: thrust-free

filter:
  # Estimator tick rate, Hz (default 50). The observer's step is 1 / rate_hz.
  rate_hz: 50
  # Dynamic filter schedule: time constant (s) at each horizontal airspeed (m/s), linear in
  # between and held beyond the ends. Speeds strictly increasing; as many taus as speeds.
  schedule_speed_m_s: [0.0, 2.0, 5.0, 10.0]
  schedule_tau_s: [2.0, 1.2, 0.6, 0.3]
  # true: the velocity in the wind triangle goes through the same filter dynamics as the
  # force (no spurious wind while accelerating); false: the paper's form (default true).
  lag_matching: true
  # Horizontal force-to-wind form: model (what calibration chose: hybrid, or scalar where
  # its CV error is lower), hybrid, vector, or scalar.
  form: model
  # Seconds after a (re)start before an estimate counts as valid (default 2).
  warmup_s: 2.0
  # A gap (s) between usable samples longer than this restarts the estimator (default 0.5).
  max_gap_s: 0.5

limits:
  # Physical bounds. Telemetry beyond them is refused as corrupt or spoofed (counted as
  # out_of_range); a wind beyond them is never valid (NaN in WIND_COV).
  # |specific force| (HIGHRES_IMU), m/s²: thrust / mass + aerodynamic force / mass — 1 g in
  # hover, at most the thrust-to-weight ratio in flight (default 50, about 5 g).
  accel_max_m_s2: 50
  # |body x|, |body y| and downward (+z) specific force, m/s²: thrust pulls along −z, so
  # these carry only drag and vibration (default 25).
  accel_xy_max_m_s2: 25
  # |ground velocity| (LOCAL_POSITION_NED), m/s (default 30).
  speed_max_m_s: 30
  # Rotor speed accepted up to thrust.rpm.rpm_max × rpm_margin (default 1.25).
  rpm_margin: 1.25
  # PWM accepted up to this share of (pwm_max_us − pwm_min_us) beyond either end; 0 (output
  # off) always (default 0.25).
  pwm_margin: 0.25
  # A valid wind estimate is at most this fast horizontally / vertically, m/s (40, 10).
  wind_h_max_m_s: 40
  wind_v_max_m_s: 10

uncertainty:
  # What no calibration learns, for an honest σ (defaults shown). The force offset's
  # flight-to-flight repeatability: accelerometer (m/s² per axis), thrust curve (share of
  # hover thrust), the attitude estimate's level (deg) and its wander within a flight.
  # 0.04 (4 mg) is for an IMU whose repeatability nobody measured; say 0.015 for a
  # thermally calibrated, warmed-up one. Too tight a value is the costly mistake: σ then
  # trusts an offset prior the IMU does not keep (docs/trim.md). Thrust follows air
  # density (1 % per 3 K or 10 hPa): 0.005 is for flights in the calibration's air; say
  # 0.02-0.03 for other days and sites, or trim the vertical in still air before flying.
  accel_repeat_m_s2: 0.04
  thrust_repeat: 0.005
  level_error_deg: 0.2
  level_wander_deg: 0.15
  # The heading estimate's repeatability (deg): 1.0 for a calibrated compass away from
  # steel and power lines; more where it is disturbed, ~0.1 for a dual-antenna GNSS or
  # motion-capture heading. σ_h grows by the airspeed times √2 this angle.
  heading_repeat_deg: 1.0

# The calibrated model (from windd calibrate), relative to this file. Without one, windd
# reports the observer's force but no wind (every estimate invalid, NaN in WIND_COV).
model: null
