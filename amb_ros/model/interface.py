"""What every plant model offers the code that steps it (the plant node, the core
loop, the analyses): ``Plant``, a ``typing.Protocol`` that each plant class
implements in full (``test/test_interfaces_core.py``). Where the kinds really differ,
a capability says so instead of a missing method:

- ``theta_index``: the state index of the shaft angle, None for a model without one
  (Voronkov's dimensionless 1991 model: no spin, no faults, no protection);
- ``probe_planes``: the probes read their own planes (the flexible rotor) rather than
  the bearings';
- ``contact``: the backup bearing's contact state (``touchdown.ContactState``), None
  for a hard stop or no backup bearing.
"""
from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol, runtime_checkable


@runtime_checkable
class Plant(Protocol):
    """A plant model: a state vector ``s`` (a list of ``n_states`` floats) advanced by
    ``step`` under the ten coil voltages (z+, z-, xa+, ..., yb-) [V]."""

    n_states: int
    theta_index: int | None
    probe_planes: bool
    contact: object                 # touchdown.ContactState or None
    hard_stops: int                 # sub-steps at the hard stop (stiffness exceeded)
    v_lo: list[float]               # the amplifiers' lowest voltage per coil [V]
    v_hi: list[float]

    def state(self, positions: Sequence[float] = ..., velocities: Sequence[float] = ...,
              *args: object, **kw: object) -> list[float]:
        """A state from the five bearing-plane positions [m] and velocities [m/s]."""

    def positions(self, s: Sequence[float]) -> list[float]:
        """z, xa, ya, xb, yb [m] at the bearing planes."""

    def velocities(self, s: Sequence[float]) -> list[float]:
        """Their rates [m/s]."""

    def currents(self, s: Sequence[float]) -> list[float]:
        """The ten coil currents [A]."""

    def clip(self, v: Sequence[float]) -> list[float]:
        """The voltages ``v`` within the amplifiers' limits."""

    def step(self, s: Sequence[float], t: float, v: Sequence[float], dt: float,
             substeps: int = 1) -> tuple[list[float], tuple[bool, bool, bool]]:
        """(state at t + dt, (contact z, A, B)) with ``v`` held for ``dt`` [s]."""
