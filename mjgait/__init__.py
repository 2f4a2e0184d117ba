"""mjgait: walking gaits for the planar 5-link biped RABBIT, optimised, then proved in MuJoCo.

The Python API (mjgait/api.py): load_config, optimise_gait, simulate_gait, stress_gait,
make_report, their result types, Disturbance (mjgait/disturb.py), and MjgaitError, the base of every bad-input error. Importing mjgait is cheap: the
API, and with it numpy, scipy, MuJoCo, rerun or matplotlib, loads on first use.
"""

from mjgait.errors import MjgaitError

_API = ("load_config", "optimise_gait", "simulate_gait", "stress_gait", "make_report",
        "GaitResult", "SimulationResult", "StressResult", "ReportResult")
_ERRORS = {"ConfigError": "mjgait.config", "RunError": "mjgait.runio",
           "ReportError": "mjgait.report", "Disturbance": "mjgait.disturb"}
__all__ = ["MjgaitError", *_API, *_ERRORS]


def __getattr__(name: str):
    import importlib

    if name in _API:
        return getattr(importlib.import_module("mjgait.api"), name)
    if name in _ERRORS:
        return getattr(importlib.import_module(_ERRORS[name]), name)
    raise AttributeError(f"module 'mjgait' has no attribute {name!r}")
