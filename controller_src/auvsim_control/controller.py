"""The fuzzy sliding-mode region-tracking controller: parameters, one sample, and its sampling schedule.

:class:`Controller` puts together the region (:mod:`.region`), the reference (:mod:`.reference`), the sliding
variable and the equivalent control (:mod:`.sliding_mode`), the fuzzy gain (:mod:`.fuzzy`) and the nominal
model (:mod:`.nominal`). :class:`ReadableController` writes one sample with those building blocks, term by term
as MODEL.md states the law; :class:`Controller` runs the same sample as straight-line Python generated for its
parameter set (:mod:`.codegen`, :attr:`Controller.source`), which costs a fraction of it and gives the same
numbers (bit for bit but for the fuzzy gain's last few ulps; ``tests/test_controller_fast.py``).

Timing (the FMU and the plain loop follow it). The controller samples at the instants ``t_j = j T_s`` (integer
``j``, never an accumulated sum). :meth:`Controller.advance` ``(t, h, eta, nu)`` evaluates the control law at
every sample instant in ``(t, t + h]`` with the given measurements (zero-order hold) and the reference at that
instant; the outputs are those of the last sample. Before the first sample every measurement-dependent output
is zero (no control force) and ``eta_d`` is the reference at the start time.

Defaults (the paper's scenario on the ``odin_like`` vehicle, MODEL.md section 5) and why:

* ``kappa_r = 0.2 m``, ``epsilon = 0.1 rad``: the paper's region. ``sample_time = 0.01 s``: the communication step.
* One time scale for every outer loop: near the region the approach speed grows like
  ``alpha k 4 kappa^2 e`` with the distance ``e`` outside; ``alpha_position = 0.25 m/(N s)`` and
  ``k_position = 50 N/m^3`` make that 2 1/s, and so do ``alpha_attitude = 0.1 rad/(N m s)`` with
  ``k_attitude = 500 N m/rad^3`` (bands of 0.1 rad) and, in ``point`` mode, ``alpha k_point`` with
  ``k_point_position = 8 N/m`` and ``k_point_attitude = 20 N m/rad``. The stiff bands hold the attitude near
  the band edge when the nominal model over-estimates the restoring moment (25 %: within 8 % of the band).
* ``approach_speed_max = 0.4 m/s`` (a tanh saturation, see :func:`~.region.bound_region_vector`): MODEL.md
  suggests 0.5 m/s; with it the braking into the region asks ``M v_r_dot`` for about 180 N, with 0.4 m/s the
  transient peaks near 130 N, within the 200 N per axis of the vehicle's thrusters. ``approach_rate_max =
  0.2 rad/s``.
* ``region_force_max = 40 N`` (a fifth of a thruster axis; unbounded, the region force at the start, 1.9 m
  away, would be ``2 k d^3`` = 700 N) and ``region_moment_max = 5 N m`` (a tenth of the 50 N m axis).
* ``delta = 0.05`` (m/s, rad/s) and ``K_min``/``K_max`` = 5/60 N and 1/10 N m: the fuzzy output stays in
  ``[K_min + R/6, K_max - R/6]`` (R the range), i.e. 14.2 to 50.8 N and 2.5 to 8.5 N m. On the sliding surface
  K is about 14 N, so ``K/delta`` = 280 N s/m, a velocity loop with time constant ``M delta / K`` of about 0.6 s
  (well inside the discrete-time limits at 0.01 s); in the reaching phase K rises to 50 N.
* ``K_smc`` = 20 N and 3 N m, comparable to the fuzzy gain on the surface, so that the conventional modes
  track like the fuzzy one and the comparison is about chattering.
* ``s_scale = 0.2`` (m/s, rad/s): ``|s|`` beyond 0.1 is fully N or P. ``s_dot_scale`` = 0.5 m/s^2, 1 rad/s^2.
  Breakpoints: evenly spread partitions, (-0.5, 0, 0.5), (-0.6, -0.3, 0, 0.3, 0.6) and (0, 0.5, 1) (the
  paper's Figs. 2-4 are not in the text).
* ``derivative_filter_time = 0.03 s``: three samples; it smooths the difference quotients without a lag that
  matters on the loops' time scale of 0.5 s.

A sample never leaves the controller half-updated: measurements are checked first (finite, pitch away from
+-90 deg), the filter memories are committed only once ``tau`` is known to be finite, and a failure raises
``StateError``/``SingularityError`` (both ``ValueError``/``ArithmeticError``) with the state unchanged.
"""
from __future__ import annotations

