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
    duration_error_settled: -0.0018108310445189347
    length_error_settled: -0.0006252029103083867
    orbit_error_q_settled: 0.0012866711068728438
    orbit_error_dq_settled: 0.039793052260077774
    step_error_last5: 0.0022008747896526577
    friction_single_support_of_mu: 0.2423998370171874
    friction_strike_impulse_of_mu: 0.47113175323273976
    slip_max: 4.502001106132525e-05
    clearance_min: 0.016578324838715686
    swing_load_max: -0.0
    unloaded_steps: 0
    saturations: 0
    passed: true
    checks:
      step_error_last5:
        value: 0.0022008747896526577
        ok: true
      duration_error_settled:
        value: -0.0018108310445189347
        ok: true
      length_error_settled:
        value: -0.0006252029103083867
        ok: true
      orbit_error_q_settled:
        value: 0.0012866711068728438
        ok: true
      orbit_error_dq_settled:
        value: 0.039793052260077774
        ok: true
      friction_of_mu:
        value: 0.47113175323273976
        ok: true
      slip_per_step:
        value: 4.502001106132525e-05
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
    decay_rate: 0.7688506550778499
    torque_peak: 137.25189057787367
    saturations: 0
    passed: true
  push:
    duration_error_disturbed: -0.1092887462228096
    impact_error_disturbed: 0.9624738065905298
    step_error_after: 0.14998299078192392
    slip_max: 0.00390351984383297
    friction_peak_of_mu: 1.0
    saturations: 41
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
    max_abs_eigenvalue: 0.7630600063794616
