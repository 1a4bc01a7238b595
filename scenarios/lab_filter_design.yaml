# Filter design on the laboratory case (docs/filter_design.md): the navigator of
# scenarios/lab_anaheim.yaml, stationary at Anaheim for 12 hr, gets a position fix every hour
# (30 m N and E, 50 m down), and a 12-state Kalman filter processes them: the nine
# navigation errors plus the case-fixed bias drift of MESG 1 (in L), with added process noise
# on psi and dv to cover what it leaves out (the ARO terms, the accelerometer errors, the
# Markov drifts, the altimeter bias). `micron-cov filter` propagates the truth (all 45 states,
# every source) beside this filter and prints what the filter believes against its true error.
name: lab_filter_design
model: micron45
instruments: ../models/mesg_nominal.yaml     # MESG 1 and 2: 0.0100 deg/hr, 0.100 mrad
site:
  latitude: "33.835 deg"                     # Anaheim
# constants: defaults of docs/model.md §1 (R = 6378137 m, g = 9.80665 m/s^2, Ω = 7.292115e-5 rad/s)
attitude:                                    # Eq. (3.3-8) as printed; orthonormalised on load
  C_ML: [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]]
rsa:                                         # Eq. (3.3-7), in L
  gamma1: [0, 0, -1]                         # primary spin axis up
  gamma2: [1, 0, 0]                          # secondary spin axis north
time:
  duration: "12 hr"
  step: "60 s"
vertical_channel:                            # Appendix A
  tau: "100 s"
  zeta: 0.7
errors:                                      # 1 sigma; MESG bias drift and ARO from the instrument file
  initial:
    psi:      ["20 arcsec", "20 arcsec", "3 arcmin"]   # L: level axes after alignment, azimuth 3 arcmin
    velocity: ["0.1 ft/s", "0.1 ft/s", "0.1 ft/s"]     # L: initial velocity uncertainty
    position: ["100 ft", "100 ft", "50 ft"]            # L: surveyed site, altitude 50 ft
  mass_unbalance:
    coefficient: "0.1 deg/hr/g"              # P_g, deterministic: a moderate axial mass unbalance
    error: "0.001 deg/hr/g"                  # δP_g: calibrated to 1 % of P_g
  random_drift:                              # L frame, first-order Markov
    sigma: "0.002 deg/hr"                    # all three axes
    correlation_time: "1 hr"
  accelerometer:
    bias: "50 ug"                            # M, all three axes: moderate-accuracy accelerometers
    scale_factor: "100 ppm"                  # M, all three axes
    random:
      sigma: "10 ug"                         # M, all three axes, first-order Markov
      correlation_time: "10 min"             # one value for all axes (docs/model.md R6)
  altimeter:
    bias: "50 ft"                            # reference altitude of the damped vertical channel (Appendix A)
measurements:
  - type: position                           # an hourly position fix
    sigma: ["30 m", "30 m", "50 m"]          # N, E, D
    every: "1 hr"
filter:                                      # the filter model: truth rows and columns of these states
  states: [navigation, drift_B1_N, drift_B1_E, drift_B1_D]   # 9 + 3 gyro-bias states
  process_noise:                             # white noise added on filter states: sigma grows per `per`
    psi_N: {sigma: "3 arcsec", per: "1 hr"}
    psi_E: {sigma: "3 arcsec", per: "1 hr"}
    psi_D: {sigma: "30 arcsec", per: "1 hr"}
    dv_N: {sigma: "0.3 ft/s", per: "1 hr"}
    dv_E: {sigma: "0.3 ft/s", per: "1 hr"}
