# MCSP vibration study (AFAL-TR-75-66 §2.3) as the report ran it: Table 2.3-2 row "Case 7" with
# the nominal MESG residuals ("the nominal residual error parameters", §2.3) as deterministic sample
# inputs, ideal accelerometers and no other error (no mass unbalance, random drift or altimeter bias).
# Otherwise scenarios/vibration_case_7.yaml (the Anaheim laboratory at rest as the base; pivot axis
# north, arm down, phase 0, navigator started from the truth: what the report does not state).
# Sample inputs (the report's reading, docs/mcsp.md "Sample inputs"): the MCSP's inputs are "sample
# inputs" (§2.1), a single trial is "one set of sample inputs" (§2.2), and the levels are magnitudes
# ("|ε| = 0.01 deg/hr, |δγ| = 0.1 mrad", §2.4). Here each is a deterministic vector of that length
# along [1, 1, 1] of the case frame M (each component level/√3), the same on both MESGs: one named
# direction choice of several (the others in docs/mcsp.md). Ideal accelerometers and zero initial
# errors as the report's runs (§2.1, §2.2); the instrument file's 1σ stay for propagate and --trials.
# A direct-simulation scenario: run it with `micron-cov simulate` (docs/mcsp.md, "Sample inputs").
name: report_vibration_case_7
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
simulation:
  tlf: "64 Hz"                            # Table 2.3-1, TLF column
  flf: "64 Hz"
  slf: "16 Hz"
  vibration:                                 # Table 2.3-1, case 7
    frequency: "20 Hz"
    max_normal_acceleration: "3.00 g"
    axis: x                                  # pivot axis in the base frame (north at the lab)
    arm: z                                   # arm hanging down
  errors:                                    # the sample inputs: deterministic, both MESGs alike
    mesg1:
      bias_drift: {magnitude: "0.0100 deg/hr", direction: [1, 1, 1]}     # |ε| along [1, 1, 1] of M
      aro_scale_factor: {magnitude: "0.100 mrad", direction: [1, 1, 1]}  # |δγ| along [1, 1, 1] of M
    mesg2:
      bias_drift: {magnitude: "0.0100 deg/hr", direction: [1, 1, 1]}     # |ε| along [1, 1, 1] of M
      aro_scale_factor: {magnitude: "0.100 mrad", direction: [1, 1, 1]}  # |δγ| along [1, 1, 1] of M