import ast
import difflib
import functools
import inspect
import math
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from typing import Any, Literal, NamedTuple

from auvsim_vehicle.dynamics import check_finite
from auvsim_vehicle.errors import ConfigError, StateError
from auvsim_vehicle.kinematics import COS_THETA_MIN, check_theta
from auvsim_vehicle.parameters import VehicleParameters, finite_number, finite_vector

from .codegen import compile_sample
from .fuzzy import (
    DEFAULT_K_BREAKPOINTS,
    DEFAULT_S_BREAKPOINTS,
    DEFAULT_S_DOT_BREAKPOINTS,
    K_LABELS,
    S_DOT_LABELS,
    S_LABELS,
    FuzzyGain,
    breakpoint_problems,
)
from .nominal import nominal_model
from .reference import LineReference
from .region import Region, bound_region_vector, linear_error, pose_error
from .sliding_mode import DerivativeFilter, Frame, equivalent_control, switching_term

Mode = Literal["fuzzy_smc", "smc_sign", "smc_sat", "point"]
MODES: tuple[str, ...] = ("fuzzy_smc", "smc_sign", "smc_sat", "point")
"""Controller modes; see :mod:`.sliding_mode` for the switching term of each."""

Vec3 = tuple[float, float, float]
Vec6 = tuple[float, float, float, float, float, float]

_FORCE = ("N", "N", "N", "N.m", "N.m", "N.m")
_VEL = ("m/s", "m/s", "m/s", "rad/s", "rad/s", "rad/s")
_ACC = ("m/s2", "m/s2", "m/s2", "rad/s2", "rad/s2", "rad/s2")


def _p(default: Any, unit: str | tuple[str, ...] | None) -> Any:
    return field(default=default, metadata={"unit": unit})


