# The 5-min turn of the MESG variation studies, AFAL-TR-75-66 §2.2 and Fig. 2.2-1:
# "The aircraft speed for this 5 min, constant altitude (24,000 ft) trajectory is
# 600 ft/sec. During the turn, the heading rate is 0.75 deg/sec."
# Assumed where the OCR text gives no number (Fig. 2.2-1 itself is not legible): the
# start of Trajectory 4 (Table 2.4-1a: 30 deg N, 72 deg W, heading northeast), a
# 90-deg right turn (120 s at 0.75 deg/s) after 1 min of straight flight, and a
# coordinated bank of 13.75 deg (tan φ = V ψ̇ / g at 600 ft/s), rolled in and out in 2 s.
# The report set the initial navigation errors to zero for this study; here they are
# the laboratory case's (remove errors.initial to reproduce the report's choice).
name: turn_5min
model: exact                                 # micron45 is stationary only and refuses a trajectory
instruments: ../models/mesg_nominal.yaml     # MESG 1 and 2: 0.0100 deg/hr, 0.100 mrad (Table 2.2-1)
earth: sphere
# mount: the case along the body axes (identity, the default)
rsa:                                         # spin axes in L at t0, as in the laboratory case (Eq. 3.3-7)
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
trajectory:
  start:
    latitude: "30 deg"
    longitude: "-72 deg"
    altitude: "24000 ft"
    speed: "600 ft/s"
    heading: "45 deg"
    pitch: "0 deg"
    roll: "0 deg"
  segments:
    - {duration: "60 s"}                                         # straight and level
    - {duration: "2 s", roll_rate: "6.875 deg/s"}                # roll in to 13.75 deg
    - {duration: "120 s", heading_rate: "0.75 deg/s", roll_rate: "0 deg/s"}   # the turn: 90 deg
    - {duration: "2 s", roll_rate: "-6.875 deg/s"}               # roll out
    - {duration: "116 s", roll_rate: "0 deg/s"}                  # straight and level to 5 min
time:
  step: "1 s"
vertical_channel:                            # Appendix A, as in the laboratory case
  tau: "100 s"
  zeta: 0.7
errors:                                      # 1 sigma: the laboratory case's levels (scenarios/lab_anaheim.yaml)
  initial:
    psi:      ["20 arcsec", "20 arcsec", "3 arcmin"]   # L
    velocity: ["0.1 ft/s", "0.1 ft/s", "0.1 ft/s"]     # L
    position: ["100 ft", "100 ft", "50 ft"]            # L
  mass_unbalance:
    coefficient: "0.1 deg/hr/g"              # P_g, deterministic
    error: "0.001 deg/hr/g"                  # δP_g
  random_drift:                              # L frame, first-order Markov
    sigma: "0.002 deg/hr"
    correlation_time: "1 hr"
  accelerometer:                             # M frame
    bias: "50 ug"
    scale_factor: "100 ppm"
    random:
      sigma: "10 ug"
      correlation_time: "10 min"
  altimeter:
    bias: "50 ft"
