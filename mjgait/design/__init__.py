"""Which gait, by optimisation?

Trajectories, constraints, the two-level solve and its record.

trajectory    polynomials in time (paper Eq. 7), boundaries eliminated, sampled on a grid
constraints   the paper's constraints 1–8 and the cost, as named pure functions
optimise      level 1 (population search on a penalty) then level 2 (SLSQP, exact Jacobians)
solution      gait.yaml's record and the dense re-check of every constraint
gait          the Gait: dense samples, interpolation, its heel strike, gait.npz
continuation  one problem over many speeds, each solved from its neighbour
transition    one non-periodic step from one gait's fixed point onto another's orbit
multistep     K such steps solved jointly

Imports physics; knows nothing of MuJoCo.
"""
