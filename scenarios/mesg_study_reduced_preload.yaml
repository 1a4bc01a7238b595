# MCSP MESG variation study (AFAL-TR-75-66 §2.2), Table 2.2-1 row "Reduced Preload MESG's"
# (residual drift rate, residual ARO error: 0.0070 deg/hr, 0.110 mrad, 1 sigma on every case axis of both
# MESGs, models/mesg_reduced_preload.yaml); Table 2.2-2 gives this row's terminal errors of one trial.
# The 5-min turn of Fig. 2.2-1 as scenarios/turn_5min.yaml flies it (600 ft/s at 24,000 ft,
# a 0.75 deg/s turn; what turn_5min.yaml assumes where the OCR text gives no number).
# As the report's runs: "the navigation initial position, velocity and attitude errors were
# set to zero" (§2.2), "the accelerometers have been modeled as ideal instruments" and only
# residual MESG errors are simulated (§2.1); FLF 64 Hz and SLF 16 Hz, MICRON's rates (§2.1).
# Assumed: TLF 64 Hz (the report does not give the TLF of this study).
# A direct-simulation scenario: run it with `micron-cov simulate` (docs/mcsp.md, "MESG variation study").
name: mesg_study_reduced_preload
model: exact                                 # micron45 is stationary only and refuses a trajectory
instruments: ../models/mesg_reduced_preload.yaml
earth: sphere
rsa:                                         # spin axes in L at t0, as in the laboratory case (Eq. 3.3-7)
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
trajectory:
  start:
    latitude: "30 deg"
    longitude: "-72 deg"
    altitude: "24000 ft"
    speed: "600 ft/s"
    heading: "45 deg"
    pitch: "0 deg"
    roll: "0 deg"
  segments:
    - {duration: "60 s"}                                         # straight and level
    - {duration: "2 s", roll_rate: "6.875 deg/s"}                # roll in to 13.75 deg
    - {duration: "120 s", heading_rate: "0.75 deg/s", roll_rate: "0 deg/s"}   # the turn: 90 deg
    - {duration: "2 s", roll_rate: "-6.875 deg/s"}               # roll out
    - {duration: "116 s", roll_rate: "0 deg/s"}                  # straight and level to 5 min
time:
  step: "1 s"
vertical_channel:                            # Appendix A, as in the laboratory case
  tau: "100 s"
  zeta: 0.7
# errors: none but the MESG residuals of the instrument file (no errors block: perfect
# alignment, ideal accelerometers, no mass unbalance, random drift or altimeter bias)
output:
  units: {psi: arcsec, dv: "ft/s", dr: ft}   # the report's tables are in ft and ft/s
simulation:
  tlf: "64 Hz"
  flf: "64 Hz"
  slf: "16 Hz"
