"""The sensors' step without ROS: what the sensors node wraps, and what an engine
without DDS steps the same way.

``SensorStation.measure`` turns the plant's outputs of one step (the true state and
coil currents as the topics carry them) into what the probes, the current sensors
and the keyphasor report, with the injected sensor faults, and says which faults
fired.
"""
from __future__ import annotations

from collections.abc import Callable, Sequence

from amb_ros.model.sensors import Keyphasor, SensorModel
from amb_ros.stack import build_sensors, kind_of, sensor_faults


class SensorStation:
    """The sensors of one parameter set ``p`` (the sensors node's)."""

    def __init__(self, p: dict) -> None:
        self.model = build_sensors(p, truth=True)
        self.faults = sensor_faults(p)
        self.n_events = 0
        self.keyphasor = Keyphasor()
        self.flexible = kind_of(p).flexible
        self.compiled = False               # use_compiled: measures through station_kernels
        self.compiled_steps = 0             # measurements the compiled kernel took
        self._kernel = self._uncovered = None

    @classmethod
    def for_node(cls, p: dict, name: str, say: Callable[[str], object] = print) -> SensorStation:
        """The station of the sensors node ``name`` (``interfaces.NodeSpec.station``)."""
        return cls(p)

    def use_compiled(self) -> None:
        """Measure through the compiled kernel while it covers the probes
        (engine.station_kernels: the core engine's arithmetic); other probes stay this
        station's Python. The faults are applied after, as always. The kernel is loaded
        (or compiled, once per machine) now."""
        from amb_ros.model import kernels
        if not kernels.available():        # without numba the Python steps
            return
        self.compiled = True
        kern = self._compiled()
        if kern is not None:
            kern.warm()

    def _drop_kernel(self):
        if self._kernel is not None:
            self._kernel.leave()
            self._kernel = None

    def _compiled(self):
        kern = self._kernel
        if kern is not None and kern.model is not self.model:
            self._drop_kernel()
            kern = None
        if kern is None:
            from amb_ros.engine import station_kernels as sk
            kern = sk.new_kernel(self, self.model, sk.pk.banks_covered, sk.SensorKernel)
        return kern

    def rebuild(self, new: dict, model: SensorModel | None = None) -> None:
        """The (new) parameters' faults, the fired ones kept; ``model``: new probes and
        current sensors (build_sensors of ``new``), None to keep them."""
        if model is not None:
            self._drop_kernel()
            self.model = model
        faults = sensor_faults(new)
        faults.keep(self.faults)
        self.faults = faults

    def restart(self, p: dict) -> None:
        """The plant restarted: the probes' and the keyphasor's memory start again."""
        self._drop_kernel()
        self.model = build_sensors(p, truth=True)
        self.keyphasor.reset()

    def measure(self, ns: int, p: Sequence[float], v: Sequence[float], cur: Sequence[float]
                ) -> tuple[list[float], list[float], list[float], tuple[float, float], list]:
        """(position, velocity, current, keyphasor (phase, speed), new fault events) of
        step ``ns`` [ns] from the state topic's positions ``p`` and velocities ``v`` (the
        bearing planes, the shaft angle at 5, a flexible rotor's probe planes at 6..9)
        and the ten coil currents ``cur``."""
        kern = self._compiled() if self.compiled else None
        if kern is not None:
            pos, vel, cur, key = kern.measure(ns * 1e-9, p, v, cur)
            self.compiled_steps += 1
        else:
            pos, vel, cur, key = self._measure(ns, p, v, cur)
        fa, t = self.faults, ns * 1e-9
        pos, cur = fa.position(t, pos), fa.current(t, cur)
        events = []
        if len(fa.events) > self.n_events:
            events = fa.events[self.n_events:]
            self.n_events = len(fa.events)
        return pos, vel, cur, key, events

    def _measure(self, ns, p, v, cur):
        """The probes, the current sensors and the keyphasor in Python (the reference)."""
        if self.flexible:                   # the probe nodes' truth (joints 6..9)
            pos, vel, cur = self.model.measure([p[0]] + list(p[6:10]), [v[0]] + list(v[6:10]),
                                               list(cur), p[5])
        else:
            pos, vel, cur = self.model.measure(list(p[:5]), list(v[:5]), list(cur), p[5])
        return pos, vel, cur, self.keyphasor.measure(ns * 1e-9, p[5])
