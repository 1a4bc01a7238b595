# MCSP high roll rate study (AFAL-TR-75-66 §2.4) as the report ran it: Table 2.4-3 row "Trajectory 4a",
# nominal MESGs with deterministic sample inputs. Otherwise scenarios/high_roll_4a_nominal.yaml
# (Trajectory 4a, TLF 256 Hz assumed), whose statistical version draws each axis with that 1σ.
# Sample inputs (the report's reading, docs/mcsp.md "Sample inputs"): the MCSP's inputs are "sample
# inputs" (§2.1), a single trial is "one set of sample inputs" (§2.2), and the levels are magnitudes
# ("|ε| = 0.01 deg/hr, |δγ| = 0.1 mrad", §2.4). Here each is a deterministic vector of that length
# along [1, 1, 1] of the case frame M (each component level/√3), the same on both MESGs: one named
# direction choice of several (the others in docs/mcsp.md). Ideal accelerometers and zero initial
# errors as the report's runs (§2.1, §2.2); the instrument file's 1σ stay for propagate and --trials.
# A direct-simulation scenario: run it with `micron-cov simulate` (docs/mcsp.md, "Sample inputs").
name: report_high_roll_4a_nominal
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
    - {duration: "2 s"}                                                              # 0-2
    - {duration: "5.5 s", acceleration: "120 ft/s^2"}                                # 2-7.5, to 660 ft/s
    - {duration: "3.5 s"}                                                            # 7.5-11
    - {duration: "3 s", pitch_rate: "11.25 deg/s"}                                   # 11-14, pull-up
    - {duration: "0.5 s", pitch_rate: "11.25 deg/s", roll_acceleration: "400 deg/s^2"}   # 14-14.5
    - {duration: "0.2 s", pitch_rate: "11.25 deg/s", roll_rate: "200 deg/s"}         # 14.5-14.7
    - {duration: "0.3 s", pitch_rate: "11.25 deg/s", roll_acceleration: "-400 deg/s^2"}  # 14.7-15.0
    - {duration: "0.2 s", roll_acceleration: "-400 deg/s^2"}                         # 15.0-15.2, at 45 deg
    - {duration: "5.6 s", roll_rate: "0 deg/s"}                                      # 15.2-20.8, climb at 140 deg roll
    - {duration: "0.2 s", roll_acceleration: "-400 deg/s^2"}                         # 20.8-21.0
    - {duration: "0.3 s", pitch_rate: "-11.25 deg/s", roll_acceleration: "-400 deg/s^2"} # 21.0-21.3
    - {duration: "0.2 s", pitch_rate: "-11.25 deg/s", roll_rate: "-200 deg/s"}       # 21.3-21.5
    - {duration: "0.5 s", pitch_rate: "-11.25 deg/s", roll_acceleration: "400 deg/s^2"}  # 21.5-22.0
    - {duration: "3 s", pitch_rate: "-11.25 deg/s", roll_rate: "0 deg/s"}            # 22-25, back to level
    - {duration: "5 s"}                                                              # 25-30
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
  errors:                                    # the sample inputs: deterministic, both MESGs alike
    mesg1:
      bias_drift: {magnitude: "0.0100 deg/hr", direction: [1, 1, 1]}     # |ε| along [1, 1, 1] of M
      aro_scale_factor: {magnitude: "0.100 mrad", direction: [1, 1, 1]}  # |δγ| along [1, 1, 1] of M
    mesg2:
      bias_drift: {magnitude: "0.0100 deg/hr", direction: [1, 1, 1]}     # |ε| along [1, 1, 1] of M
      aro_scale_factor: {magnitude: "0.100 mrad", direction: [1, 1, 1]}  # |δγ| along [1, 1, 1] of M
