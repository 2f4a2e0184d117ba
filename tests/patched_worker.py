"""A Dask worker preload (`dask worker --preload tests/patched_worker.py`) that makes the worker
report another numpy than the client's, as a worker started from another venv would: its
numpy.__version__ becomes $MJGAIT_PATCHED_NUMPY. Not to be imported by the client."""

import os

import numba  # noqa: F401  (first: numba checks the numpy it loads with)
import numpy

ENV = "MJGAIT_PATCHED_NUMPY"

if os.environ.get(ENV):
    numpy.__version__ = os.environ[ENV]
