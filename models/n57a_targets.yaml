# Performance targets of the N57A (AFAL-TR-75-66 Table 4.1-1) that test runs can show, for
# `micron-cov evaluate --targets` and `micron-cov predict --targets`; these are also the defaults.
# A figure passes when it does not exceed its target. Keys: docs/evaluation.md, "Targets".
name: N57A performance targets (Table 4.1-1)
targets:
  cep_rate: "1 nm/hr"              # horizontal position error, CEP (least squares, straight line fit)
  velocity_time_rms: "5 ft/s"      # horizontal velocity error, time rms, per axis (68th percentile)
  vertical_velocity: "2 ft/s"      # vertical velocity error, 1 sigma (68th percentile of its time rms)
  tilt_time_rms: "1 arcmin"        # tilt error, time rms, per axis (68th percentile)
  initial_azimuth: "4 arcmin"      # azimuth error, 1 sigma (68th percentile of the initial azimuth error)