@dataclass(frozen=True)
class ControllerParameters:
    """Parameters of the controller (SI units, radians). Every problem is reported at once as a ConfigError.

    The defaults run the paper's scenario (MODEL.md section 5) on the ``odin_like`` vehicle: the module
    docstring says why each was chosen, ``tests/test_closed_loop.py`` checks what they achieve.
    """

    mode: Mode = _p("fuzzy_smc", None)
    """Control law: fuzzy_smc (the paper), smc_sign, smc_sat (constant gain K_smc) or point (linear error)."""
    sample_time: float = _p(0.01, "s")
    """Sample time T_s of the control law, s (> 0); samples at the instants j T_s."""
    model_mismatch: float = _p(1.0, "1")
    """Factor on every inertia, damping and restoring coefficient of the nominal model (1: exact model)."""
    kappa_r: float = _p(0.2, "m")
    """Radius of the spherical position region about the moving centre, m (> 0)."""
    epsilon: Vec3 = _p((0.1, 0.1, 0.1), ("rad", "rad", "rad"))
    """Half-width of the attitude band of roll, pitch and yaw, rad (> 0)."""
    k_position: float = _p(50.0, "N/m3")
    """Gain of the position region potential, N/m^3 (> 0): dxi[:3] = 2 k max(0, f_p) d_eta[:3]."""
    k_attitude: float = _p(500.0, "N.m/rad3")
    """Gain of the attitude band potentials, N m/rad^3 (> 0): dxi[3+j] = 2 k max(0, f_j) d_eta[3+j]."""
    alpha_position: float = _p(0.25, "m/(N.s)")
    """Gain from the position region error to the approach velocity, m/(N s) (> 0)."""
    alpha_attitude: float = _p(0.1, "rad/(N.m.s)")
    """Gain from the attitude region error to the approach rate, rad/(N m s) (> 0)."""
    approach_speed_max: float = _p(0.4, "m/s")
    """Bound on the norm of the approach velocity alpha dxi[:3] relative to the moving centre, m/s (> 0)."""
    approach_rate_max: float = _p(0.2, "rad/s")
    """Bound on each Euler-angle approach rate alpha dxi[3+j], rad/s (> 0)."""
    region_force_max: float = _p(40.0, "N")
    """Bound on the norm of the region force dxi[:3] (NED; the body force J^T dxi has the same norm), N (> 0)."""
    region_moment_max: float = _p(5.0, "N.m")
    """Bound on each Euler-angle component of the region moment dxi[3+j], N m (> 0)."""
    k_point_position: float = _p(8.0, "N/m")
    """point mode: linear position error gain, N/m (> 0), replacing the region error."""
    k_point_attitude: float = _p(20.0, "N.m/rad")
    """point mode: linear attitude error gain, N m/rad (> 0), replacing the region error."""
    delta: Vec6 = _p((0.05, 0.05, 0.05, 0.05, 0.05, 0.05), _VEL)
    """Boundary layer of sat(s/delta) per DOF, m/s and rad/s (> 0)."""
    K_min: Vec6 = _p((5.0, 5.0, 5.0, 1.0, 1.0, 1.0), _FORCE)
    """Fuzzy gain universe lower end per DOF, N and N m (>= 0)."""
    K_max: Vec6 = _p((60.0, 60.0, 60.0, 10.0, 10.0, 10.0), _FORCE)
    """Fuzzy gain universe upper end per DOF, N and N m (>= K_min)."""
    K_smc: Vec6 = _p((20.0, 20.0, 20.0, 3.0, 3.0, 3.0), _FORCE)
    """Constant switching gain of smc_sign and smc_sat per DOF, N and N m (>= 0)."""
    s_scale: Vec6 = _p((0.2, 0.2, 0.2, 0.2, 0.2, 0.2), _VEL)
    """Normalisation of the fuzzy input s per DOF, m/s and rad/s (> 0)."""
    s_dot_scale: Vec6 = _p((0.5, 0.5, 0.5, 1.0, 1.0, 1.0), _ACC)
    """Normalisation of the fuzzy input s_dot per DOF, m/s^2 and rad/s^2 (> 0)."""
    s_breakpoints: Vec3 = _p(DEFAULT_S_BREAKPOINTS, ("1",) * 3)
    """Normalised breakpoints of the s sets N, Z, P in [-1, 1], increasing (shoulder, triangle, shoulder)."""
    s_dot_breakpoints: tuple[float, float, float, float, float] = _p(DEFAULT_S_DOT_BREAKPOINTS, ("1",) * 5)
    """Normalised breakpoints of the s_dot sets NB, NS, ZE, PS, PB in [-1, 1], increasing."""
    K_breakpoints: Vec3 = _p(DEFAULT_K_BREAKPOINTS, ("1",) * 3)
    """Normalised breakpoints of the gain sets S, M, B in [0, 1], increasing (0 maps to K_min, 1 to K_max)."""
    derivative_filter_time: float = _p(0.03, "s")
    """Time constant T_f of the low-pass on the backward differences giving s_dot and v_r_dot, s (>= 0)."""
    reference_start: Vec3 = _p((1.5, 0.0, -1.2), ("m", "m", "m"))
    """Centre of the moving region at t = 0, NED, m."""
    reference_velocity: Vec3 = _p((0.05, 0.0, 0.0), ("m/s", "m/s", "m/s"))
    """Velocity of the moving region's centre, NED, m/s."""
    reference_attitude: Vec3 = _p((0.0, 0.0, 0.0), ("rad", "rad", "rad"))
    """Desired zyx Euler angles (roll, pitch, yaw), constant, rad."""

    def __post_init__(self) -> None:
        problems: list[str] = []
        obj = object.__setattr__
        if not isinstance(self.mode, str) or self.mode not in MODES:
            near = difflib.get_close_matches(str(self.mode), MODES, n=1)
            hint = f" (did you mean {near[0]!r}?)" if near else ""
            problems.append(f"mode must be one of {list(MODES)}, got {self.mode!r}{hint}")
        typed = len(problems)
        for f in fields(self):
            if f.name == "mode":
                continue
            unit = f.metadata["unit"]
            value = getattr(self, f.name)
            if isinstance(unit, tuple):
                obj(self, f.name, finite_vector(value, len(unit), f.name, problems))
            else:
                obj(self, f.name, finite_number(value, f.name, problems))
        if len(problems) > typed:  # the value checks below need numbers
            raise ConfigError(problems, source="controller parameters")
        positive = [
            "sample_time", "model_mismatch", "kappa_r", "epsilon", "k_position", "k_attitude", "alpha_position",
            "alpha_attitude", "approach_speed_max", "approach_rate_max", "region_force_max",
            "region_moment_max", "k_point_position", "k_point_attitude", "delta", "s_scale", "s_dot_scale",
        ]  # fmt: skip
        for name in positive:
            _require(self, name, lambda x: x > 0, "> 0", problems)
        for name in ("K_min", "K_smc", "derivative_filter_time"):
            _require(self, name, lambda x: x >= 0, ">= 0", problems)
        bad = [i + 1 for i, (a, b) in enumerate(zip(self.K_min, self.K_max)) if not b >= a]
        if bad:
            problems.append(f"K_max must be >= K_min in every DOF; entries {bad} are not: "
                            f"K_min = {list(self.K_min)}, K_max = {list(self.K_max)}")
        problems += breakpoint_problems("s_breakpoints", self.s_breakpoints, len(S_LABELS), -1.0, 1.0)
        problems += breakpoint_problems("s_dot_breakpoints", self.s_dot_breakpoints, len(S_DOT_LABELS), -1.0, 1.0)
        problems += breakpoint_problems("K_breakpoints", self.K_breakpoints, len(K_LABELS), 0.0, 1.0)
        if problems:
            raise ConfigError(problems, source="controller parameters")


