"""Starikov & Kostyukov (2023): the printed numbers, reproduced by the code."""
import numpy as np
import pytest

from amb_ros.analysis import starikov as s
from amb_ros.analysis import starikov_loop as sl
from amb_ros.errors import ParameterError

# the worked example (BTK-E turbocharger bearing)
M, U, R, KF, DELTA, KEM2 = 18.0, 60.0, 96.6, 1424000.0, 0.5e-3, 4.121e-4


def rel(a, b):
    return abs(a - b) / abs(b)


def test_simple_offset_13():
    assert s.offset_simple(M, KF) == pytest.approx(124e-6, abs=0.5e-6)


def test_k_em2_from_measured_force_14_15():
    k = s.k_em2_from_force(127.2, DELTA, 0.373, 0.248)
    # the printed inputs give 4.097e-4; the paper prints 4.121e-4 (0.6 % apart) and
    # uses 4.121e-4 for all that follows
    assert k == pytest.approx(4.0966e-4, rel=1e-4)
    assert 0.004 < rel(k, KEM2) < 0.007


def test_cardano_intermediate_values_and_offset_16():
    c = s.offset_cardano(KEM2, U, R, M, DELTA)
    assert c.a == pytest.approx(-2.5e-7, rel=1e-12)
    assert c.Q == pytest.approx(4.3406e-42, rel=0.001)      # printed to 5 digits; 0.03 % off
    # k_em2 is printed to 4 digits (+-1.2e-4 relative), which bounds the agreement
    # of the 5-digit values that follow from it to ~2e-4
    for got, printed in ((c.A, 1.6193e-7), (c.B, 4.2887e-8), (c.v1, 2.8815e-7),
                         (c.v2.real, -1.9073e-8), (c.v2.imag, 1.0309e-7)):
        assert got == pytest.approx(printed, rel=2e-4)
    assert c.v3 == c.v2.conjugate()
    assert c.y == pytest.approx(122.6e-6, abs=0.05e-6)
    # (13) vs (16): "the difference does not exceed 1.2 %"
    assert rel(s.offset_simple(M, KF), c.y) < 0.012


def test_three_solutions_agree_and_root_chosen_by_physics():
    card = s.offset_cardano(KEM2, U, R, M, DELTA).y
    roots, y_poly = s.offset_polynomial_roots(KEM2, U, R, M, DELTA)
    y_br = s.offset_physical_root(KEM2, U, R, M, DELTA)
    assert card == pytest.approx(y_poly, rel=1e-10)
    assert card == pytest.approx(y_br, rel=1e-10)
    # the quartic has another real root outside the gap: not a physical offset
    real = sorted(r.real for r in roots if abs(r.imag) < 1e-12)
    assert len(real) == 2 and real[1] > DELTA
    assert abs(s.weight_balance(y_br, KEM2, U, R, M, DELTA)) < 1e-9


def test_45_degree_axes():
    m45 = s.per_axis_mass(M, 45.0)
    assert m45 == pytest.approx(12.728, abs=0.0005)
    rep = s.offset_report(M, U, R, DELTA, KF, k_em2=KEM2, angle_deg=45.0)
    assert rep.y_cardano == pytest.approx(92e-6, abs=0.5e-6)
    assert rep.y_simple == pytest.approx(88e-6, abs=0.5e-6)
    # printed 4.3 %: (92 - 88)/92 from the rounded values; unrounded 4.36 %
    assert rep.difference_percent == pytest.approx(4.3, abs=0.1)


