# A 4-h cross-country flight: take-off from Los Angeles (33.9425 N, 118.408 W, 38 m,
# runway heading 250 deg), a climbing 180-deg left turn onto 070 deg, a climb to about
# 11 100 m (36 600 ft), cruise at 241 m/s with two course changes (to 090 and 060 deg,
# each with a 20-deg bank rolled in and out at 5 deg/s), a 3-deg descent, an approach
# and landing near 42.8 N, 84.5 W (about 48 m above the WGS 84 ellipsoid), and a stop.
# AFAL-TR-75-66 gives no such profile: the report's Chapter 4 expects larger errors in
# flight than in the lab and van tests ("the high acceleration and velocity environments
# of an aircraft", §4.3), which the N57A flight tests were to measure. Every number here
# is assumed: a plausible transport-aircraft profile for studying the same error levels
# as the laboratory case in flight. Speeds are exact sums of the segments' accelerations
# (0 -> 80 -> 84 -> 114 -> ... -> 241 m/s, back to 0 at the end).
name: flight_4h
model: exact                                 # micron45 is stationary only and refuses a trajectory
instruments: ../models/mesg_nominal.yaml     # MESG 1 and 2: 0.0100 deg/hr, 0.100 mrad (Table 2.2-1)
earth: wgs84
# mount: the case along the body axes (identity, the default)
rsa:                                         # spin axes in L at t0, as in the laboratory case (Eq. 3.3-7)
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
trajectory:
  start: {latitude: "33.9425 deg", longitude: "-118.408 deg", altitude: "38 m", speed: "0 m/s",
          heading: "250 deg", pitch: "0 deg", roll: "0 deg"}
  segments:
    - {duration: "10 s"}                                                                # brakes on at the runway threshold
    - {duration: "32 s", acceleration: "2.5 m/s^2"}                                     # take-off roll, 0 to 80 m/s
    - {duration: "4 s", acceleration: "1 m/s^2", pitch_rate: "2 deg/s"}                 # rotate to 8 deg nose up
    - {duration: "60 s", acceleration: "0.5 m/s^2"}                                     # initial climb
    - {duration: "4 s", acceleration: "0.5 m/s^2", pitch_rate: "-1 deg/s"}              # pitch down to 4 deg
    - {duration: "5 s", acceleration: "0.5 m/s^2", roll_rate: "-5 deg/s"}               # roll left to -25 deg
    - {duration: "120 s", acceleration: "0.5 m/s^2", heading_rate: "-1.5 deg/s", roll_rate: "0 deg/s"}  # climbing left turn of 180 deg, heading 250 to 070 deg
    - {duration: "5 s", acceleration: "0.5 m/s^2", roll_rate: "5 deg/s"}                # roll out
    - {duration: "600 s", acceleration: "0.1 m/s^2", roll_rate: "0 deg/s"}              # climb to cruise altitude
    - {duration: "4 s", pitch_rate: "-1 deg/s"}                                         # level off
    - {duration: "3000 s"}                                                              # cruise
    - {duration: "4 s", roll_rate: "5 deg/s"}                                           # roll right to 20 deg
    - {duration: "20 s", heading_rate: "1 deg/s", roll_rate: "0 deg/s"}                 # turn right 20 deg, onto 090 deg
    - {duration: "4 s", roll_rate: "-5 deg/s"}                                          # roll out
    - {duration: "4000 s", roll_rate: "0 deg/s"}                                        # cruise
    - {duration: "4 s", roll_rate: "-5 deg/s"}                                          # roll left to -20 deg
    - {duration: "30 s", heading_rate: "-1 deg/s", roll_rate: "0 deg/s"}                # turn left 30 deg, onto 060 deg
    - {duration: "4 s", roll_rate: "5 deg/s"}                                           # roll out
    - {duration: "4827.5 s", roll_rate: "0 deg/s"}                                      # cruise
    - {duration: "3 s", pitch_rate: "-1 deg/s"}                                         # pitch down to -3 deg
    - {duration: "1000 s", acceleration: "-0.1 m/s^2"}                                  # descent, 241 to 141 m/s
    - {duration: "3 s", pitch_rate: "1 deg/s"}                                          # level off
    - {duration: "300 s", acceleration: "-0.2 m/s^2"}                                   # approach, 141 to 81 m/s
    - {duration: "3 s", pitch_rate: "-1 deg/s"}                                         # onto the 3 deg glide slope
    - {duration: "250 s"}                                                               # final approach
    - {duration: "3 s", pitch_rate: "1 deg/s"}                                          # flare
    - {duration: "40.5 s", acceleration: "-2 m/s^2"}                                    # landing roll, 81 m/s to rest
    - {duration: "60 s"}                                                                # parked
time:
  step: "1 s"
  output_step: "60 s"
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
