"""The plants' compiled RK4 step (model.kernels, numba) against their Python step, the
reference: both bit for bit (one source: model.rigid, model.modal, model.integrate)."""
import math
import os


from amb_ros.model import kernels
from amb_ros.stack import build_plant, load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')



def test_numba_is_there():
    assert kernels.available()          # a pinned requirement (requirements.txt)


def pair(name, **over):
    p = dict(load_stack(os.path.join(CONFIG, name), check_gains=False)['plant'], **over)
    compiled, s0 = build_plant(dict(p, kernel='compiled'))
    python, _ = build_plant(dict(p, kernel='python'))
    assert compiled.kernels is not None and python.kernels is None
    return compiled, python, s0, p


def drive(k):
    """Coil voltages that move the rotor about: each coil its own sine [V]."""
    return [12.0 + 30.0 * math.sin(0.003 * k + j) for j in range(10)]


def test_the_rigid_plants_compiled_step_is_its_python_step_bit_for_bit():
    """Spin-up with unbalance (t from 0.55 s), two sub-steps, a load, a blade loss and
    an open coil mid-way, voltages that clamp coil currents at zero."""
    c, py, s0, p = pair('default.yaml', substeps=2)
    sc, sp = list(s0), list(s0)
    dt = p['dt']
    for k in range(3000):
        t = 0.55 + k * dt
        if k == 1000:
            for pl in (c, py):
                pl.load = (0.0, 50.0, -20.0, 0.0, 10.0)
                pl.add_unbalance(1e-5, 0.3)
        if k == 2000:
            c.open_coils = py.open_coils = (4,)
        v = drive(k)
        sc, cc = c.step(sc, t, v, dt, 2)
        sp, cp = py.step(sp, t, v, dt, 2)
        assert sc == sp and cc == cp, k
    assert max(abs(x) for x in sc[1:5]) > 1e-6          # it moved


def test_the_flexible_plants_compiled_step_is_its_python_step_bit_for_bit():
    """model.modal's derivative and projection, compiled and in Python: a spin-up, an
    unbalance from step 500, voltages that clamp coil currents, the backup bearing hit."""
    c, py, s0, p = pair('flexible.yaml')
    sc, sp = list(s0), list(s0)
    dt = p['dt']
    hits = 0
    for k in range(2000):
        t = 0.55 + k * dt
        v = drive(k)
        if k == 500:                        # the unbalance's forcing from here on
            for pl in (c, py):
                pl.add_unbalance(1e-5, 0.3)
        if k == 1500:                       # push the shaft onto the backup bearing
            v = [0.0, 0.0, 300.0, 0.0, 0.0, 0.0, 300.0, 0.0, 0.0, 0.0]
        sc, cc = c.step(sc, t, v, dt, 1)
        sp, cp = py.step(sp, t, v, dt, 1)
        assert sc == sp and cc == cp, k
        hits += any(cc)
    assert c.positions(sc) == py.positions(sp)
    assert hits > 0                         # the projection ran


def test_a_plant_with_the_contact_model_steps_in_python():
    """The backup bearing's contact model is stateful Python: the plant keeps its
    Python step there, and the results are those of kernel: python."""
    p = dict(load_stack(os.path.join(CONFIG, 'default.yaml'), check_gains=False)['plant'],
             **{'touchdown.model': 'contact'})
    c, s0 = build_plant(dict(p, kernel='compiled'))
    py, _ = build_plant(dict(p, kernel='python'))
    sc, sp = list(s0), list(s0)
    for k in range(300):
        sc, _ = c.step(sc, k * 1e-4, [0.0] * 10, 1e-4, 1)     # falls on the bearing
        sp, _ = py.step(sp, k * 1e-4, [0.0] * 10, 1e-4, 1)
    assert sc == sp
