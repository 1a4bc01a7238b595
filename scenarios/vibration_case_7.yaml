# MCSP vibration study (AFAL-TR-75-66 §2.3), Table 2.3-1 row 'Case 7': 20 Hz, max a_n 3.00 g, TLF 64 Hz.
# Assumed (the report does not state them): the laboratory of lab_anaheim.yaml (Anaheim, case
# mount of Eq. 3.3-8, spin axes of Eq. 3.3-7) as the base at rest; nominal MESG residual errors
# (models/mesg_nominal.yaml, "nominal residual error parameters", §2.3) and the accelerometer,
# mass-unbalance and random-drift levels of mesg_nominal.yaml; perfect initial alignment (no
# initial psi, velocity or position error, as the §2.2 runs assume); FLF 64 Hz and SLF 16 Hz
# (§2.3: "64 times per second", "16 times per second").
# Pendulum: pivot axis x of the base (north), arm z (hanging down, the case below the pivot), so
# the case swings east-west and tilts about north; beta_max = k/omega_p^2, k = 1 s^-2
# (Eq. 2.3-2), and the moment arm from a_n,max = LMA omega_p^2 beta_max (Eq. 2.3-1):
# LMA = 29.42 m, beta_max = 6.333e-05 rad.
# A direct-simulation scenario: run it with `micron-cov simulate` (docs/mcsp.md, "Vibration").
name: vibration_case_7
model: micron45
instruments: ../models/mesg_nominal.yaml
site:
  latitude: "33.835 deg"                     # Anaheim
attitude:                                    # Eq. (3.3-8) as printed; orthonormalised on load
  C_ML: [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]]
rsa:                                         # Eq. (3.3-7), in L
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
time:
  duration: "30 s"                           # "the 30 seconds of vibration"
  step: "0.0625 s"                           # every slow-loop step, for the maxima of Table 2.3-2
vertical_channel:
  tau: "100 s"
  zeta: 0.7
errors:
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
simulation:
  tlf: "64 Hz"                            # Table 2.3-1, TLF column
  flf: "64 Hz"
  slf: "16 Hz"
  vibration:                                 # Table 2.3-1, case 7
    frequency: "20 Hz"
    max_normal_acceleration: "3.00 g"
    axis: x                                  # pivot axis in the base frame (north at the lab)
    arm: z                                   # arm hanging down
