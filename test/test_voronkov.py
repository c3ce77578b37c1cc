"""Voronkov (1991): every checkable statement of the paper, computed by the code."""
import numpy as np
import pytest

from amb_ros.analysis import voronkov as v

from amb_ros.analysis import voronkov_nonlinear as vn
from amb_ros.errors import ParameterError
from amb_ros.model.linear import (RadialPlaneParams, axial_dimensionless,
                                  char_poly_tilt, char_poly_translation, nondimensionalize,
                                  radial_plane_dimensionless, radial_plane_physical)

KAPPA, H, T = 3.0, 0.4, 2.0          # section 5


def lam12(kappa=KAPPA, h=H, T_=T):
    lam = v.radial_eigenvalues(kappa, h, T_)
    return lam[0].real, lam[1].real


def test_dimensionless_model_from_physical_equations():
    # a cylinder-like shaft in SI units: the scaled (2.1) must equal (2.2) of (kappa, h, T)
    p = RadialPlaneParams(m=12.0, J=0.09, l=0.3, a=6.0e5, b=180.0, L=0.02, R=2.5, u_m=40.0)
    kappa, h, T_ = p.dimensionless
    A, B = nondimensionalize(*radial_plane_physical(p), p)
    A2, B2 = radial_plane_dimensionless(kappa, h, T_)
    np.testing.assert_allclose(A, A2, atol=1e-12)
    np.testing.assert_allclose(B, B2, atol=1e-12)
    assert kappa == pytest.approx(12.0 * 0.09 / (4 * 0.09))


@pytest.mark.parametrize('kappa,h,T_', [(3.0, 0.4, 2.0), (3.0, 0.01, 0.5), (1.5, 0.2, 5.0)])
def test_characteristic_polynomial_factorises_as_2_3(kappa, h, T_):
    A, _ = radial_plane_dimensionless(kappa, h, T_)
    full = np.poly(A)
    prod = np.polymul(char_poly_translation(h, T_), char_poly_tilt(kappa, h, T_))
    np.testing.assert_allclose(full, prod / prod[0], atol=1e-10)


def test_exactly_one_positive_root_each_and_small_h_approximations():
    for h in (0.4, 1e-3):
        lam = v.radial_eigenvalues(KAPPA, h, T)
        assert sum(1 for z in lam if z.real > 0) == 2
        assert lam[0].real > 0 and lam[1].real > 0 and abs(lam[0].imag) + abs(lam[1].imag) == 0
    # h << 1: l1 ~ 1, l2 ~ sqrt(kappa), l3 ~ -1, l4 ~ -sqrt(kappa), l5 ~ l6 ~ -1/T
    lam = v.radial_eigenvalues(KAPPA, 1e-4, T)
    approx = [1, np.sqrt(3), -1, -np.sqrt(3), -1 / T, -1 / T]
    np.testing.assert_allclose(lam.real[:2], approx[:2], rtol=2e-3)
    np.testing.assert_allclose(np.sort(lam.real[2:]), np.sort(approx[2:]), rtol=2e-3)
    # at h = 0.4 the approximations do not hold: say by how much
    l1, l2 = lam12()
    assert abs(l1 - 1) > 0.05 and abs(l2 - np.sqrt(3)) > 0.1


def test_modal_transform_diagonalises_and_gives_v_of_2_6():
    md = v.radial_modal(KAPPA, H, T)
    A, B = radial_plane_dimensionless(KAPPA, H, T)
    np.testing.assert_allclose(md.D @ A @ np.linalg.inv(md.D), np.diag(md.lam), atol=1e-12)
    np.testing.assert_allclose(-md.D @ B, md.v, atol=1e-12)
    assert md.v[:, 0].tolist() == [1] * 6 and md.v[:, 1].tolist() == [1, -1] * 3


def test_c_star_closed_form_equals_modal_construction():
    for kappa, h, T_ in ((3.0, 0.4, 2.0), (2.0, 0.1, 1.0), (4.0, 0.8, 0.3)):
        np.testing.assert_allclose(v.c_star_closed_form(kappa, h, T_),
                                   v.c_star_modal(kappa, h, T_), atol=1e-12)


