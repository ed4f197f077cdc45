"""The figures of one run, drawn with :mod:`.raster` from the decimated rows (:class:`FigureTap` collects them
while the run records)."""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .data import (
    DOF_NAMES, FORCE_NAMES, Decimator, FigureSettings, GainSurface, RunData, controller_parameters, entry_row,
    gain_surfaces, read_run, xyz,
)


def _instants(n_rows: int, n: int = 6) -> np.ndarray:
    return np.linspace(0, n_rows - 1, n).round().astype(int)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _span(s: FigureSettings, data: RunData | None) -> tuple[float, float]:
    if s.stop_time is not None:
        return s.start_time, s.stop_time
    return float(data.rows["time"][0]), float(data.rows["time"][-1])


def _box(s: FigureSettings, data: RunData | None) -> tuple[np.ndarray, np.ndarray]:
    """Where the run goes: the reference line over the run and the start, padded by the region."""
    t0, t1 = _span(s, data)
    pts = np.vstack((s.reference(np.linspace(t0, t1, 3)), np.asarray(s.eta0[:3], dtype=float)))
    if data is not None and s.stop_time is None:
        pts = np.vstack((pts, xyz(data.rows, "plant.eta")))
    return pts.min(axis=0) - 1.4 * s.kappa_r, pts.max(axis=0) + 1.4 * s.kappa_r


def _ring(kappa: float, n: int = 121) -> tuple[np.ndarray, np.ndarray]:
    th = np.linspace(0, 2 * np.pi, n)
    return kappa * np.cos(th), kappa * np.sin(th)


def draw_region(data: RunData, s: FigureSettings, surfaces: list[GainSurface], path: Path) -> Path:
    """The vehicle relative to the moving centre, the sphere and the attitude bands drawn to scale."""
    from .raster import Page

    d, kappa = data.rows, s.kappa_r
    rel = xyz(d, "plant.eta") - xyz(d, "controller.eta_d")
    e = entry_row(d, kappa)
    page = Page(1000, 760)
    page.title(f"Region tracking, controller mode {s.mode}")
    lim = 1.6 * kappa
    cx, cy = _ring(kappa)
    vc = s.current_ned()
    for rect, (i, j), names, title in (
            ((0.08, 0.5, 0.46, 0.9), (1, 0), ("y - y_d, east [m]", "x - x_d, north [m]"),
             "(a) horizontal plane, relative to the moving centre"),
            ((0.58, 0.5, 0.96, 0.9), (1, 2), ("y - y_d, east [m]", "z - z_d, down [m]"),
             "(b) vertical plane, relative to the moving centre")):
        ax = page.axes(rect, (-lim, lim), (lim, -lim) if j == 2 else (-lim, lim), equal=True)
        ax.fill(cx, cy, "tab:green", 0.12)
        ax.line(cx, cy, "tab:green", 1.2, label=f"sphere, {kappa:g} m")
        stop = len(d) if e is None else e + 1
        ax.line(rel[:stop, i], rel[:stop, j], "grey", 1.0, label="approach")
        if e is not None:
            ax.line(rel[e:, i], rel[e:, j], "tab:blue", 1.3, label="after entry")
            ax.markers(rel[-1:, i], rel[-1:, j], "tab:blue", 5, label="at the end")
        ax.markers([0], [0], "tab:green", 9, shape="+")
        if np.hypot(vc[i], vc[j]) > 1e-12:  # the current's direction in this plane
            a = np.array([vc[i], vc[j]]) / np.hypot(vc[i], vc[j]) * 0.4 * kappa
            x0, y0 = -0.9 * lim, (0.8 if j == 2 else -0.8) * lim
            ax.arrow(x0, y0, x0 + a[0], y0 + a[1])
            ax.text(x0, y0 + (0.13 if j == 2 else -0.13) * lim, "current", color="tab:red", data=True)
        ax.finish(names[0], names[1], title, legend="upper right" if j == 0 else None)
    t = d["time"]
    t0, t1 = _span(s, data)
    ax = page.axes((0.08, 0.07, 0.46, 0.4), (t0, t1), (0, 1.6 * kappa))
    ax.hspan(0, kappa)
    ax.hline(kappa, "tab:green", 1.0, label=f"kappa_r = {kappa:g} m")
    ax.hline(kappa + 0.01, "tab:orange", 1.2, style=":", label="kappa_r + 1 cm")
    ax.line(t, np.linalg.norm(rel, axis=1), "tab:blue", 1.3)
    ax.text(0.02, 0.06, "never within kappa_r + 1 cm" if e is None else f"within kappa_r + 1 cm from {t[e]:.2f} s")
    ax.finish("time [s]", "|p - p_d| [m]", "(c) distance to the centre (close-up)", legend="upper right")
    eps = float(min(s.epsilon))
    att = _wrap(np.column_stack([d[f"plant.eta[{i}]"] - d[f"controller.eta_d[{i}]"] for i in (4, 5, 6)]))
    ax = page.axes((0.58, 0.07, 0.96, 0.4), (t0, t1), (-1.6 * max(s.epsilon), 1.6 * max(s.epsilon)))
    ax.hspan(-eps, eps)
    ax.hline(eps, "tab:green", 1.0, label=f"band +-{eps:g} rad")
    ax.hline(-eps, "tab:green", 1.0)
    for k, (name, style) in enumerate(zip(("roll", "pitch", "yaw"), ("-", "--", "-."))):
        ax.line(t, att[:, k], ("tab:blue", "tab:orange", "tab:purple")[k], 1.2, style, label=name)
    ax.finish("time [s]", "attitude error [rad]", "(d) attitude errors and their bands", legend="lower right",
              legend_columns=2)
    return page.save(path)


