# The laboratory case of scenarios/lab_anaheim.yaml (AFAL-TR-75-66 §3.3.3, docs/model.md §5),
# aided by a position fix every hour (docs/aided.md). Everything down to the errors block is
# lab_anaheim.yaml unchanged: a stationary MICRON at Anaheim, nominal MESGs (Table 2.2-1) and the
# stated error levels of a moderate-accuracy navigator.
#
# The fixes: the navigator sits on the surveyed laboratory site, so a fix is the site's survey
# compared with the indicated position; its 1σ is the survey uncertainty that lab_anaheim.yaml
# already states for the initial position (100 ft north and east, 50 ft in altitude). One fix an
# hour bounds the Schuler growth between fixes (the closed form of a periodically reset error,
# docs/aided.md).
name: lab_position_fixes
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
measurements:                                # docs/scenario.md, "measurements"
  - type: position                           # the surveyed site against the indicated position
    sigma: ["100 ft", "100 ft", "50 ft"]     # N, E, D: the survey's 1σ (errors.initial.position above)
    every: "1 hr"                            # 12 fixes, at 1 hr … 12 hr
