# windd daemon configuration (windd run --config FILE). Every key is shown with its default
# unless marked "required". Relative paths are relative to this file.
#
# As shipped it talks to the simulated vehicle on loopback:
#   windd sim tunnel-validation --link tcpin:127.0.0.1:5760 --out /tmp/sim &
#   windd run --config configs/windd.example.yaml
#   mavproxy.py --master udpin:127.0.0.1:14550        # or QGroundControl on UDP 14550

vehicle: vehicles/sim-m300.yaml     # required: the vehicle file (mass, rotors, thrust curve)
model: ../windd/data/sim-m300.npz   # calibrated model; default: the vehicle file's "model"

autopilot:
  # required. /dev/ttyACM0 or /dev/ttyAMA0,921600 (serial), udpin:0.0.0.0:14540,
  # udpout:HOST:PORT, tcp:HOST:PORT (SITL and `windd sim` listen on TCP 5760)
  url: tcp:127.0.0.1:5760
  baud: 921600                # serial only, when the URL gives none
  system_id: null             # the vehicle's MAVLink system id; null = learn from its HEARTBEAT
  component_id: null          # the autopilot's component id (commands go there); null = learn
  reconnect_min_s: 0.5        # first retry delay after the link fails; doubles up to ...
  reconnect_max_s: 10.0       # ... this (a link that is down is logged once per interval)
  silence_timeout_s: 5.0      # nothing received this long: reopen (tcp, serial)
  # signing:                  # MAVLink 2 signing (windd/service/signing.py); off when absent
  #   key_file: /etc/windd/signing.key   # 32 raw bytes, 64 hex digits or a passphrase; mode 0600
  #   allow_unsigned: false   # true: also accept unsigned frames from the autopilot
  #   timestamp_file: null    # null: $STATE_DIRECTORY/signing.timestamp, else KEY_FILE.timestamp
  #   link_id: 0

# Ground-station outputs (output only: what they send is read and discarded).
# udpout:HOST:PORT, udpbcast:255.255.255.255:14550, tcpin:0.0.0.0:5790 (TCP server, any
# number of clients). Every one gets WIND_COV and the companion's HEARTBEAT.
gcs:
  - udpout:127.0.0.1:14550

streams:                      # MAV_CMD_SET_MESSAGE_INTERVAL requests (Hz; 0 = do not ask)
  request: true               # false: use whatever the autopilot already streams
  attitude_hz: 50.0           # ATTITUDE
  imu_hz: 100.0               # HIGHRES_IMU (ArduPilot sends it only when asked)
  position_hz: 30.0           # LOCAL_POSITION_NED
  thrust_hz: 50.0             # ESC_TELEMETRY_x_TO_y (ArduPilot), ESC_STATUS (PX4), or
                              # SERVO_OUTPUT_RAW (thrust.source: pwm in the vehicle file)
  ack_timeout_s: 1.0          # the first request of a stream waits this long for its ACK
  retries: 3                  # unanswered rate requests of a flowing stream: retried this often
  retry_max_s: 0.5            # a stream that does not arrive is asked for until it does,
                              # backing off from 0.25 s to this (s) between requests

max_age:                      # an input older than this at a tick makes the estimate
  attitude_ms: 100.0          # invalid (WIND_COV then carries NaN)
  imu_ms: 100.0
  velocity_ms: 200.0
  thrust_ms: 250.0

output:
  wind_cov_hz: 10.0           # WIND_COV rate (a divisor of the vehicle's filter.rate_hz)
  to_autopilot: true          # also send WIND_COV to the autopilot (it forwards/logs it)
  wind: false                 # also send ArduPilot's WIND (168) for Mission Planner/MAVProxy
  external_wind_estimate: false  # MAV_CMD_EXTERNAL_WIND_ESTIMATE to the autopilot's EKF
  external_wind_hz: 1.0
  heartbeat_hz: 1.0           # HEARTBEAT as MAV_TYPE_ONBOARD_CONTROLLER, component 191

logging:
  level: info                 # debug, info, warning, error
  format: auto                # auto (console on a terminal, JSON lines otherwise), json, console
  counters_interval_s: 10.0   # messages in/dropped, ticks, overruns, invalid estimates
  rejections_per_s: 5.0       # a kind of rejected frame at this rate is warned about at once
  rejection_warn_interval_s: 30.0  # ... at most once per kind in this many seconds

debug:
  stall_on_sigusr2_s: 0.0     # test hook: > 0 makes SIGUSR2 block the event loop this long
                              # (tests the systemd watchdog); keep 0 on a vehicle

# Local control socket for `windd trim` and `windd trim status` (a Unix socket, mode 0600;
# the systemd unit provides /run/windd). null: no socket.
control_socket: null          # e.g. /run/windd/control.sock

bias_trim:                    # online trim of the zero-airspeed force bias (issue 8), off by
  enabled: false              # default. Mark a still-air hover: `windd trim start` ...
  min_duration_s: 10.0        # ... hover at least this long after settle_s, `windd trim finish`
  settle_s: 3.0               # (or MAV_CMD_USER_1 to component 191: param1 1 start, 0 finish,
  max_speed_m_s: 0.3          # -1 revert). Refused: ground speed above max_speed_m_s, force
  max_force_sd_n: 0.5         # SD above max_force_sd_n (gusts), |trim| beyond bound_n (x, y
  bound_n: null               # map frame; z; N: recalibrate instead; null: 5 SDs of the
                              # vehicle file's offset prior, at least [1.0, 1.0, 2.5]). Each
  command: 31010              # trim is measured against the calibrated model; revert goes
                              # back to it.
