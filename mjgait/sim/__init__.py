"""Does MuJoCo walk it?

The walker, its controller, the loops, the verdict and the analytic map.

mjcf        the MJCF planar walker generated from the robot, and the maps to the paper's q
control     virtual constraints in a phase variable with a post-impact correction
batchctl    the same law over N walkers at once (a twin of control, tested against it)
simulate    the MuJoCo loop of one walker: heel strikes, leg swap, falls, the samples
batch       N walkers stepped together (the campaign engine; simulate is its reference)
metrics     per-step and overall figures, and the verdict
disturb     disturbances the controller does not know about
stability   the Poincaré map of the analytic closed loop
validate    a gait walked, its cycle analysed, the two compared

Imports physics and design; writes no files.
"""
