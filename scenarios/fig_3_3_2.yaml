# Fig. 3.3-2 of AFAL-TR-75-66: the laboratory case (§3.3.3) with one error only,
# a 0.005 deg/hr bias drift of MESG 1 along the case x axis, 0-750 min.
name: fig_3_3_2
model: micron45
site:
  latitude: "33.835 deg"                     # Anaheim
attitude:                                    # Eq. (3.3-8) as printed; orthonormalised on load
  C_ML: [[0.816, -0.408, -0.408], [0, -0.707, 0.707], [-0.577, -0.577, -0.577]]
rsa:                                         # Eq. (3.3-7), in L
  gamma1: [0, 0, -1]
  gamma2: [1, 0, 0]
time:
  duration: "750 min"                        # 12.5 hr
  step: "60 s"
vertical_channel:
  tau: "100 s"
  zeta: 0.7
errors:
  mesg1:
    bias_drift: ["0.005 deg/hr", "0 deg/hr", "0 deg/hr"]   # M: x only
