# The N57A van test of scenarios/van_triangle.yaml (AFAL-TR-75-66 §4.1), aided as the report
# recommends for the van runs (§4.1, §5): "Implementing an altimeter and an active vertical
# channel" and "Providing a velocity reference against which to evaluate N57A performance while
# the van is in motion". Everything down to the errors block is van_triangle.yaml unchanged.
#
# The report gives no accuracy for either aid, so these are assumed (docs/aided.md):
# - the altimeter read as a measurement every 10 s, 10 ft 1σ of white reading noise (a
#   barometric altimeter over a level course), beside its bias errors.altimeter.bias; the
#   measurement replaces the damping loop of Appendix A (vertical_channel.damping defaults to
#   none with an altitude measurement: the pure inertial channel, held by the updates);
# - a horizontal velocity reference in the van (a fifth wheel or a doppler unit), 0.1 ft/s 1σ
#   per axis, every 10 s: the level of errors.initial.velocity.
name: van_triangle_aided
model: exact                                 # micron45 is stationary only and refuses a trajectory
instruments: ../models/mesg_nominal.yaml     # MESG 1 and 2: 0.0100 deg/hr, 0.100 mrad (Table 2.2-1)
earth: wgs84
# mount: the case along the van's axes (identity, the default)
rsa:                                         # spin axes in L at t0, as in the laboratory case (Eq. 3.3-7)
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
trajectory:
  start: {latitude: "33.835 deg", longitude: "-117.91 deg", altitude: "0 ft", speed: "0 m/s",
          heading: "0 deg", pitch: "0 deg", roll: "0 deg"}
  segments:                                  # 4 laps of 3 legs of 1200 s each: 4 hr
    - {duration: "10 s", acceleration: "2 m/s^2"}         # drive off, 0 to 20 m/s
    - {duration: "1170 s"}                                # lap 1, leg 1
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 1, leg 2
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 1, leg 3
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 2, leg 1
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 2, leg 2
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 2, leg 3
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 3, leg 1
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 3, leg 2
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 3, leg 3
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 4, leg 1
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1180 s"}                                # lap 4, leg 2
    - {duration: "20 s", heading_rate: "6 deg/s"}         # corner: 120 deg right
    - {duration: "1170 s"}                                # lap 4, leg 3
    - {duration: "10 s", acceleration: "-2 m/s^2"}        # stop
    - {duration: "20 s"}                                  # parked
time:
  step: "1 s"
  output_step: "60 s"
vertical_channel:                            # tau, zeta unused: undamped, the altitude updates replace the loop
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
measurements:                                # docs/scenario.md, "measurements"
  - type: altitude                           # indicated minus altimeter altitude
    sigma: "10 ft"                           # assumed: white reading noise of the altimeter
    every: "10 s"
  - type: velocity                           # the van's velocity reference
    axes: horizontal                         # N, E
    sigma: "0.1 ft/s"                        # assumed, per axis
    every: "10 s"
