# MCSP MESG variation study (AFAL-TR-75-66 §2.2) as the report ran it: Table 2.2-2 row "calibration only"
# (Table 2.2-1: residual drift 0.0092 deg/hr, residual ARO 0.078 mrad) with deterministic sample inputs.
# Otherwise scenarios/mesg_study_calibration_only.yaml (the 5-min turn of turn_5min.yaml, TLF 64 Hz assumed),
# whose statistical version draws each axis with that 1σ.
# Sample inputs (the report's reading, docs/mcsp.md "Sample inputs"): the MCSP's inputs are "sample
# inputs" (§2.1), a single trial is "one set of sample inputs" (§2.2), and the levels are magnitudes
# ("|ε| = 0.01 deg/hr, |δγ| = 0.1 mrad", §2.4). Here each is a deterministic vector of that length
# along [1, 1, 1] of the case frame M (each component level/√3), the same on both MESGs: one named
# direction choice of several (the others in docs/mcsp.md). Ideal accelerometers and zero initial
# errors as the report's runs (§2.1, §2.2); the instrument file's 1σ stay for propagate and --trials.
# A direct-simulation scenario: run it with `micron-cov simulate` (docs/mcsp.md, "Sample inputs").
name: report_mesg_calibration_only
model: exact                                 # micron45 is stationary only and refuses a trajectory
instruments: ../models/mesg_calibration_only.yaml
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
  errors:                                    # the sample inputs: deterministic, both MESGs alike
    mesg1:
      bias_drift: {magnitude: "0.0092 deg/hr", direction: [1, 1, 1]}     # |ε| along [1, 1, 1] of M
      aro_scale_factor: {magnitude: "0.078 mrad", direction: [1, 1, 1]}  # |δγ| along [1, 1, 1] of M
    mesg2:
      bias_drift: {magnitude: "0.0092 deg/hr", direction: [1, 1, 1]}     # |ε| along [1, 1, 1] of M
      aro_scale_factor: {magnitude: "0.078 mrad", direction: [1, 1, 1]}  # |δγ| along [1, 1, 1] of M
