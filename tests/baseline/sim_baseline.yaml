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
    duration_error_settled: -0.0015239365210369727
    length_error_settled: -0.0005058328589246485
    orbit_error_q_settled: 0.0015021215684551162
    orbit_error_dq_settled: 0.042909688097326995
    step_error_last5: 0.004331742858462371
    friction_single_support_of_mu: 0.24274317062339487
    friction_strike_impulse_of_mu: 0.47110600320380996
    slip_max: 6.46705727147534e-05
    clearance_min: 0.01657455386763801
    swing_load_max: -0.0
    unloaded_steps: 0
    saturations: 0
    passed: true
    checks:
      step_error_last5:
        value: 0.004331742858462371
        ok: true
      duration_error_settled:
        value: -0.0015239365210369727
        ok: true
      length_error_settled:
        value: -0.0005058328589246485
        ok: true
      orbit_error_q_settled:
        value: 0.0015021215684551162
        ok: true
      orbit_error_dq_settled:
        value: 0.042909688097326995
        ok: true
      friction_of_mu:
        value: 0.47110600320380996
        ok: true
      slip_per_step:
        value: 6.46705727147534e-05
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
    decay_rate: 0.7542572623458085
    torque_peak: 137.2177384070419
    saturations: 0
    passed: true
  push:
    duration_error_disturbed: -0.10336297372142855
    impact_error_disturbed: 0.9562637631679671
    step_error_after: 0.18657011494567427
    slip_max: 0.0001740757174382157
    friction_peak_of_mu: 1.0000000000000002
    saturations: 25
    unloaded_steps: 5
    passed: true
    survival:
      duration_error_settled: true
      length_error_settled: true
      friction_of_mu_outside: true
      slip_per_step_outside: true
      cycle_spread: true
      step_error_growth: true
  analytic:
    max_abs_eigenvalue: 0.7633976425911009
