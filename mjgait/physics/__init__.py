"""What does the biped do, by the equations?

The analytic model, nothing simulated or optimised.

model     single support: M, C, G, inverse dynamics, points, ground reaction (Lagrange, closed form)
impact    the fully plastic heel strike in extended coordinates, then the relabelling
boundary  whether (q(0), q(T)) is one periodic step, a first guess, a foot put on the floor

Imports nothing of mjgait but config; everything above imports it.
"""
