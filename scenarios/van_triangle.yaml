# The N57A van test of AFAL-TR-75-66 Chapter 4 (§4.1, the Test Plan: "Perform 4-hr
# navigation runs using both triangular and constant heading courses"; Table 4.2-1:
# 17 moving van runs): a 4-h triangular course from Anaheim.
# Assumed (the report gives no course): a level equilateral triangle driven clockwise
# four times at 20 m/s (about 45 mph), legs of 20 min (24 km), 120-deg corners taken
# in 20 s (6 deg/s); the van drives off from rest in 10 s and stops in 10 s at the end;
# no body roll or pitch. Start 33.835 N (the laboratory's latitude), 117.91 W, 0 ft,
# heading north.
name: van_triangle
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
