# Trajectory 4 of AFAL-TR-75-66 §2.4 (Fig. 2.4-1, Tables 2.4-1a and 2.4-1b): 30 s on a
# constant northeast heading. Table 2.4-1a: longitude -72 deg, latitude 30 deg,
# altitude 0 ft, V_T 0 ft/s, heading π/4, pitch 0, roll 0. Table 2.4-1b, by time:
#   0-2 s     at rest
#   2-7.5 s   V̇_T = 120 ft/s² (the "4g linear acceleration" to 660 ft/s)
#   7.5-11 s  660 ft/s, level
#   11-15 s   θ̇ = π/16 rad/s: the pull-up to 45 deg (π/4)
#   15-21 s   the 6-s climb at θ = π/4, V_T held at 660 ft/s
#   21-25 s   θ̇ = -π/16 rad/s: the turn down to level flight
#   25-30 s   level, unaccelerated
# The flight path follows the pitch (V_H = V_T cos θ, ḣ = V_T sin θ, Eqs. 2.4-1, 2.4-2),
# as this program's kinematics do. π/16 rad/s = 11.25 deg/s.
name: trajectory_4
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
    - {duration: "2 s"}                                          # 0-2 s
    - {duration: "5.5 s", acceleration: "120 ft/s^2"}            # 2-7.5 s, to 660 ft/s
    - {duration: "3.5 s"}                                        # 7.5-11 s
    - {duration: "4 s", pitch_rate: "11.25 deg/s"}               # 11-15 s, pull-up to 45 deg
    - {duration: "6 s"}                                          # 15-21 s, climb
    - {duration: "4 s", pitch_rate: "-11.25 deg/s"}              # 21-25 s, back to level
    - {duration: "5 s"}                                          # 25-30 s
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
