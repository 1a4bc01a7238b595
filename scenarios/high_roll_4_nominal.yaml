# MCSP high roll rate study (AFAL-TR-75-66 §2.4) on Trajectory 4 (scenarios/trajectory_4.yaml:
# Tables 2.4-1, with what that file assumes), nominal MESG residuals (|ε| = 0.01 deg/hr, |δγ| = 0.1 mrad, §2.4;
# models/mesg_nominal.yaml). Not one of the report's three runs (Table 2.4-3 has Trajectory 4
# with perfect MESGs only): it separates the roll's share of the nominal-MESG errors.
# As the report's runs: "the assumed zero-valued initial attitude errors" (§2.4), ideal
# accelerometers and only residual MESG errors (§2.1); FLF 64 Hz and SLF 16 Hz (§2.1).
# Assumed: TLF 256 Hz (the report does not give it; "vary the truth loop frequency as a
# function of the trajectory", §2.1: the rolls reach 200 deg/s), zero initial velocity and
# position errors.
# A direct-simulation scenario: run it with `micron-cov simulate` (docs/mcsp.md, "High roll rate study").
name: high_roll_4_nominal
model: exact                                 # micron45 is stationary only and refuses a trajectory
instruments: ../models/mesg_nominal.yaml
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
  step: "0.0625 s"                           # every slow-loop step, for the maxima
vertical_channel:                            # Appendix A, as in the laboratory case
  tau: "100 s"
  zeta: 0.7
# errors: none but the MESG residuals of the instrument file (no errors block: perfect
# alignment, ideal accelerometers, no mass unbalance, random drift or altimeter bias)
output:
  units: {psi: arcsec, dv: "ft/s", dr: ft}   # the report's tables are in ft and ft/s
simulation:
  tlf: "256 Hz"
  flf: "64 Hz"
  slf: "16 Hz"
