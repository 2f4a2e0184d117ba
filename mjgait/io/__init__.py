"""What is written and drawn?

Rerun logs, figures, the report and `mjgait simulate`'s files.

rrlog   the only module that imports rerun: entity paths, blueprint, the gait and the walk
plots   the only module that imports matplotlib, and the library's and schedule's figures
report  the paper's Figures 4–8 and report.md from a simulated run folder
simrun  `mjgait simulate`: validate a run folder's gait and write every file of it

Imports physics, design and sim.
"""
