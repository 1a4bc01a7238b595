# The laboratory navigator of lab_anaheim.yaml aligned before its 12-hour run
# (docs/alignment.md): a 1-hour stationary alignment at Anaheim, in the same
# attitude, with zero-velocity updates every 10 s; the navigation run then starts
# from the alignment's final covariance (errors.initial: from_alignment) instead
# of typed sigmas.
#
# Where the numbers come from: AFAL-TR-75-66 §3.1 (the initial N-frame spin-axis
# estimates are determined by the MICRON alignment procedure) and §4.2.2 (the
# N57A's measured initial azimuth error, 6.1 min 1 sigma against a 4 min target).
# The instruments are lab_anaheim.yaml's (nominal MESGs, 50 ug accelerometer
# biases); the update sigma (1 mm/s) and interval (10 s) are stated, plausible
# values for a laboratory at rest. `micron-cov align scenarios/lab_alignment.yaml`
# prints what our model predicts for these levels (docs/alignment.md: 2.4 arcmin
# azimuth after 1 hour, inside the 4 min target).
name: lab_alignment
model: micron45
instruments: ../models/mesg_nominal.yaml     # MESG 1 and 2: 0.0100 deg/hr, 0.100 mrad
site:
  latitude: "33.835 deg"                     # Anaheim
attitude:                                    # Eq. (3.3-8) as printed; orthonormalised on load
  C_ML: [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]]
rsa:                                         # Eq. (3.3-7), in L
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
time:
  duration: "12 hr"
  step: "60 s"
vertical_channel:
  tau: "100 s"
  zeta: 0.7
alignment:
  duration: "1 hr"
  zero_velocity:
    sigma: "1 mm/s"                          # N, E, D: the laboratory at rest
    every: "10 s"                            # also the alignment's propagation step
  initial:                                   # after coarse levelling; the linear model needs small angles
    psi: ["1 deg", "1 deg", "1 deg"]         # L: a fine-alignment start (not the tens of degrees of coarse)
    velocity: "0.1 ft/s"
    position: ["100 ft", "100 ft", "50 ft"]  # surveyed site
  output_step: "60 s"
errors:                                      # lab_anaheim.yaml's, the initial errors from the alignment
  initial: from_alignment
  mass_unbalance:
    coefficient: "0.1 deg/hr/g"
    error: "0.001 deg/hr/g"
  random_drift:
    sigma: "0.002 deg/hr"
    correlation_time: "1 hr"
  accelerometer:
    bias: "50 ug"
    scale_factor: "100 ppm"
    random:
      sigma: "10 ug"
      correlation_time: "10 min"
  altimeter:
    bias: "50 ft"
