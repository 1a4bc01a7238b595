# MESG instrument error model -- MESG's with only calibration errors (no turn-on repeatability errors; a MICRON specification target).
# Residual drift rate and residual ARO error of AFAL-TR-75-66, Table 2.2-1
# ("Residual errors for MESG variation studies"), 1 sigma, on every case
# axis (x, y, z of the M frame) of both MESGs.
# File format and how a scenario merges it (instruments:): docs/scenario.md, "Instrument files".
name: mesg_calibration_only
description: >-
  Table 2.2-1 of AFAL-TR-75-66, MESG's with only calibration errors: residual case-fixed bias drift
  0.0092 deg/hr and residual ARO scale factor 0.078 mrad (1 sigma) on every
  case axis of both MESGs.
errors:
  mesg1:
    bias_drift:       ["0.0092 deg/hr", "0.0092 deg/hr", "0.0092 deg/hr"]  # M: x, y, z
    aro_scale_factor: ["0.078 mrad", "0.078 mrad", "0.078 mrad"]           # M; 1 mrad = 1e-3
  mesg2:
    bias_drift:       ["0.0092 deg/hr", "0.0092 deg/hr", "0.0092 deg/hr"]  # M: x, y, z
    aro_scale_factor: ["0.078 mrad", "0.078 mrad", "0.078 mrad"]           # M; 1 mrad = 1e-3
