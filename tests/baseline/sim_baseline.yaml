note: written by `python -m tests.test_regression --refresh`; do not edit
mujoco: 4.0.1
figures:
  duration_error_settled: -0.0006032837961118531
  length_error_settled: 0.0019415952205206644
  orbit_error_q_settled: 0.001549860140983314
  orbit_error_dq_settled: 0.038938401591841185
  friction_peak_of_mu: 0.4711147820453327
  slip_max: 6.412975793779196e-05
  step_error_last5: 0.002929863267103491
  decay_rate: 0.7553754938177242
  max_abs_eigenvalue: 0.7620734570683672
  passed: true
