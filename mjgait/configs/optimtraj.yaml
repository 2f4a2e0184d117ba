# OptimTraj's five-link biped demo (M. P. Kelly, github.com/MatthewPeterKelly/OptimTraj,
# demo/fiveLinkBiped/MAIN.m): RABBIT of Westervelt, Grizzle & Koditschek 2003, a 0.5 m step in
# 0.7 s, |u| ≤ 100 N·m, a passive stance ankle, knees kept from hyperextending, periodic through
# the heel strike, the swing foot rising at lift-off and falling at touchdown; no friction, no
# clearance, a free boundary. Its point foot is a 1 µm sphere here. `mjgait config optimtraj`.
name: optimtraj
robot:
  gravity: 9.81                      # m/s²
  # mass kg, inertia kg·m² about the centre of mass, length m,
  # com m: from the knee (tibia), from the hip (femur, trunk)
  tibia: {mass: 3.2, inertia: 0.93, length: 0.4, com: 0.128}
  femur: {mass: 6.8, inertia: 1.08, length: 0.4, com: 0.163}
  trunk: {mass: 20.0, inertia: 2.22, length: 0.625, com: 0.425}   # OptimTraj puts it 0.2 m below
                                     # the shoulders (its G3 = P3 − c3·e3), RABBIT 0.2 m above the hip
  foot_radius: 0.000001             # m: a point foot (the feet are spheres that roll: model.py)
problem:
  step_length: 0.5                   # m (param.stepLength)
  speed: 0.7142857142857143          # m/s → step time 0.7 s (param.stepTime)
  boundary: free                     # q(T) found: swing foot at (step_length, 0), q(0) = R q(T)
  tau_max: 100.0                     # N·m (uMax)
  dq_max: 10.0                       # rad/s (OptimTraj bounds the links' absolute rates by 10)
  mu: 0.7                            # floor friction: MuJoCo's floor only (no cone below)
  friction_margin: 0.1               # unused: the friction cone is off
  knee_max: 3.1416                   # rad: no bound but hyperextension (pathConstraint.m)
  clearance: 0.0                     # m; unused: the swing foot's height is off
  zero_dynamics_tol: 2.0             # N·m; `paper` only
  touchdown_vx_max: null             # m/s; no bound
  touchdown_vy_min: null             # m/s; no bound
  touchdown_vy_max: 0.0              # m/s: the swing foot falls at touchdown (stepConstraint.m)
  trunk_lean_max: 1.5708             # rad: OptimTraj's ±π/2 box on the torso's angle
  constraints_off: [friction, impulse_cone, clearance]   # the problem has none of them
optimiser:
  formulation: exact                 # exact: q1 from the zero dynamics; paper: all polynomial
  degree: 8                          # J 469.70, the collocation's limit 469.65 (degree 6: 470.20)
  grid: 51                           # time nodes for the constraints and the cost
  seed: 0
  stages:                            # level 2 from the guess; the two levels only if it ends
    - method: slsqp                  # infeasible (docs/optimiser.md#two-levels)
      tol: 0.01                      # ftol = tol·1e-3 on J/J(x0)
      maxiter: 200
    - method: differential_evolution # level 1: global search on F(x, r), Table 2's operators
      when: infeasible               # only if level 2 from the guess left a row unmet
      population: 30                 # (Table 2: 300) a coarse search that only hands starts on
      grid: 21                       # time nodes of level 1's coarse grid
      knot_range: 0.8                # rad: box of the knot deviations (replaces [-12, 12] on α)
      rate_range: 5.0                # rad/s: box of q̇1(0)
      boundary_range: 0.3            # rad: box of a free q(T) about its guess
      recombination: 0.8             # Table 2's crossover fraction
      mutation: [0.5, 1.0]
      stall_generations: 20
      max_evaluations: 1500
      penalty: 10000.0
      feasible_ish: 1.0              # a start: worst violation ≤ 1 solver unit (constraints.scales)
      distinct: 0.1                  # starts differ by > 10 % of the box in some coordinate
      enough_starts: 2               # stop once this many distinct feasible-ish starts exist
    - method: slsqp                  # level 2: gradient-based, exact Jacobians
      when: infeasible
      tol: 0.01                      # ftol = tol·1e-3 on J/J(x0)
      maxiter: 200
      starts: 2                      # from level 1's 2 starts
