"""Ocean current in NED: constant, or a first-order Gauss-Markov speed (Fossen 2011, sec. 8.3).

Direction convention: the current flows *towards* the horizontal direction ``beta`` (rad, from north towards
east) and is inclined by the vertical angle ``alpha`` (rad, positive downwards), in spherical coordinates:

    v_current = V [cos(alpha) cos(beta), cos(alpha) sin(beta), sin(alpha)]

so ``beta = pi/2`` is a current towards +y (east), the paper's case. ``beta`` is then exactly the heading of
the horizontal component and ``alpha`` exactly its elevation. Fossen (2011, eq. 8.16) composes the two angles
as rotations instead, ``V [cos(alpha) cos(beta), sin(beta), sin(alpha) cos(beta)]``; the two forms agree when
``alpha = 0``, which is every case in this project's scenarios.

Gauss-Markov speed: ``V(t) = V_mean + x(t)`` with ``x_dot + mu x = w``, ``w`` white noise scaled so the
stationary standard deviation of ``x`` is ``sigma``. Each step is the exact discretisation

    x[k+1] = exp(-mu h) x[k] + sigma sqrt(1 - exp(-2 mu h)) n[k],   n[k] ~ N(0, 1)

so the statistics do not depend on the step size. The output speed is ``V`` clipped to
``[speed_min, speed_max]``; the clip acts on the output only, so the process keeps its Gauss-Markov statistics.
The direction may wander the same way (``direction_sigma > 0``). Every step draws two normal numbers, speed
first, so the speed sequence for a seed does not change when direction wandering is switched on. The random
generator is numpy's PCG64; its state is part of :meth:`CurrentModel.get_state`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any, Literal

import numpy as np

from auvsim_vehicle.errors import ConfigError

CurrentMode = Literal["constant", "gauss_markov"]
MODES: tuple[str, ...] = ("constant", "gauss_markov")


def current_velocity_ned(speed: float, direction: float, vertical_angle: float = 0.0) -> tuple[float, float, float]:
    """NED current velocity (m/s) for a speed (m/s), a horizontal direction ``beta`` and a vertical angle
    ``alpha`` (rad, positive downwards); see the module docstring for the convention."""
    horizontal = speed * math.cos(vertical_angle)
    return (horizontal * math.cos(direction), horizontal * math.sin(direction), speed * math.sin(vertical_angle))


@dataclass(frozen=True)
class CurrentParameters:
    """Parameters of the current model (SI; angles in rad)."""

    mode: str = "constant"
    """``constant`` or ``gauss_markov``."""
    speed: float = 0.0
    """Mean current speed V, m/s (>= 0)."""
    direction: float = 0.0
    """Horizontal direction beta the current flows towards, rad from north towards east."""
    vertical_angle: float = 0.0
    """Vertical angle alpha, rad (positive: a downward component)."""
    mu: float = 0.05
    """Gauss-Markov rate of the speed, 1/s (> 0): the correlation time is 1/mu."""
    sigma: float = 0.01
    """Stationary standard deviation of the speed, m/s (>= 0)."""
    speed_min: float = 0.0
    """Lower bound of the output speed, m/s."""
    speed_max: float = 2.0
    """Upper bound of the output speed, m/s."""
    direction_mu: float = 0.01
    """Gauss-Markov rate of the direction wander, 1/s (> 0)."""
    direction_sigma: float = 0.0
    """Stationary standard deviation of the direction wander, rad (0: fixed direction)."""
    seed: int = 0
    """Seed of the random generator (>= 0); the same seed gives the same sequence."""

    def __post_init__(self) -> None:
        problems = []
        if self.mode not in MODES:
            problems.append(f"mode must be one of {list(MODES)}, got {self.mode!r}")
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("mode", "seed"):
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                problems.append(f"{f.name} must be a finite number, got {v!r}")
        if problems:
            raise ConfigError(problems, source="current parameters")
        if self.speed < 0:
            problems.append(f"speed must be >= 0 m/s, got {self.speed!r}")
        if self.speed_min < 0:
            problems.append(f"speed_min must be >= 0 m/s, got {self.speed_min!r}")
        if not self.speed_max >= self.speed_min:
            problems.append(f"speed_max ({self.speed_max!r}) must be >= speed_min ({self.speed_min!r})")
        for name in ("mu", "direction_mu"):
            if not getattr(self, name) > 0:
                problems.append(f"{name} must be > 0 1/s, got {getattr(self, name)!r}")
        for name in ("sigma", "direction_sigma"):
            if getattr(self, name) < 0:
                problems.append(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            problems.append(f"seed must be an integer >= 0, got {self.seed!r}")
        if problems:
            raise ConfigError(problems, source="current parameters")


class CurrentModel:
    """The current process: call :meth:`advance` once per step, read :meth:`velocity` in between."""

    def __init__(self, params: CurrentParameters):
        self.params = params
        self._seed = params.seed
        self._generator: np.random.Generator | None = None
        self.speed_deviation = 0.0
        self.direction_deviation = 0.0
        self.time = 0.0

    @property
    def _rng(self) -> np.random.Generator:
        # made when first needed: importing numpy.random takes 6 ms, and a constant current never draws
        if self._generator is None:
            self._generator = np.random.Generator(np.random.PCG64(self._seed))
        return self._generator

    @property
    def speed(self) -> float:
        """Current speed now (m/s), after the bounds."""
        p = self.params
        return min(max(p.speed + self.speed_deviation, p.speed_min), p.speed_max)

    @property
    def direction(self) -> float:
        """Horizontal direction now (rad)."""
        return self.params.direction + self.direction_deviation

    def velocity(self) -> tuple[float, float, float]:
        """NED current velocity now, m/s."""
        return current_velocity_ned(self.speed, self.direction, self.params.vertical_angle)

    def outputs(self) -> tuple[float, float, float, float, float]:
        """``(*velocity(), speed, direction)``, each computed once (the FMU's outputs at every step)."""
        speed, direction = self.speed, self.direction
        return (*current_velocity_ned(speed, direction, self.params.vertical_angle), speed, direction)

    def advance(self, h: float) -> None:
        """Advance the process by ``h`` seconds (exact discretisation; nothing changes in constant mode)."""
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"step size must be a finite number > 0, got {h!r}")
        self.time += h
        p = self.params
        if p.mode != "gauss_markov":
            return
        n_speed, n_dir = self._rng.standard_normal(2)
        self.speed_deviation = _gauss_markov_step(self.speed_deviation, p.mu, p.sigma, h, n_speed)
        self.direction_deviation = _gauss_markov_step(self.direction_deviation, p.direction_mu, p.direction_sigma, h, n_dir)

    def get_state(self) -> dict[str, Any]:
        """JSON-safe state: the process values, the time and the random generator's state."""
        return {
            "speed_deviation": self.speed_deviation,
            "direction_deviation": self.direction_deviation,
            "time": self.time,
            "rng": self._rng.bit_generator.state,
        }

    def set_state(self, state: dict[str, Any]) -> None:
        self.speed_deviation = float(state["speed_deviation"])
        self.direction_deviation = float(state["direction_deviation"])
        self.time = float(state["time"])
        self._rng.bit_generator.state = state["rng"]


def _gauss_markov_step(x: float, mu: float, sigma: float, h: float, n: float) -> float:
    phi = math.exp(-mu * h)
    return phi * x + sigma * math.sqrt(1.0 - phi * phi) * n
