"""The sampled-data loop of the node graph, without ROS: the reference the graph is
checked against, and the fast path for studies.

At step k (time t_k = t0 + k dt) the plant's state s_k is measured by the sensors,
each law turns the measurements into coil voltages v_k, and the plant integrates
to s_k+1 with v_k held. The node graph runs exactly this order in lockstep.
"""
from __future__ import annotations


from collections.abc import Sequence
from typing import TYPE_CHECKING
import numpy as np

if TYPE_CHECKING:
    from amb_ros.control.laws import Law
    from amb_ros.model.interface import Plant
    from amb_ros.model.sensors import Keyphasor, SensorModel


def run_loop(plant: Plant, sensors: SensorModel, axial_law: Law, radial_law: Law,
             s0: Sequence[float], dt: float, steps: int, substeps: int = 1, t0: float = 0.0,
             theta_index: int | None = None, keyphasor: Keyphasor | None = None) -> dict:
    """Returns a dict of arrays: t (steps+1), positions/velocities (steps+1, 5),
    currents (steps+1, 10), measured (steps+1, 5), voltages (steps, 10) as applied
    by the amplifier, contact (steps, 3), theta (steps+1). ``keyphasor``
    (model.sensors.Keyphasor) feeds a radial law that has ``sync`` (unbalance
    control), as the sensors node does."""
    s = list(s0)
    n = steps
    T = t0 + dt * np.arange(n + 1)
    P, Vel, I, M = (np.empty((n + 1, 5)), np.empty((n + 1, 5)), np.empty((n + 1, 10)),
                    np.empty((n + 1, 5)))
    U, C = np.empty((n, 10)), np.zeros((n, 3), dtype=bool)
    TH = np.zeros(n + 1)
    # a flexible rotor is read at its probe nodes, a rigid one at its bearing planes
    probe = plant.probe_positions if plant.probe_planes else None
    probe_v = plant.probe_velocities if plant.probe_planes else None
    for k in range(n + 1):
        t = T[k]
        pos, vel, cur = plant.positions(s), plant.velocities(s), plant.currents(s)
        P[k], Vel[k], I[k] = pos, vel, cur
        th = s[theta_index] if theta_index is not None else 0.0
        TH[k] = th
        if probe is not None:
            mp, mv, mc = sensors.measure(probe(s), probe_v(s), cur, th)
        else:
            mp, mv, mc = sensors.measure(pos, vel, cur, th)
        if keyphasor is not None:
            kp = keyphasor.measure(t, th % (2.0 * np.pi))
            radial_law.sync(*kp)
        M[k] = mp
        if k == n:
            break
        v = (axial_law.step(t, mp[:1], mv[:1], mc[:2])
             + radial_law.step(t, mp[1:], mv[1:], mc[2:]))
        U[k] = plant.clip(v)
        s, C[k] = plant.step(s, t, v, dt, substeps)
    return {'t': T, 'positions': P, 'velocities': Vel, 'currents': I, 'measured': M,
            'voltages': U, 'contact': C, 'state': s, 'theta': TH}
