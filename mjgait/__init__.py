"""mjgait: walking gaits for the planar 5-link biped RABBIT, optimised, then proved in MuJoCo.

The Python API (mjgait/api.py): load_config, dump_config, optimise_gait, simulate_gait, stress_gait,
build_library, walk_schedule, make_report, their result types, Disturbance (mjgait/sim/disturb.py),
and MjgaitError with its subclasses, the base of every bad-input error. Importing mjgait is cheap:
the API, and with it numpy, scipy, MuJoCo, rerun or matplotlib, loads on first use; `dir(mjgait)`
lists it all the same.

The package, by concern, imports flowing one way (docs/layout.md): physics (the analytic model)
→ design (optimisation) → sim (MuJoCo) → io (files, logs, figures) → campaigns (many walks) →
api → cli; config, runio and errors sit under all of them.

Importing mjgait before numpy (the CLI does; its campaigns' worker processes inherit it) runs the
BLAS on one thread a process, unless OPENBLAS_NUM_THREADS or MKL_NUM_THREADS says otherwise: the
solves' matrices are small, a campaign already runs a process per core, and a solve's result no
longer depends on the machine's core count (why, measured: docs/decisions.md, "BLAS on its
default threads").
"""

import os

for _threads in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_threads, "1")

from mjgait.errors import MjgaitError  # noqa: E402

_API = ("load_config", "dump_config", "optimise_gait", "simulate_gait", "stress_gait", "build_library",
        "walk_schedule", "make_report", "GaitResult", "SimulationResult", "StressResult",
        "LibraryResult", "ScheduleResult", "ReportResult")
_ELSEWHERE = {"ConfigError": "mjgait.config", "RunError": "mjgait.runio",
              "ReportError": "mjgait.io.plots", "Disturbance": "mjgait.sim.disturb"}
__all__ = ["MjgaitError", *_API, *_ELSEWHERE]


def __getattr__(name: str):
    import importlib

    if name in _API:
        return getattr(importlib.import_module("mjgait.api"), name)
    if name in _ELSEWHERE:
        return getattr(importlib.import_module(_ELSEWHERE[name]), name)
    raise AttributeError(f"module 'mjgait' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
