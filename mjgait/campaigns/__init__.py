"""What holds over many walks?

Stress campaigns, gait libraries, speed schedules.

executor     a pure function over many cases on a local process pool or a Dask cluster, resumable
stress       `mjgait stress`: each disturbance axis bracketed and bisected, for both verdicts
stress_axes  the axes: magnitude ↔ flag value, ladders, which are searched, what --require asks
stress_out   stress.yaml, survival.png and a rerun log per axis
library      `mjgait library`: gaits over speeds, each a run folder, each walked
transitions  a library's transition gaits, solved, judged and cached
chains       which transitions a speed change walks, their candidates solved in parallel
schedule     a schedule of speeds walked through a library, the gait changed at heel strikes

The top of the house: only api and cli import it.
"""