def draw_trajectory_3d(data: RunData, s: FigureSettings, surfaces: list[GainSurface], path: Path) -> Path:
    """The paper's Fig. 5: the path and the region at six instants, on equal axes (a sphere looks round)."""
    from .raster import Axes, Box3D, Page

    d, kappa = data.rows, s.kappa_r
    p = xyz(d, "plant.eta")
    t0, t1 = _span(s, data)
    times = np.linspace(t0, t1, 6)
    c = s.reference(times)
    lo, hi = _box(s, data)
    lo, hi = np.minimum(lo, p.min(axis=0)), np.maximum(hi, p.max(axis=0))
    vc = s.current_ned()
    p0 = np.asarray(s.eta0[:3], dtype=float)
    if np.linalg.norm(vc) > 0:
        arrow = vc / np.linalg.norm(vc) * 0.6
        lo, hi = np.minimum(lo, p0 - arrow - 0.1), np.maximum(hi, p0 - arrow + 0.1)
    page = Page(900, 520)
    page.title(f"3-D trajectory and the moving region (sphere of {kappa:g} m at six instants), equal axes")
    box = Box3D(page, (0.1, 0.14, 0.88, 0.86), lo, hi, elev=24, azim=-58)
    box.frame(("x north [m]", "y east [m]", "z down [m]"), n_ticks=(6, 3, 3))
    u = np.linspace(0, 2 * np.pi, 25)
    for ci in c:
        for lat in np.linspace(-60, 60, 5) * np.pi / 180:  # parallels
            box.line(ci + kappa * np.column_stack((np.cos(u) * np.cos(lat), np.sin(u) * np.cos(lat),
                                                   np.full_like(u, np.sin(lat)))), "tab:green", 0.5, alpha=0.7)
        for lon in np.linspace(0, np.pi, 4, endpoint=False):  # meridians
            box.line(ci + kappa * np.column_stack((np.cos(u) * np.cos(lon), np.cos(u) * np.sin(lon), np.sin(u))),
                     "tab:green", 0.5, alpha=0.7)
    box.line(s.reference(np.array([t0, t1])), "tab:green", 1.0, "--")
    box.line(p, "tab:blue", 1.4)
    k = np.searchsorted(d["time"], times).clip(0, len(d) - 1)
    box.markers(p[k], "tab:blue", 3)
    box.markers([p0], "k", 6, shape="x")
    if np.linalg.norm(vc) > 0:
        box.line([p0 - arrow, p0], "tab:red", 1.4)
        box.markers([p0 - arrow * 0.02], "tab:red", 3)
    legend = Axes(page, (0.02, 0.03, 0.4, 0.4), (0, 1), (0, 1))
    legend.legend_items = [("centre of the region", {"kind": "line", "color": "tab:green", "width": 1.0,
                                                      "style": "--"}),
                           ("AUV", {"kind": "line", "color": "tab:blue", "width": 1.4, "style": "-"}),
                           ("start", {"kind": "marker", "color": "k", "shape": "x", "size": 6})]
    if np.linalg.norm(vc) > 0:
        legend.legend_items.append((f"current {np.linalg.norm(vc):.3g} m/s, towards the start",
                                    {"kind": "line", "color": "tab:red", "width": 1.4, "style": "-"}))
    legend._legend("lower left", 1)
    return page.save(path)