def test_characteristic_coefficients_17():
    p = sl.ThreeLoopParams()
    c, parts = sl.characteristic_coefficients(p)
    printed = [1.2849e-11, 7.7495e-9, 1.841e-5, 2.9002e-3, 0.1118]
    assert c[0] == pytest.approx(printed[0], abs=0.00005e-11)
    assert c[1] == pytest.approx(printed[1], abs=0.00005e-9)
    assert c[3] == pytest.approx(printed[3], abs=0.00005e-3)
    assert c[4] == pytest.approx(printed[4], abs=0.00005)
    # a21 by the paper's own formulas is not the printed value...
    assert rel(c[2], printed[2]) > 0.07
    assert c[2] == pytest.approx(1.699e-5, abs=0.0005e-5)
    # ...which the reading without the -T2*T4 term of a2 reproduces
    cp, _ = sl.characteristic_coefficients(p, printed_a21_reading=True)
    assert cp[2] == pytest.approx(printed[2], abs=0.0005e-5)
    # the per-axis mass of the 45-degree case is the one the example uses
    c18, _ = sl.characteristic_coefficients(p.with_(m=18.0))
    assert rel(c18[0], printed[0]) > 0.3


def test_printed_roots_follow_from_printed_reading():
    r = sl.characteristic_roots(sl.ThreeLoopParams(), printed_a21_reading=True)
    printed = [-219.279 - 1142.872j, -219.279 + 1142.872j, -111.908, -39.713, -12.931]
    np.testing.assert_allclose(np.sort_complex(r), np.sort_complex(printed), atol=0.0015)


def test_consistent_model_roots_and_stability_conclusion():
    p = sl.ThreeLoopParams()
    r = sl.characteristic_roots(p)
    assert np.all(r.real < 0)                 # stable, as the paper concludes
    # the consistent roots differ from the printed ones by more than rounding
    osc = r[np.argmax(np.abs(r.imag))]
    assert abs(osc.imag) == pytest.approx(1092.86, abs=0.01)
    assert osc.real == pytest.approx(-211.70, abs=0.01)


def test_state_space_model_reproduces_the_formulas():
    p = sl.ThreeLoopParams()
    A, poly = sl.closed_loop_state_space(p)
    c, _ = sl.characteristic_coefficients(p)
    np.testing.assert_allclose(poly[:-1], c, rtol=1e-9)
    # and for an asymmetric bias (I20 != I40) and no mutual inductance
    q = p.with_(I20=0.37, I40=0.25, L24=0.0, L42=0.0)
    np.testing.assert_allclose(sl.closed_loop_state_space(q)[1][:-1],
                               sl.characteristic_coefficients(q)[0], rtol=1e-9)


def test_offset_does_not_destabilise_the_loop_tuned_for_the_centre():
    p = sl.ThreeLoopParams()
    sweep = sl.offset_sweep(p, KEM2, DELTA, np.linspace(0.0, 0.8, 9))
    assert all(e['stable'] for e in sweep)
    # at the centre the currents must differ to carry the weight; near the
    # rational offset (92 um = 0.18 delta) they are equal
    assert sweep[0]['I2'] - sweep[0]['I4'] > 0.1
    y_rat = s.offset_cardano(KEM2, U, R, p.m, DELTA).y
    near = sl.offset_sweep(p, KEM2, DELTA, [y_rat / DELTA])[0]
    assert abs(near['I2'] - near['I4']) < 1e-9


@pytest.mark.parametrize('kw,name', [(dict(m=-1.0), 'm'), (dict(R2=0.0), 'R2'),
                                     (dict(L2=0.0), 'L2'), (dict(I20=0.0), 'I20')])
def test_bad_three_loop_parameters(kw, name):
    with pytest.raises(ParameterError) as e:
        sl.ThreeLoopParams(**kw)
    assert e.value.name == name


def test_bad_offset_inputs():
    with pytest.raises(ParameterError, match='m = 0'):
        s.offset_report(0.0, U, R, DELTA, KF, k_em2=KEM2)
    with pytest.raises(ParameterError, match='I20'):
        s.k_em2_from_force(100.0, DELTA, 0.3, 0.3)
    with pytest.raises(ParameterError, match='U = 0'):          # zero currents
        s.offset_report(M, 0.0, R, DELTA, KF, k_em2=KEM2)
    with pytest.raises(ParameterError, match='no root'):       # weak magnet, small clearance
        s.offset_physical_root(KEM2, 20.0, R, M, DELTA, max_offset=0.25e-3)
