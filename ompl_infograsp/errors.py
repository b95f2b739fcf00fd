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
    """A robot description problem: a missing URDF, an unknown frame, joint or sensor.

    ``key`` (optional) is the description key at fault (``frames``, ``hand_open``, ``hand.joints``,
    ...) and ``problem`` the message without the file it was read from, so that ``robot init``
    can name its own flag instead."""

    def __init__(self, message: str, key: str | None = None, problem: str | None = None,
                 item: str | None = None) -> None:
        self.key = key
        self.problem = problem if problem is not None else message
        self.item = item
        super().__init__(message)