def test_stability_region_3_2_and_proportional_form_3_4():
    l1, l2 = lam12()
    for b1, b2, stable in ((0.51, 0.51, True), (0.49, 0.6, False), (2.0, 0.7, True),
                           (0.5, 0.5, False), (10, 10, True)):
        assert v.is_stable_gain(v.proportional_beta(b1, b2, l1, l2), l1, l2) == stable
        # (3.3) turns (3.2) into b1 + b2 > 1 and (2 b1 - 1)(2 b2 - 1) > 0
        a1, a0 = v.stability_margins(v.proportional_beta(b1, b2, l1, l2), l1, l2)
        assert a1 == pytest.approx((b1 + b2 - 1) * (l1 + l2))
        assert a0 == pytest.approx((2 * b1 - 1) * (2 * b2 - 1) * l1 * l2)
    # identical amplifiers: closed-loop roots -(2 beta0 - 1) l1, -(2 beta0 - 1) l2
    b0 = 10.0
    G = v.gain_matrix(v.proportional_beta(b0, b0, l1, l2))
    roots = np.sort(np.linalg.eigvals(np.diag([l1, l2]) - np.array([[1, 1], [1, -1]]) @ G).real)
    np.testing.assert_allclose(roots, np.sort([-(2 * b0 - 1) * l1, -(2 * b0 - 1) * l2]))


def test_relay_limit_is_sign_of_modal_combination():
    # beta0 -> infinity: u1 = sign(l1 y1 + l2 y2), u2 = -sign(l1 y1 - l2 y2)... as C* x
    rng = np.random.default_rng(1)
    C = v.c_star_closed_form(KAPPA, H, T)
    md = v.radial_modal(KAPPA, H, T)
    l1, l2 = lam12()
    for _ in range(20):
        x = rng.normal(size=6)
        y1, y2 = (md.D[:2].real @ x)
        u_big = v.sat(1e9 * (C @ x))
        assert u_big[0] == np.sign(l1 * y1 + l2 * y2)
        assert u_big[1] == np.sign(l1 * y1 - l2 * y2)


def test_equilibria_nodes_and_saddles_section_4():
    l1, l2 = lam12()
    eq = {e.number: e for e in v.equilibria(l1, l2, v.proportional_beta(10, 10, l1, l2))}
    assert sorted(eq) == list(range(9))
    assert eq[0].kind == 'stable node'
    np.testing.assert_allclose(eq[1].y, [2 / l1, 0], atol=1e-12)
    np.testing.assert_allclose(eq[2].y, [0, 2 / l2], atol=1e-12)
    np.testing.assert_allclose(eq[3].y, [-2 / l1, 0], atol=1e-12)
    np.testing.assert_allclose(eq[4].y, [0, -2 / l2], atol=1e-12)
    for n in (1, 2, 3, 4):
        assert eq[n].kind == 'unstable node'
    # saddles 5-8 at the middle of the segments joining the nodes, on the lines 5-8 c)
    mids = {5: (1, 2), 6: (2, 3), 7: (3, 4), 8: (4, 1)}
    for n, (a, b) in mids.items():
        assert eq[n].kind == 'saddle'
        np.testing.assert_allclose(eq[n].y, (eq[a].y + eq[b].y) / 2, atol=1e-12)
    y5, y6, y7, y8 = eq[5].y, eq[6].y, eq[7].y, eq[8].y
    assert l1 * y5[0] + l2 * y5[1] == pytest.approx(2)
    assert l1 * y6[0] - l2 * y6[1] == pytest.approx(-2)
    assert l1 * y7[0] + l2 * y7[1] == pytest.approx(-2)
    assert l1 * y8[0] - l2 * y8[1] == pytest.approx(2)


def test_non_proportional_gains_move_the_saddles_off_centre():
    l1, l2 = lam12()
    beta = (0.69, 4.0, 0.48, 6.0)
    assert v.is_stable_gain(beta, l1, l2)
    eq = {e.number: e for e in v.equilibria(l1, l2, beta)}
    assert eq[5].kind == 'saddle'
    assert np.linalg.norm(eq[5].y - (eq[1].y + eq[2].y) / 2) > 0.05


def test_region_of_attraction_spans_the_nodes_with_the_rhombus_area():
    l1, l2 = lam12()
    for b0 in (0.6, 10.0):
        r = vn.region_of_attraction(l1, l2, v.proportional_beta(b0, b0, l1, l2), n=121)
        cell = (r.y1[1] - r.y1[0]) * (r.y2[1] - r.y2[0])
        perim_cells = 4 * np.hypot(2 / l1, 2 / l2) / np.sqrt(cell)
        assert abs(r.area - r.rhombus_area) < perim_cells * cell      # within a grid cell
        assert r.extent_y1 == pytest.approx(2 / l1, abs=2 * (r.y1[1] - r.y1[0]))
        assert r.extent_y2 == pytest.approx(2 / l2, abs=2 * (r.y2[1] - r.y2[0]))
    # the null-controllable region bounds every admissible law from above
    assert vn.unstable_region_bound(l1, l2) > r.rhombus_area


