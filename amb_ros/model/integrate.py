"""The classical fourth-order Runge-Kutta step, written once for every plant: the
Python plants (one trajectory as floats, many as arrays per state) and the compiled
kernels (``model.kernels``) call these two functions between their derivative's four
evaluations, k1 at t0, k2 and k3 at t0 + h/2, k4 at t0 + h:

    x2 = s + h/2 k1,  x3 = s + h/2 k2,  x4 = s + h k3,
    s(t0 + h) = s + h/6 (k1 + 2 (k2 + k3) + k4).
"""
from __future__ import annotations

from amb_ros.jit import Row, jitable


@jitable(inline=True)
def rk4_point(s: Row, k: Row, a: float, x: Row) -> None:
    """An RK4 stage's argument into ``x``: x = s + a k, entry by entry (a = h/2 or h)."""
    for i in range(len(s)):
        x[i] = s[i] + a * k[i]


@jitable(inline=True)
def rk4_combine(s: Row, k1: Row, k2: Row, k3: Row, k4: Row, h: float, x: Row) -> None:
    """The RK4 step's end into ``x``: x = s + h/6 (k1 + 2 (k2 + k3) + k4)."""
    h6 = h / 6.0
    for i in range(len(s)):
        x[i] = s[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i])
