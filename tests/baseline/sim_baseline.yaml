note: written by `python -m tests.test_regression --refresh`; do not edit
mujoco: 4.0.1
figures:
  step_error_last5: 0.007740115858407575
  friction_peak_of_mu: 0.8267236100762243
  friction_strike_peak_of_mu: 0.9600696249807803
  clearance_min: 0.008135116495652461
  slip_max: 0.000815373329787928
  length_error_mean: 0.003546253948861189
  verdict: walked