def test_gain_search_beats_the_proportional_choice_but_not_the_bound():
    l1, l2 = lam12()
    best, area = vn.optimize_gains(l1, l2, n=41, iters=40)
    prop = vn.region_of_attraction(l1, l2, v.proportional_beta(1, 1, l1, l2), n=41).area
    assert v.is_stable_gain(best, l1, l2)
    assert area > 1.05 * prop              # the paper's (3.3) is not the largest region
    assert area < vn.unstable_region_bound(l1, l2) * 1.02


def test_section5_transients():
    s = vn.section5_transients()
    l1, l2 = s['lambda1'], s['lambda2']
    for case in ('translation', 'tilt'):
        c = s[case]
        assert c['overshoot'] < 0.01, case            # aperiodic
        assert c['phase_error'] < 1e-9, case          # in phase / anti-phase exactly
        assert c['final_norm'] < 0.01 * np.max(np.abs(c['x0']))
    # durations (time on the limits) in the ratio of the roots: l2/l1, not sqrt(kappa) at h=0.4
    assert s['duration_ratio'] == pytest.approx(l2 / l1, rel=0.01)
    assert abs(s['duration_ratio'] - np.sqrt(KAPPA)) > 0.015
    out = vn.diverging_outside()
    assert out['translation'] > 100 and out['tilt'] > 100


def test_axial_analogue():
    A, B = axial_dimensionless(H, T)
    md = v.axial_modal(H, T)
    np.testing.assert_allclose(md.D @ A @ np.linalg.inv(md.D), np.diag(md.lam), atol=1e-12)
    np.testing.assert_allclose(-md.D @ B, np.ones((3, 1)), atol=1e-12)
    c = v.axial_law_gain(H, T, 10.0)
    # closed loop x' = A x + B sat(beta0 c x): stable inside, unstable for beta0 < 1
    for beta0, stable in ((10.0, True), (1.2, True)):
        Acl = A + beta0 * np.outer(B[:, 0], c)
        assert np.all(np.linalg.eigvals(Acl).real < 0) == stable
    Acl = A + 0.9 * np.outer(B[:, 0], v.axial_modal(H, T).lam[0].real * md.D[0].real)
    assert np.any(np.linalg.eigvals(Acl).real > 0)
    with pytest.raises(ParameterError, match='beta0'):
        v.axial_law_gain(H, T, 0.9)
    assert v.axial_region_extent(H, T) == pytest.approx(1 / md.lam[0].real)


@pytest.mark.parametrize('kw,name', [
    (dict(m=-1.0, J=0.1, l=0.3, a=1e5, b=100, L=0.01, R=1), 'm'),
    (dict(m=1.0, J=0.1, l=0.0, a=1e5, b=100, L=0.01, R=1), 'l'),
    (dict(m=1.0, J=0.1, l=0.3, a=1e5, b=100, L=0.01, R=float('nan')), 'R'),
])
def test_bad_parameters_name_the_parameter(kw, name):
    with pytest.raises(ParameterError) as e:
        RadialPlaneParams(**kw)
    assert e.value.name == name and '> 0' in str(e.value)


def test_beta0_at_or_below_half_is_refused():
    with pytest.raises(ParameterError, match=r'beta0 = 0.5 .*> 0.5'):
        vn.section5_transients(beta0=0.5)


def test_the_exact_early_exits_leave_the_region_of_attraction_unchanged():
    """decided(): an attracted trajectory ends once it is in a set the linear loop
    never leaves inside the unsaturated zone, a diverged one once no control can turn
    it; the map is the full-horizon map, point for point (the optimum's slow gains
    included: 0.2 s instead of 37 s at 201 x 201)."""
    lam = v.radial_eigenvalues(3.0, 0.4, 2.0)
    l1, l2 = lam[0].real, lam[1].real
    for beta in (v.proportional_beta(10, 10, l1, l2), v.proportional_beta(1, 1, l1, l2),
                 (1.2, 0.3, 0.4, 2.0), (0.4731, 3.553, 0.4787, 3.239),
                 (2.12, 0.52, 0.96, 4.23)):              # a focus: the ellipsoid test
        fast = vn.region_of_attraction(l1, l2, beta, n=41, exact=True)
        full = vn.region_of_attraction(l1, l2, beta, n=41, exact=False)
        assert np.array_equal(fast.attracted, full.attracted), beta
        assert 0 < fast.attracted.sum() < 41 * 41
