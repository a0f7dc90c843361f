"""Exceptions of reachctl. Each names the problem; the CLI prints it as one line, exit status 2."""

from __future__ import annotations


class ReachctlError(Exception):
    """Base class: a user mistake or a refused request, reported without a traceback."""


class ModelError(ReachctlError):
    """An MJCF model that cannot be loaded, or a chain that reachctl cannot use."""


class ConfigError(ReachctlError):
    """A configuration file with a missing, unknown or out-of-range key."""

    def __init__(self, path: object, key: str, problem: str) -> None:
        self.path = str(path)
        self.key = key
        self.problem = problem
        super().__init__(f"{self.path}: {key}: {problem}")


class InputError(ReachctlError, ValueError):
    """An argument of the wrong shape, a NaN or an unknown name passed to a public function."""


class BvhError(ReachctlError):
    """A BVH file that cannot be read: the message names the file, the line and the problem."""

    def __init__(self, source: object, line: int, problem: str) -> None:
        self.source = str(source)
        self.line = line
        self.problem = problem
        super().__init__(f"{self.source}: line {line}: {problem}")
