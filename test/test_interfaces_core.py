"""Every plant and every law implements its interface in full (no probing): the
Protocols of amb_ros.model.interface and control.laws.Law, on the objects the
builders make for every kind."""
import inspect
import os

import pytest

from amb_ros.control.laws import Law
from amb_ros.model.interface import Plant
from amb_ros.stack import build_law, build_plant, kind_of, load_stack

HERE = os.path.dirname(os.path.abspath(__file__))
CONFIG = os.path.join(HERE, '..', 'config')
KINDS = ['default.yaml', 'voronkov_1991.yaml', 'flexible.yaml', 'lti_example.yaml',
         'lqg_designed.yaml', 'unbalance_force_free.yaml']


@pytest.mark.parametrize('name', KINDS)
def test_every_plant_is_a_plant_and_every_law_a_law(name):
    cfg = load_stack(os.path.join(CONFIG, name), check_gains=False)
    plant, _ = build_plant(cfg['plant'])
    assert isinstance(plant, Plant), type(plant)
    k = kind_of(cfg['plant'])
    assert (plant.theta_index is None) == k.linear_model
    assert plant.probe_planes == k.flexible
    s = plant.state()
    assert len(s) == plant.n_states
    s2, contact = plant.step(s, 0.0, plant.clip([0.0] * 10), cfg['plant']['dt'])
    assert len(s2) == plant.n_states and len(contact) == 3
    assert len(plant.positions(s2)) == 5 and len(plant.currents(s2)) == 10
    for axial, sec in ((True, 'axial_controller'), (False, 'radial_controller')):
        law = build_law(cfg[sec], axial)
        assert isinstance(law, Law)
        for m in ('step', 'reset', 'set_targets', 'linear_form', 'sync'):
            assert callable(getattr(law, m))
        # a linear law on the nonlinear machine has a linear form to judge it by
        if kind_of(cfg[sec]).linear_loop:
            assert law.linear_form() is not None, (name, sec)


def test_the_plant_protocol_names_only_what_every_plant_has():
    from amb_ros.model.flexible import FlexiblePlant
    from amb_ros.model.plant import LinearVoronkovPlant, NonlinearPlant
    members = [n for n, _ in inspect.getmembers(Plant) if not n.startswith('_')] + \
        list(Plant.__annotations__)
    for cls in (NonlinearPlant, FlexiblePlant, LinearVoronkovPlant):
        src = inspect.getsource(cls) + ''.join(inspect.getsource(b) for b in cls.__mro__[1:]
                                               if b.__module__.startswith('amb_ros'))
        for m in set(members):
            assert m in src, (cls.__name__, m)


def test_the_options_leave_out_the_nodes_the_registry_names():
    """--no-monitor and --no-record leave out what the registry's ``leave_out`` says, and
    nothing else: the stacks (in one process, one per node) ask ``left_out``."""
    from amb_ros.interfaces import NODES, left_out
    assert left_out() == set()
    both = left_out(no_monitor=True, no_record=True)
    assert both == {n.name for n in NODES if n.leave_out}
    assert left_out(no_monitor=True) | left_out(no_record=True) == both
    assert not left_out(no_monitor=True) & left_out(no_record=True)
