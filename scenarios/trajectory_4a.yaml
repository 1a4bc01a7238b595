# Trajectory 4a of AFAL-TR-75-66 §2.4 (Table 2.4-2): Trajectory 4 (same initial values,
# Table 2.4-1a; same speed and pitch history, Table 2.4-1b) with "a 1.2 second roll
# through an angle of 140 deg near the completion of the pull-up ... and a 1.2 second
# roll of -140 deg at the beginning of the leveling maneuver".
# Table 2.4-2 by time (φ̈ in deg/s², φ̇ in deg/s):
#   14.0-14.5  φ̈ = 400        φ̇ 0 -> 200, φ 0 -> 50 deg
#   14.5-14.7  φ̇ = 200        φ 50 -> 90
#   14.7-15.0  φ̈ = -400       φ̇ 200 -> 80, φ 90 -> 132
#   15.0-15.2  φ̈ = -400 (*)   φ̇ 80 -> 0, φ 132 -> 140;  the pull-up ends at 15.0 s
#   15.2-20.8  φ = 140 deg held
#   20.8-21.0  φ̈ = -400       φ̇ 0 -> -80, φ 140 -> 132
#   21.0-21.3  φ̈ = -400 (*)   φ̇ -80 -> -200, φ 132 -> 90; the turn down starts at 21.0 s
#   21.3-21.5  φ̇ = -200       φ 90 -> 50
#   21.5-22.0  φ̈ = 400        φ̇ -200 -> 0, φ 50 -> 0
# (*) Assumed: the OCR reads "-100" in these two cells; -400 deg/s² is the only value
# that brings φ̇ to 0 at 15.2 s and 21.5 s and the roll to exactly 140 deg and back, as the
# text says. Also assumed: the pitch rate π/16 rad/s (11.25 deg/s) continues through the
# first roll to 15.0 s and -π/16 through the second from 21.0 s, as the table's columns give.
name: trajectory_4a
model: exact                                 # micron45 is stationary only and refuses a trajectory
instruments: ../models/mesg_nominal.yaml     # MESG 1 and 2: 0.0100 deg/hr, 0.100 mrad (Table 2.2-1)
earth: sphere
rsa:                                         # spin axes in L at t0, as in the laboratory case (Eq. 3.3-7)
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
trajectory:
  start: {latitude: "30 deg", longitude: "-72 deg", altitude: "0 ft", speed: "0 ft/s",
          heading: "45 deg", pitch: "0 deg", roll: "0 deg"}
  segments:
    - {duration: "2 s"}                                                              # 0-2
    - {duration: "5.5 s", acceleration: "120 ft/s^2"}                                # 2-7.5, to 660 ft/s
    - {duration: "3.5 s"}                                                            # 7.5-11
    - {duration: "3 s", pitch_rate: "11.25 deg/s"}                                   # 11-14, pull-up
    - {duration: "0.5 s", pitch_rate: "11.25 deg/s", roll_acceleration: "400 deg/s^2"}   # 14-14.5
    - {duration: "0.2 s", pitch_rate: "11.25 deg/s", roll_rate: "200 deg/s"}         # 14.5-14.7
    - {duration: "0.3 s", pitch_rate: "11.25 deg/s", roll_acceleration: "-400 deg/s^2"}  # 14.7-15.0
    - {duration: "0.2 s", roll_acceleration: "-400 deg/s^2"}                         # 15.0-15.2, at 45 deg
    - {duration: "5.6 s", roll_rate: "0 deg/s"}                                      # 15.2-20.8, climb at 140 deg roll
    - {duration: "0.2 s", roll_acceleration: "-400 deg/s^2"}                         # 20.8-21.0
    - {duration: "0.3 s", pitch_rate: "-11.25 deg/s", roll_acceleration: "-400 deg/s^2"} # 21.0-21.3
    - {duration: "0.2 s", pitch_rate: "-11.25 deg/s", roll_rate: "-200 deg/s"}       # 21.3-21.5
    - {duration: "0.5 s", pitch_rate: "-11.25 deg/s", roll_acceleration: "400 deg/s^2"}  # 21.5-22.0
    - {duration: "3 s", pitch_rate: "-11.25 deg/s", roll_rate: "0 deg/s"}            # 22-25, back to level
    - {duration: "5 s"}                                                              # 25-30
time:
  step: "0.1 s"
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