def _require(p: ControllerParameters, name: str, ok, need: str, problems: list[str]) -> None:
    value = getattr(p, name)
    unit = p.__dataclass_fields__[name].metadata["unit"]
    if isinstance(value, tuple):
        bad = [i + 1 for i, x in enumerate(value) if not ok(x)]
        if bad:
            problems.append(f"{name} must be {need} in every entry; entries {bad} are {[value[i - 1] for i in bad]}")
    elif not ok(value):
        problems.append(f"{name} must be {need} {unit}, got {value!r}")


#: A field of ControllerParameters and the docstring under it.
_FIELD_DOC = re.compile(r'^    (\w+): [^\n]*\n    """(.*?)"""', re.M | re.S)


@functools.cache
def field_docs() -> dict[str, str]:
    """The docstring written under each field of :class:`ControllerParameters` (the FMU's descriptions)."""
    source = __loader__.get_source(__name__) if __loader__ is not None else None
    if source is None:
        source = inspect.getsource(sys.modules[__name__])
    # the fields come before the class's first method; matched line by line, not parsed (parsing the class
    # took 0.8 ms of the controller FMU's 8 ms instantiation; tests/test_controller.py checks the two agree)
    start = source.index("\nclass ControllerParameters")
    end = source.index("\n    def ", start)
    return {name: " ".join((ast.literal_eval(f'"""{text}"""') if "\\" in text else text).split())
            for name, text in _FIELD_DOC.findall(source, start, end)}


class ControllerOutput(NamedTuple):
    """Everything one sample produces (all floats; frames as named)."""

    tau: tuple[float, ...]
    """Generalized force command at the body origin, body frame, N and N m (6)."""
    eta_d: tuple[float, ...]
    """Centre of the region and desired attitude at the sample instant, NED m and rad (6)."""
    s: tuple[float, ...]
    """Sliding variable s = nu - v_r, body frame, m/s and rad/s (6)."""
    K: tuple[float, ...]
    """Switching gain used (fuzzy or constant), N and N m (6)."""
    region_value: float
    """Position region function f_p = |eta[:3] - eta_d[:3]|^2 - kappa_r^2, m^2 (<= 0 inside the sphere)."""
    inside: float
    """1.0 when the pose is inside the whole region (sphere and every attitude band), else 0.0."""


