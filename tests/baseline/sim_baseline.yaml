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
    duration_error_settled: -0.0008983554698769325
    length_error_settled: -0.0006369822077191944
    orbit_error_q_settled: 0.0014124864314805647
    orbit_error_dq_settled: 0.041282916782489146
    step_error_last5: 0.0028422966751760767
    friction_single_support_of_mu: 0.2427064008830285
    friction_strike_impulse_of_mu: 0.4709716777178461
    slip_max: 4.501219824781799e-05
    clearance_min: 0.01656831915744844
    swing_load_max: -0.0
    unloaded_steps: 0
    saturations: 0
    passed: true
    checks:
      step_error_last5:
        value: 0.0028422966751760767
        ok: true
      duration_error_settled:
        value: -0.0008983554698769325
        ok: true
      length_error_settled:
        value: -0.0006369822077191944
        ok: true
      orbit_error_q_settled:
        value: 0.0014124864314805647
        ok: true
      orbit_error_dq_settled:
        value: 0.041282916782489146
        ok: true
      friction_of_mu:
        value: 0.4709716777178461
        ok: true
      slip_per_step:
        value: 4.501219824781799e-05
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
    decay_rate: 0.7503978395681851
    torque_peak: 137.2177384070419
    saturations: 0
    passed: true
  push:
    duration_error_disturbed: -0.10335896632834762
    impact_error_disturbed: 0.9562089951365563
    step_error_after: 0.21198027735874908
    slip_max: 0.00017631897382797135
    friction_peak_of_mu: 1.0000000000000002
    saturations: 13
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
    max_abs_eigenvalue: 0.7634346858169203