simulation:
  timestep: 0.0005                   # s (benchmarks/contact_convergence.py: figures converged)
  steps: 20
  clock: phase                       # phase: hip over the stance foot; time: since heel strike
  kp: 625.0                          # 1/s² on the outputs y = q_a − h(θ): ω = 25 rad/s
  kd: 50.0                           # 1/s: damping ratio 1
  correction_until: 0.5              # post-impact output correction gone by mid-step
  perturb: 0.1                       # +10 % on the initial joint rates for --perturb
  impratio: 1.0                      # friction as soft as the normal: the impact's force follows its impulse
  solref: [0.001, 3.0]               # s, damping ratio: an overdamped, plastic foot contact
  solimp: [0.7, 0.95, 0.00003]       # impedance 0.7 → 0.95 over 30 µm of penetration
  impact_duration: 0.003             # s: the soft contact has absorbed the impact
  log_every: 0.002                   # s
  max_step_error: 0.01               # rad and rad/s, mean of the last 5 steps
  max_duration_error: 0.005          # settled step duration within 0.5 % of the gait's
  max_length_error: 0.005            # settled step length within 0.5 % of the gait's
  max_orbit_error_q: 0.01            # rad, settled RMS of q − q_gait(θ)
  max_orbit_error_dq: 0.1            # rad/s, settled RMS of q̇ − q̇_gait(θ)
  max_friction_ratio: 0.9            # of mu: single support at every physics step, heel strikes by their impulse
  max_slip: 0.0005                   # m per step: touchdown skid plus stance sliding
  max_swing_load: 0.0                # N once the swing foot has lifted: no scuffing
  min_stance_load: 1.0               # N: the stance foot stays loaded after the impact
  min_hip_height: 0.4                # m
  survival_error: 0.02               # a disturbed walk survives: settled duration and length
                                     # within 2 % of the design (issue 8; `mjgait stress`)
  speed_gain: 0.3                    # the fraction of the settled speed error the trunk lean removes
                                     # at each heel strike (sim/regulator.py; 0 turns it off)
  max_lean: 0.3                      # rad, the regulator's largest lean
  reach_drop: 0.5                    # past the designed touchdown the swing foot reaches down, m a m
                                     # of the hip's travel (sim/reach.py; 0: the gait's Taylor extension)
  reach_forward: 0.5                 # and ahead of the hip, m a m of descent
  reach_coast: 0.02                  # m of the hip's travel over which the reach blends in
  recovery_height: 0.005             # m: a heel strike this far off the floor's height (joint angles)
  recovery_until: 0.9                # starts a recovery step, its correction gone at 0.9 of the step
  recovery_lift: true                # and after a step down keeps the swing foot over the floor it leaves
  friction_guard: 0.9                # the law keeps the stance foot's predicted reaction within 0.9 μ
                                     # (sim/control.py; the verdict's own limit; 0 turns it off)
  placement_at: 0.6                  # the swing foot placed by the capture point from 0.6 of the step
  placement_deadband: 0.4            # when the centre of mass's speed is more than 40 % off the gait's
  placement_limit: 0.25              # the touchdown moved at most a quarter of the step length
transitions:                         # transition gaits between a library's speeds (`--schedule`)
  steps: [3, 2]                      # chains tried for a hop straight to the target, in order
  steps_via: [2, 3]                  # ... for a hop to a library speed on the way
  homotopy: 4                        # homotopy steps from the origin gait's end state to the target's
  halvings: 3                        # a homotopy step not met: retried at half the step, ≤ 3 times
  extra_degree: 2                    # polynomial degree above the library's (the end rates take 2 knots)
  grid_refine: 2                     # a one-step transition's grid: the library's intervals halved
  chain_grid_refine: 4               # a multi-step chain's grid: the library's intervals quartered
  maxiter: 60                        # SLSQP iterations a homotopy step at most
  stance_load: 30.0                  # N: a chained step's stance load at least this
  friction_margin: 0.2               # every chained step but the last: cone mu·(1 − margin) at most
  start_friction_margin: 0.8         # every transition step's first 5 %, just after its heel strike: cone 0.2 mu
stress:                              # `mjgait stress`'s search (stress.py)
  axes: []                           # [] = the default axes (stress_axes.DEFAULT), each on its
  #                                    default ladder; else a list of {name, first, top,
  #                                    resolution}: those axes, those ladders (--axes: others)
  basin_samples: 16                  # seeded directions a basin radius must survive
  samples: 10                        # seeds (floors, noises) a rough height or noise level walks
  share: 0.9                         # it passes when this share of them do, rounded up: 9 of 10
  rough_steps: 100                   # steps a rough floor is rough (a new height at each), level after
  recovery_steps: 40                 # a disturbed walk: at most this many steps past the disturbance,
  #                                    ending once it has recovered (metrics.survival)
  confirm_factor: 3.0                # each boundary found is walked again 3× as long, and must pass
  settle_tolerance: 0.01             # recovered: the last 5 steps' durations and lengths within 1 %
  #                                    of each other (3 × rabbit's nominal worst; docs/stress.md)
  quick_samples: 4                   # basin directions and seeds with --quick
  quick_coarser: 4.0                 # --quick: every resolution × this
  probes: 3                          # interior points a bisection round
