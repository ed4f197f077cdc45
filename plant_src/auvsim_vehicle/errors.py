"""Typed errors of the vehicle model core.

Every message says what was expected and what arrived, so that a user reading an FMU log or a traceback
knows which parameter, field or state to fix.
"""
from __future__ import annotations


class ProblemsError(ValueError):
    """Several problems found while checking one thing, reported together: ``problems`` lists them, one line
    each, and the message joins them, so a file with three mistakes is reported once, with all three."""

    what = "problems"

    def __init__(self, problems: list[str] | str, source: str | None = None):
        if isinstance(problems, str):
            problems = [problems]
        self.problems = list(problems)
        self.source = source
        head = f"{source}: " if source else ""
        if len(self.problems) == 1:
            super().__init__(head + self.problems[0])
        else:
            lines = "\n".join(f"  - {p}" for p in self.problems)
            super().__init__(f"{head}{len(self.problems)} {self.what}:\n{lines}")


class ConfigError(ProblemsError):
    """A parameter set, file or value is invalid; each problem names its field or parameter."""


class SingularityError(ValueError):
    """The Euler-angle kinematics are evaluated at (or too near) theta = +-90 deg, where T_zyx is singular."""


class StateError(ArithmeticError):
    """An input or the integrated state is not finite (NaN or infinity), or the state diverged."""
