"""Compiled RK4 sub-steps of the plants (numba, cached to disk: compiled once per
machine), the hot path of every step. The rigid rotor's kernel compiles the very
derivative its Python step calls (``model.rigid.rigid_derivative``), the flexible one's
``model.modal.modal_derivative``, and both the RK4 of ``model.integrate``: the same state
bit for bit as the Python steps.

What they cover is the plants' common path: magnets, coils, gravity, unbalance,
gyroscopics, an external load. The backup bearing's contact model (forces from a
stateful ``touchdown.ContactState``) stays in Python: a plant with
``touchdown.model: contact`` steps in Python.

``available()`` tells whether numba could be imported; without it the plants step in
their own Python code. Importing this module imports numba (about half a second):
the plants import it only when they are built with ``kernel: compiled``.
"""
from __future__ import annotations

import math

import numpy as np

from amb_ros.jit import available, compiled, jitable  # noqa: F401 (available: re-export)
from amb_ros.jit import cache_ready as jit_cache_ready
from amb_ros.model.integrate import rk4_combine, rk4_point
from amb_ros.model.modal import modal_at, modal_derivative, modal_project
from amb_ros.model.rigid import Q_ME, Q_PHASE, rigid_derivative


# ------------------------------------------------------------------ rigid rotor
# c, q: the rigid rotor's constant rows (model.rigid: C_*, Q_*)


@jitable
def _rigid_stage(x, v, om, dom, c, q, load, loaded, con, d):
    """model.rigid.rigid_derivative at the state x, the unbalance's angle taken there."""
    cs = sn = 0.0
    if q[Q_ME] != 0.0:
        th = x[20] + q[Q_PHASE]
        cs, sn = math.cos(th), math.sin(th)
    rigid_derivative(x, v, om, dom, cs, sn, c, q, load, loaded, con, False, d)


@compiled
def rigid_rk4(s: np.ndarray, v: np.ndarray, h: float, w: np.ndarray, c: np.ndarray, q: np.ndarray,
              load: np.ndarray, loaded: bool) -> np.ndarray:
    """One RK4 sub-step of length h (NonlinearPlant._rk4) without the contact model;
    w = (om, dom) at t0, t0 + h/2 and t0 + h."""
    n = s.shape[0]
    con = np.zeros(4)
    k1, k2, k3, k4, x = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    _rigid_stage(s, v, w[0], w[1], c, q, load, loaded, con, k1)
    rk4_point(s, k1, 0.5 * h, x)
    _rigid_stage(x, v, w[2], w[3], c, q, load, loaded, con, k2)
    rk4_point(s, k2, 0.5 * h, x)
    _rigid_stage(x, v, w[2], w[3], c, q, load, loaded, con, k3)
    rk4_point(s, k3, h, x)
    _rigid_stage(x, v, w[4], w[5], c, q, load, loaded, con, k4)
    rk4_combine(s, k1, k2, k3, k4, h, x)
    return x


# ------------------------------------------------------------------ flexible rotor
# Pb, gv, G, Kd, Cd: the modal matrices (FlexiblePlant.modal_args; model.modal)


@compiled
def flexible_rk4(s: np.ndarray, v: np.ndarray, h: float, w: np.ndarray, c: np.ndarray,
                 q: np.ndarray, load: np.ndarray, loaded: bool, Pb: np.ndarray, gv: np.ndarray,
                 G: np.ndarray, Kd: np.ndarray, Cd: np.ndarray, nm: int) -> np.ndarray:
    """One RK4 sub-step of the flexible plant (FlexiblePlant.step's)."""
    n = s.shape[0]
    pv, con = np.empty(10), np.zeros(4)
    k1, k2, k3, k4, x = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    f = modal_derivative
    f(s, v, w[0], w[1], c, q, load, loaded, con, False, Pb, gv, G, Kd, Cd, nm, pv, k1)
    rk4_point(s, k1, 0.5 * h, x)
    f(x, v, w[2], w[3], c, q, load, loaded, con, False, Pb, gv, G, Kd, Cd, nm, pv, k2)
    rk4_point(s, k2, 0.5 * h, x)
    f(x, v, w[2], w[3], c, q, load, loaded, con, False, Pb, gv, G, Kd, Cd, nm, pv, k3)
    rk4_point(s, k3, h, x)
    f(x, v, w[4], w[5], c, q, load, loaded, con, False, Pb, gv, G, Kd, Cd, nm, pv, k4)
    rk4_combine(s, k1, k2, k3, k4, h, x)
    return x


@compiled
def flexible_at(s: np.ndarray, rows: np.ndarray, nm: int, velocity: bool) -> np.ndarray:
    """model.modal.modal_at as a new array: (z, xa, ya, xb, yb) at the planes of ``rows``
    (Pb or Ps), displacements or velocities."""
    out = np.empty(5)
    modal_at(s, rows, nm, velocity, out, 0)
    return out


@compiled
def flexible_project(s: np.ndarray, nm: int, Pb: np.ndarray, Pinv: np.ndarray, c_a: float,
                     c_r: float, e: float, clamp: bool) -> tuple[bool, bool, bool]:
    """model.modal.modal_project in place on ``s`` without the contact model (one
    restitution e); returns (axial, A, B) contact."""
    return modal_project(s, nm, Pb, Pinv, c_a, e, c_r, e, clamp, np.empty(10))


def cache_ready() -> bool:
    """True when numba's disk cache holds every plant kernel of this module (their first
    call loads them instead of compiling them: ``jit.cache_ready``)."""
    return jit_cache_ready((rigid_rk4, flexible_rk4, flexible_project, flexible_at))
