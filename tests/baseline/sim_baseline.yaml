note: written by `python -m tests.test_regression --refresh`; do not edit
versions:
  mujoco: 4.1.0
  numpy: 2.4.6
  scipy: 1.17.1
  python: 3.11.7
  machine: x86_64
  blas: Haswell
figures:
  walk:
    duration_error_settled: -0.0018659161881679153
    length_error_settled: -0.0005893296571797934
    orbit_error_q_settled: 0.0013095974061956117
    orbit_error_dq_settled: 0.040284516800121566
    step_error_last5: 0.002105692335655122
    friction_single_support_of_mu: 0.2423998370149077
    friction_strike_impulse_of_mu: 0.4711317532329325
    slip_max: 4.502001123452004e-05
    clearance_min: 0.016578324838725345
    swing_load_max: 0.0
    unloaded_steps: 0
    saturations: 0
    passed: true
    checks:
      step_error_last5:
        value: 0.002105692335655122
        ok: true
      duration_error_settled:
        value: -0.0018659161881679153
        ok: true
      length_error_settled:
        value: -0.0005893296571797934
        ok: true
      orbit_error_q_settled:
        value: 0.0013095974061956117
        ok: true
      orbit_error_dq_settled:
        value: 0.040284516800121566
        ok: true
      friction_of_mu:
        value: 0.4711317532329325
        ok: true
      slip_per_step:
        value: 4.502001123452004e-05
        ok: true
      unloaded_steps:
        value: 0.0
        ok: true
      swing_load:
        value: 0.0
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
    decay_rate: 0.7688113386646112
    torque_peak: 137.25189057787784
    saturations: 0
    passed: true
  push:
    duration_error_disturbed: -0.10928874622277629
    impact_error_disturbed: 0.9624738065902609
    step_error_after: 0.14998299078225993
    slip_max: 0.0039035198438571728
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
    max_abs_eigenvalue: 0.763060006188809
