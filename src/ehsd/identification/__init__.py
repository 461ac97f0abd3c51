"""Identification of the drive from its own measurements: logs of a test in, a model with
its confidence out (issue 24; so far the reading of the logs, :mod:`ehsd.identification.logs`)."""

from ehsd.identification.logs import Log, LogError, read_log

__all__ = ["Log", "LogError", "read_log"]