def draw_planes(data: RunData, s: FigureSettings, surfaces: list[GainSurface], path: Path) -> Path:
    """The paper's Fig. 6: the XY plane (y stretched so that the drift shows) and the YZ and XZ planes."""
    from .raster import Page

    d, kappa = data.rows, s.kappa_r
    p = xyz(d, "plant.eta")
    t0, t1 = _span(s, data)
    times = np.linspace(t0, t1, 6)
    c = s.reference(times)
    line = s.reference(np.array([t0, t1]))
    p0 = np.asarray(s.eta0[:3], dtype=float)
    lo, hi = _box(s, data)
    lo, hi = np.minimum(lo, p.min(axis=0) - 0.05), np.maximum(hi, p.max(axis=0) + 0.05)
    k = np.searchsorted(d["time"], times).clip(0, len(d) - 1)
    cx, cy = _ring(kappa, 73)
    page = Page(1000, 620)
    stretch = max(1, round((hi[0] - lo[0]) / (hi[1] - lo[1]) / 3.4))
    panels = (((0.07, 0.58, 0.98, 0.94), (0, 1), False,
               f"(a) XY plane, y stretched {stretch}x (the ellipses are the {kappa:g} m region)"),
              ((0.07, 0.08, 0.33, 0.48), (1, 2), True, "(b) YZ plane, to scale"),
              ((0.42, 0.08, 0.98, 0.48), (0, 2), True, "(c) XZ plane, to scale"))
    for rect, (i, j), equal, title in panels:
        ylim = (hi[j], lo[j]) if j == 2 else (lo[j], hi[j])
        xlim = (lo[i], hi[i])
        if equal:  # widen the shorter range so that the panel's shape holds both at one scale
            w_px, h_px = (rect[2] - rect[0]) * page.width, (rect[3] - rect[1]) * page.height
            need = (hi[i] - lo[i]) / w_px, (hi[j] - lo[j]) / h_px
            u = max(need)
            mx, my = (lo[i] + hi[i]) / 2, (lo[j] + hi[j]) / 2
            xlim = (mx - u * w_px / 2, mx + u * w_px / 2)
            ylim = (my + u * h_px / 2, my - u * h_px / 2) if j == 2 else (my - u * h_px / 2, my + u * h_px / 2)
        ax = page.axes(rect, xlim, ylim)
        for ci in c:
            ax.line(ci[i] + cx, ci[j] + cy, "tab:green", 0.8)
        ax.line(line[:, i], line[:, j], "tab:green", 1.0, "--", label="centre of the region")
        ax.line(p[:, i], p[:, j], "tab:blue", 1.3, label="AUV")
        ax.markers(p[k, i], p[k, j], "tab:blue", 3)
        ax.markers([p0[i]], [p0[j]], "k", 7, shape="x", label="start")
        names = ("x north [m]", "y east [m]", "z down [m]")
        ax.finish(names[i], names[j], title, legend="upper left" if not equal else None, legend_columns=3)
    return page.save(path)


def draw_tau(data: RunData, s: FigureSettings, surfaces: list[GainSurface], path: Path) -> Path:
    """The applied force and moment: each DOF's band of values per pixel (chattering fills a band)."""
    from .raster import Page, symlog

    page = Page(1000, 560)
    t0, t1 = _span(s, data)
    for rect, dofs, unit, thresh, title in (((0.09, 0.56, 0.98, 0.93), (1, 2, 3), "N", 1.0,
                                             "applied force (body frame)"),
                                            ((0.09, 0.1, 0.98, 0.47), (4, 5, 6), "N m", 0.1,
                                             "applied moment (body frame)")):
        values = np.concatenate([data.envelope(f"plant.tau_applied[{i}]")[1] for i in dofs])
        top = max(10 * thresh, float(np.nanmax(np.abs(values))) * 1.3)
        ax = page.axes(rect, (t0, t1), (-top, top), yscale=symlog(thresh))
        for i, style, color in zip(dofs, ("-", "--", "-."), ("tab:blue", "tab:orange", "tab:green")):
            t, y = data.envelope(f"plant.tau_applied[{i}]")
            ax.line(t, y, color, 0.9, style, label=f"{FORCE_NAMES[i - 1]} ({DOF_NAMES[i - 1]})")
        ax.finish("time [s]" if unit == "N m" else "", f"[{unit}], symlog", title, legend="upper right",
                  legend_columns=3)
    return page.save(path)


