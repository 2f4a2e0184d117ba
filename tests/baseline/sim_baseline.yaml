note: written by `python -m tests.test_regression --refresh`; do not edit
mujoco: 4.0.1
figures:
  duration_error_settled: -0.0017639178152563772
  length_error_settled: -0.0006477722009206044
  orbit_error_q_settled: 0.0012677656614651857
  orbit_error_dq_settled: 0.03937944192616134
  friction_peak_of_mu: 0.4711317532325882
  slip_max: 4.748329493153847e-05
  step_error_last5: 0.0022816071651285763
  decay_rate: 0.7669141045094598
  max_abs_eigenvalue: 0.7630600044512961
  passed: true
