"""A Dask worker preload (`dask worker --preload tests/blind_worker.py`) that makes the worker
blind to the client's disk: an audit hook (PEP 578) refuses every open, listdir and scandir of a
path under the folder $MJGAIT_CLIENT_DISK with PermissionError, as a worker on another machine
would find no such file."""

import os
import sys

ENV = "MJGAIT_CLIENT_DISK"  # the folder the worker must not read
_EVENTS = ("open", "os.listdir", "os.scandir")


def _blind(disk: str):
    def hook(event: str, args: tuple) -> None:
        if event in _EVENTS and isinstance(args[0], (str, bytes, os.PathLike)):
            path = os.path.realpath(os.fsdecode(args[0]))
            if path == disk or path.startswith(disk + os.sep):
                raise PermissionError(f"a blind worker opened {path}")
    return hook


if os.environ.get(ENV):
    sys.addaudithook(_blind(os.path.realpath(os.environ[ENV])))