def draw_gain(data: RunData, s: FigureSettings, surfaces: list[GainSurface], path: Path) -> Path:
    """The fuzzy gain surface ``K(s, s_dot)`` of a translational and a rotational DOF beside ``K(t)``."""
    from .raster import Page, colorbar, colorize

    page = Page(1000, 720)
    t0, t1 = _span(s, data)
    p = controller_parameters(s)
    top = p.K_max if surfaces else p.K_smc
    left = 0.48 if surfaces else 0.08
    for row, sf in enumerate(surfaces):
        rect = (0.08, 0.56 - row * 0.48, 0.33, 0.93 - row * 0.48)
        ax = page.axes(rect, (sf.s[0], sf.s[-1]), (sf.s_dot[0], sf.s_dot[-1]))
        ax.image(colorize(sf.K, sf.K.min(), sf.K.max()), (sf.s[0], sf.s[-1], sf.s_dot[0], sf.s_dot[-1]))
        vel, acc = ("m/s", "m/s^2") if sf.dof <= 3 else ("rad/s", "rad/s^2")
        ax.finish(f"s [{vel}]", f"s_dot [{acc}]", f"fuzzy gain K(s, s_dot), {DOF_NAMES[sf.dof - 1]}", grid=False)
        colorbar(page, (0.345, rect[1], 0.365, rect[3]), sf.K.min(), sf.K.max(),
                 f"K [{'N' if sf.dof <= 3 else 'N m'}]")
    for row, (dofs, unit) in enumerate((((1, 2, 3), "N"), ((4, 5, 6), "N m"))):
        rect = (left, 0.56 - row * 0.48, 0.98, 0.93 - row * 0.48)
        ax = page.axes(rect, (t0, t1), (0, 1.1 * max(top[i - 1] for i in dofs)))
        for i, style, color in zip(dofs, ("-", "--", "-."), ("tab:blue", "tab:orange", "tab:green")):
            t, y = data.envelope(f"controller.K[{i}]")
            ax.line(t, y, color, 0.9, style, label=DOF_NAMES[i - 1])
        what = "forces" if unit == "N" else "moments"
        note = "" if surfaces or row else f" (mode {s.mode}: constant K)"
        ax.finish("time [s]", f"K [{unit}]", f"K(t) over the run, {what}{note}", legend="upper right",
                  legend_columns=3)
    return page.save(path)


#: A run's figures: (file name, drawing function)
RUN_FIGURES: tuple[tuple[str, Any], ...] = (
    ("region.png", draw_region), ("trajectory_3d.png", draw_trajectory_3d), ("planes_xy_yz.png", draw_planes),
    ("tau.png", draw_tau), ("gain_K.png", draw_gain))


def draw_run(data: RunData, settings: FigureSettings, out: str | Path) -> list[Path]:
    """Draw the figures of one run into ``out``; return their paths."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    surfaces = gain_surfaces(settings)
    return [fn(data, settings, surfaces, out / name) for name, fn in RUN_FIGURES]


def scenario_figures(csv: str | Path, out: str | Path, kappa_r: float | None = None,
                     settings: FigureSettings | None = None) -> list[Path]:
    """Write the figures of a run's results CSV into ``out``; return their paths."""
    settings = settings or FigureSettings(kappa_r=0.2 if kappa_r is None else kappa_r)
    return draw_run(read_run(csv), settings, out)


class FigureTap:
    """The figures of a run, from the rows as the run records them: a row recorder's tap (:meth:`open`,
    :meth:`add`) that keeps a :class:`Decimator`; :meth:`finish` draws the figures (the results file is not read
    back)."""

    def __init__(self, out: str | Path, expected_rows: int):
        self.out = Path(out)
        self.decimator = Decimator(expected_rows)
        self.settings: FigureSettings | None = None
        self.usable = True

    def configure(self, settings: FigureSettings) -> None:
        self.settings = settings

    def open(self, columns: Sequence[str]) -> None:
        try:
            self.decimator.open(columns)
        except KeyError:  # not the paper's signals: no figures
            self.usable = False

    def add(self, block: np.ndarray) -> None:
        if self.usable:
            self.decimator.add(block)

    def finish(self) -> list[Path]:
        """Draw the figures; their paths (none for a system without the paper's signals)."""
        if not self.usable or self.settings is None:
            return []
        data = self.decimator.result()
        return draw_run(data, self.settings, self.out) if len(data.rows) > 1 else []


