note: written by `python -m tests.test_regression --write`; do not edit
versions:
  mujoco: 4.1.0
  numpy: 2.4.6
  scipy: 1.17.1
  python: 3.11.7
  machine: x86_64
  blas: Haswell
figures:
  walk:
    duration_error_settled: -0.0020357478454918975
    length_error_settled: -0.0006249407776822036
    orbit_error_q_settled: 0.0012640313535322123
    orbit_error_dq_settled: 0.039159272308953816
    step_error_last5: 0.0014911175748421699
    friction_single_support_of_mu: 0.2423931906470299
    friction_strike_impulse_of_mu: 0.4710124541631618
    slip_max: 4.40170205662227e-05
    clearance_min: 0.01657897423527982
    swing_load_max: -0.0
    unloaded_steps: 0
    saturations: 0
    passed: true
    checks:
      step_error_last5:
        value: 0.0014911175748421699
        ok: true
      duration_error_settled:
        value: -0.0020357478454918975
        ok: true
      length_error_settled:
        value: -0.0006249407776822036
        ok: true
      orbit_error_q_settled:
        value: 0.0012640313535322123
        ok: true
      orbit_error_dq_settled:
        value: 0.039159272308953816
        ok: true
      friction_of_mu:
        value: 0.4710124541631618
        ok: true
      slip_per_step:
        value: 4.40170205662227e-05
        ok: true
      unloaded_steps:
        value: 0.0
        ok: true
      swing_load:
        value: -0.0
        ok: true
    strict:
      step_error_last5: false
      duration_error_settled: false
      length_error_settled: false
      orbit_error_q_settled: false
      orbit_error_dq_settled: false
      friction_of_mu: false
      slip_per_step: false
      unloaded_steps: true
      swing_load: true
  perturbed:
    decay_rate: 0.7671899507239404
    torque_peak: 137.21773840704319
    saturations: 0
    passed: true
  push:
    duration_error_disturbed: -0.10917339291696493
    impact_error_disturbed: 0.9616947376111457
    step_error_after: 0.14352181272579398
    slip_max: 0.003899598430412543
    friction_peak_of_mu: 1.0000000000000002
    saturations: 46
    unloaded_steps: 45
    passed: true
    survival:
      duration_error_settled: true
      length_error_settled: true
      friction_of_mu_outside: true
      slip_per_step_outside: true
      cycle_spread: true
      step_error_growth: true
  analytic:
    max_abs_eigenvalue: 0.7630616702326656
