"""Tolerances for engines that start every connection at the value its source had before initialization
(fmpy.ssp, fmpy's container FMU) against our master, which hands each input its source's output after
initialization. In the paper's scenario the only such output away from zero is the current's velocity, so the
difference is the effect of 10 ms without current at the start; tests/test_other_engines.py explains the
numbers (the measured peaks with a margin of about 2.5)."""
from __future__ import annotations

import numpy as np

#: max abs difference over the run, per signal group
PEAK = {"plant.eta": 5e-5, "plant.nu": 1.5e-4, "plant.tau_applied": 0.05, "controller.tau": 0.05}
#: the fuzzy gain after the first second (it reacts to the sliding variable within the first samples)
K_AFTER_1S = 5e-3
#: position difference at 20 s (the transient is damped out; the attitude offset is not, inside its band)
POSITION_AT_END = 5e-6


def group_max(other: np.ndarray, ref: np.ndarray, rows: slice = slice(None)) -> dict[str, float]:
    """Max abs difference per signal group (``plant.eta``, ``controller.K``, ...) of two row-aligned arrays."""
    groups: dict[str, float] = {}
    for c in other.dtype.names[1:]:
        g = c.split("[")[0]
        groups[g] = max(groups.get(g, 0.0), float(np.max(np.abs(other[c][rows] - ref[c][rows]))))
    return groups


def check_zero_start_difference(other: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """Assert that ``other`` differs from ``ref`` (rows aligned, both without the row at t_0) only as the
    zero-start convention explains; return the per-group maxima."""
    diff = group_max(other, ref)
    assert diff["current.v_current"] == 0.0, diff
    for group, tol in PEAK.items():
        assert diff[group] <= tol, (group, diff)
    assert group_max(other, ref, slice(100, None))["controller.K"] <= K_AFTER_1S, diff
    end = max(abs(other[f"plant.eta[{i}]"][-1] - ref[f"plant.eta[{i}]"][-1]) for i in (1, 2, 3))
    assert end <= POSITION_AT_END, end
    # the transient is real (without the current at t_0 the engines agree exactly)
    assert diff["plant.eta"] > 1e-6, diff
    return diff
