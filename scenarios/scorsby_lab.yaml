# The N57A Scorsby test of AFAL-TR-75-66 Chapter 4 (§4.1, the Test Plan: "Four-hr
# navigation under Scorsby motion"; §4.2.1 and Table 4.2-1: four such runs): the
# laboratory case at Anaheim (latitude 33.835 deg, the case mounted on the table as
# C_ML of Eq. 3.3-8) on a Scorsby table for 4 h.
# Assumed (the report gives no table parameters): roll and pitch ±10 deg with a 10-s
# period, 90 deg apart in phase (the table top's normal traces a cone), yaw ±5 deg with
# a 20-s period. Longitude and altitude 0 (they do not enter the error equations at rest).
name: scorsby_lab
model: exact                                 # micron45 is stationary only and refuses a trajectory
instruments: ../models/mesg_nominal.yaml     # MESG 1 and 2: 0.0100 deg/hr, 0.100 mrad (Table 2.2-1)
earth: sphere
mount:                                       # the case in the body (the table top): the laboratory
  C_MB: [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]]   # C_ML of Eq. (3.3-8); orthonormalised on load
rsa:                                         # spin axes in L at t0, as in the laboratory case (Eq. 3.3-7)
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
trajectory:
  scorsby:
    latitude: "33.835 deg"                   # Anaheim, as the laboratory case
    roll:  {amplitude: "10 deg", period: "10 s", phase: "0 deg"}
    pitch: {amplitude: "10 deg", period: "10 s", phase: "90 deg"}
    yaw:   {amplitude: "5 deg", period: "20 s", phase: "0 deg"}
    duration: "4 hr"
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