class Controller:
    """The controller core: ``Controller(params, vehicle_params)``, then :meth:`advance` or :meth:`sample`.

    ``vehicle_params`` is the nominal vehicle (the plant's set by default in the FMU); ``params.model_mismatch``
    scales it (see :mod:`.nominal`).
    """

    def __init__(self, params: ControllerParameters, vehicle_params: VehicleParameters, start_time: float = 0.0):
        self.params = p = params
        self.model = nominal_model(vehicle_params, p.model_mismatch)
        self.region = Region(p.kappa_r, p.epsilon, p.k_position, p.k_attitude)
        self.reference = LineReference(p.reference_start, p.reference_velocity, p.reference_attitude)
        self.fuzzy: FuzzyGain | None = None
        if p.mode in ("fuzzy_smc", "point"):
            self.fuzzy = FuzzyGain(
                p.s_scale, p.s_dot_scale, p.K_min, p.K_max, p.s_breakpoints, p.s_dot_breakpoints, p.K_breakpoints
            )
        self._point = p.mode == "point"
        self._use_sign = p.mode == "smc_sign"
        self._s_filter = DerivativeFilter(6, p.derivative_filter_time)
        self._v_r_filter = DerivativeFilter(6, p.derivative_filter_time)
        self.source, self._sample = compile_sample(self)
        """:attr:`source`: the Python generated for these parameters, run by :meth:`sample`."""
        self._T = p.sample_time
        self._advanced_to, self._advanced_index = math.nan, 0  # the last advance's t + h and its last index
        self.reset(start_time)

    def reset(self, start_time: float = 0.0) -> None:
        """Forget every sample: zero outputs, ``eta_d`` at ``start_time`` (s), empty filter memories."""
        self.t_last: float | None = None
        self.n_samples = 0
        self._s_filter.reset()
        self._v_r_filter.reset()
        zero = (0.0,) * 6
        self.output = ControllerOutput(zero, self.reference.eta_d(start_time), zero, zero, 0.0, 0.0)

    # ----------------------------------------------------------------------------------------------------------

    def sample(self, t: float, eta: Sequence[float], nu: Sequence[float]) -> ControllerOutput:
        """Evaluate the control law at the instant ``t`` (s) for the pose ``eta`` (NED m, rad) and the body
        velocity ``nu`` (m/s, rad/s); return (and keep as :attr:`output`) everything it produces.

        The filtered differences use the interval since the previous sample. Raises ``StateError`` for
        non-finite measurements or a non-finite result, ``SingularityError`` at theta = +-90 deg, ``ValueError``
        if ``t`` does not come after the previous sample; the controller is then unchanged.

        Runs the straight-line code generated for these parameters (:attr:`source`, :mod:`.codegen`), which
        computes what :meth:`ReadableController.sample` computes, term by term.
        """
        return self._sample(self, t, eta, nu)

    def advance(self, t: float, h: float, eta: Sequence[float], nu: Sequence[float]) -> ControllerOutput:
        """Sample at every instant ``j T_s`` in ``(t, t + h]`` with the held measurements; return the outputs
        of the last sample (the previous outputs if the interval holds no sample instant).

        The instants are those of :func:`sample_indices`, computed inline (a step that starts where the
        previous one ended reuses its last index).
        """
        T = self._T
        if t == self._advanced_to:
            first = self._advanced_index
        else:
            x = t / T  # _last_index(t, T)
            first = round(x)
            if not abs(x - first) <= 1e-9 * (abs(x) if abs(x) > 1.0 else 1.0):
                first = math.floor(x)
        end = t + h
        x = end / T  # _last_index(t + h, T)
        last = round(x)
        if not abs(x - last) <= 1e-9 * (abs(x) if abs(x) > 1.0 else 1.0):
            last = math.floor(x)
        self._advanced_to = end
        self._advanced_index = last
        if last > first:
            sample = self._sample
            for j in range(first + 1, last + 1):
                sample(self, j * T, eta, nu)
        return self.output

    # ----------------------------------------------------------------------------------------------------------

    def get_state(self) -> dict[str, Any]:
        """JSON-safe copy of the memories: last sample time, sample count, both filters, the outputs."""
        return {
            "t_last": self.t_last,
            "n_samples": self.n_samples,
            "s_filter": self._s_filter.get_state(),
            "v_r_filter": self._v_r_filter.get_state(),
            "output": {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.output._asdict().items()},
        }

    def set_state(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`get_state`: the next sample continues exactly as it would have."""
        self.t_last = None if state["t_last"] is None else float(state["t_last"])
        self.n_samples = int(state["n_samples"])
        self._s_filter.set_state(state["s_filter"])
        self._v_r_filter.set_state(state["v_r_filter"])
        out = state["output"]
        self.output = ControllerOutput(
            **{k: (tuple(float(x) for x in v) if isinstance(v, list) else float(v)) for k, v in out.items()}
        )


class ReadableController(Controller):
    """The same controller with the control law written term by term as MODEL.md section 3 states it.

    The readable formulation: :class:`~.sliding_mode.Frame` for ``J``, :class:`~.region.Region` for the region
    error, :func:`~.region.bound_region_vector`, :class:`~.sliding_mode.DerivativeFilter`,
    :meth:`FuzzyGain.gain_vectorized <.fuzzy.FuzzyGain.gain_vectorized>` (numpy) and
    :func:`~.sliding_mode.switching_term`. :class:`Controller` runs code generated from it
    (:mod:`.codegen`) at a fraction of the cost; ``tests/test_controller_fast.py`` checks that the two agree
    (the fuzzy gain to rounding, everything else bit for bit). State, outputs and errors are the same.
    """

    def sample(self, t: float, eta: Sequence[float], nu: Sequence[float]) -> ControllerOutput:
        """:meth:`Controller.sample`, step by step: the region, the bounds, ``v_r``, ``s``, the filters, ``K``,
        the switching term and the equivalent control, each by its building block."""
        check_finite("eta", eta)
        check_finite("nu", nu)
        if self.t_last is not None and not t > self.t_last:
            raise ValueError(f"sample time must increase: t = {t!r} s after a sample at {self.t_last!r} s")
        if not abs(math.cos(eta[4])) >= COS_THETA_MIN:
            check_theta(eta[4])
        p = self.params
        dt = p.sample_time if self.t_last is None else t - self.t_last
        frame = Frame(eta[3], eta[4], eta[5])
        eta_d = self.reference.eta_d(t)
        d_eta = pose_error(eta, eta_d)
        rv = self.region.evaluate(d_eta)
        err = linear_error(d_eta, p.k_point_position, p.k_point_attitude) if self._point else rv.dxi
        w = bound_region_vector(
            err, p.approach_speed_max, p.approach_rate_max, p.alpha_position, p.alpha_attitude, smooth=True
        )
        f_region = frame.transpose_times(bound_region_vector(err, p.region_force_max, p.region_moment_max))
        e_dot = self.reference.eta_d_dot
        v_r = frame.inv_times([e_dot[i] - w[i] for i in range(6)])
        s = [nu[i] - v_r[i] for i in range(6)]
        s_dot = self._s_filter.estimate(s, dt)
        v_r_dot = self._v_r_filter.estimate(v_r, dt)
        K = self.fuzzy.gain_vectorized(s, s_dot) if self.fuzzy is not None else p.K_smc
        sw = switching_term(s, K, p.delta, self._use_sign)
        eq = equivalent_control(self.model, eta, nu, v_r, v_r_dot)
        tau = tuple(eq[i] + sw[i] - f_region[i] for i in range(6))
        if not all(map(math.isfinite, tau)):
            raise StateError(f"control law gave a non-finite tau = {list(tau)} for eta = {list(eta)}, "
                             f"nu = {list(nu)} at t = {t!r} s")
        self._s_filter.commit(s, s_dot)
        self._v_r_filter.commit(v_r, v_r_dot)
        self.t_last = t
        self.n_samples += 1
        self.output = ControllerOutput(tau, eta_d, tuple(s), tuple(K), rv.f_position, 1.0 if rv.inside else 0.0)
        return self.output

    def advance(self, t: float, h: float, eta: Sequence[float], nu: Sequence[float]) -> ControllerOutput:
        """:meth:`Controller.advance` through :func:`sample_indices` and :meth:`sample`."""
        T = self.params.sample_time
        for j in sample_indices(t, h, T):
            self.sample(j * T, eta, nu)
        return self.output


def sample_indices(t: float, h: float, sample_time: float) -> range:
    """Indices ``j`` of the sample instants ``j * sample_time`` in ``(t, t + h]``.

    A time within a relative 1e-9 of a sample instant counts as that instant, so ``t = k h`` with
    ``h = sample_time`` gives exactly one sample, ``k + 1``, despite rounding.
    """
    return range(_last_index(t, sample_time) + 1, _last_index(t + h, sample_time) + 1)


def _last_index(t: float, T: float) -> int:
    """Largest ``j`` with ``j T <= t`` (to a relative 1e-9)."""
    x = t / T
    n = round(x)
    if abs(x - n) <= 1e-9 * max(1.0, abs(x)):
        return int(n)
    return math.floor(x)
