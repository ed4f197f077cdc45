"""Rigid-body inertia and the Coriolis-centripetal matrix built from any symmetric inertia matrix.

Reference form (numpy, matrices as in Fossen 2011, ch. 3 and 6). The integrator uses the closed forms in
:mod:`auvsim_vehicle.dynamics`, which the tests check against these matrices.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .kinematics import S


def M_RB(mass: float, r_G: ArrayLike, I_O: ArrayLike) -> NDArray[np.float64]:
    """Rigid-body inertia matrix about the body origin CO.

    ``I_O`` is the inertia tensor about CO (not about the centre of gravity); ``r_G`` the centre of
    gravity in the body frame.
    """
    r_G = np.asarray(r_G, dtype=float)
    out = np.zeros((6, 6))
    out[:3, :3] = mass * np.eye(3)
    out[:3, 3:] = -mass * S(r_G)
    out[3:, :3] = mass * S(r_G)
    out[3:, 3:] = np.asarray(I_O, dtype=float)
    return out


def C_from_M(M: ArrayLike, nu: ArrayLike) -> NDArray[np.float64]:
    """Coriolis-centripetal matrix of a symmetric 6x6 inertia matrix ``M`` (Fossen 2011, Thm. 3.2).

    ``C(nu) = [[0, -S(M11 nu1 + M12 nu2)], [-S(M11 nu1 + M12 nu2), -S(M21 nu1 + M22 nu2)]]``, which is
    skew-symmetric, so ``x @ C(x) @ x == 0`` for every x. Applies to ``M_RB`` (giving ``C_RB``) and to
    ``M_A`` (giving ``C_A``).
    """
    M = np.asarray(M, dtype=float)
    nu = np.asarray(nu, dtype=float)
    a = M[:3, :3] @ nu[:3] + M[:3, 3:] @ nu[3:]
    b = M[3:, :3] @ nu[:3] + M[3:, 3:] @ nu[3:]
    out = np.zeros((6, 6))
    out[:3, 3:] = -S(a)
    out[3:, :3] = -S(a)
    out[3:, 3:] = -S(b)
    return out
