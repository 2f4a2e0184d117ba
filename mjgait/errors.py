"""The one error type of mjgait: bad input (a config, a run folder, an argument) that the caller
can fix. The CLI prints it as one line and exits with code 2; the Python API raises it."""


class MjgaitError(Exception):
    """Base of ConfigError, RunError and ReportError."""
