"""Does MuJoCo walk it?

The walker, its controller, the loops, the verdict and the analytic map.

mjcf        the MJCF planar walker generated from the robot, and the maps to the paper's q
control     virtual constraints in a phase variable with a post-impact correction (compiled)
engine      the compiled walk loop: the law, mj_step, contacts, heel strikes, leg swap, falls
simulate    one walker: built, started on the fixed point, walked by engine, judged
metrics     per-step and overall figures, and the verdict
disturb     disturbances the controller does not know about
stability   the Poincaré map of the analytic closed loop (its integration compiled)
validate    a gait walked, its cycle analysed, the two compared

Imports physics and design; writes no files.
"""
