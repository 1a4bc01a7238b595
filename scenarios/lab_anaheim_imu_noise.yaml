# The laboratory case (lab_anaheim.yaml) with its instruments' noise as a datasheet gives it
# (docs/scenario.md, "IMU noise"): angle and velocity random walk, and the bias instability of
# the gyros and the accelerometers in place of lab_anaheim's random drift and random
# accelerometer error. Each bias instability is its first-order Markov approximation on states
# of its own (ε_bi, ∇_bi after the 45: 51 states), so lab_anaheim's random drift and random
# accelerometer error could join them, as could a rate random walk
# ("rate_random_walk: 1e-4 deg/hr/sqrt(hr)", on ε_w).
name: lab_anaheim_imu_noise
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
    psi:      ["20 arcsec", "20 arcsec", "3 arcmin"]
    velocity: ["0.1 ft/s", "0.1 ft/s", "0.1 ft/s"]
    position: ["100 ft", "100 ft", "50 ft"]
  mass_unbalance:
    coefficient: "0.1 deg/hr/g"
    error: "0.001 deg/hr/g"
  accelerometer:
    bias: "50 ug"
    scale_factor: "100 ppm"
  altimeter:
    bias: "50 ft"
  angle_random_walk: "0.001 deg/sqrt(hr)"    # M, each gyro axis: white rate noise
  velocity_random_walk: "10 ug/sqrt(Hz)"     # M, each accelerometer: white specific-force noise
  bias_instability:                          # B (IEEE Std 952): Allan floor 0.664 B; run as Markov σ = 1.076 B
    gyro: "0.002 deg/hr"                     # L, on its own states ε_bi beside the random drift's
    accelerometer: "10 ug"                   # M, on its own states ∇_bi beside the random error's
    correlation_time:
      gyro: "1 hr"
      accelerometer: "10 min"
