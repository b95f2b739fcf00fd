"""Errors that reach the user as one clear line (the CLI maps them to exit code 2)."""

from __future__ import annotations


class InfograspError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(InfograspError, ValueError):
    """A bad input value: names the offending key (dotted path) and the problem.

    ``str(err)`` is the one-line message shown to the user, e.g.
    ``belief.std: must be >= 0, got -0.01``.
    """

    def __init__(self, key: str, problem: str) -> None:
        self.key = key
        self.problem = problem
        super().__init__(f"{key}: {problem}")


class ModelError(InfograspError, ValueError):
    """A robot description problem: a missing URDF, an unknown frame, joint or sensor."""
