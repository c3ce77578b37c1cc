"""A bearing's negative stiffness ks and force-current factor ki identified from a
measured sensitivity, as commissioning does it: a nonparametric S(jw) from the
stepped-sine sweep (ISO 14839-3), then a parametric model fitted to it.

The model is the loop the stack runs (``analysis.sensitivity.loops``: the plant's
step map at its operating point, the probes, the law as implemented) with the
bearing's magnet constant ``k`` and gap ``g0`` free: at a given bias current the
pair (k, g0) and the pair (ks, ki) determine each other (centred, ks = 4 k I0^2/g0^3
and ki = 4 k I0/g0^2; ``magnet``), and k, g0 also set the coils' inductance
L(g) = L_leak + 2 k/g, so the electrical loop moves with them as on the machine.
The fit minimises the relative complex error (S_model - S_measured)/|S_measured|
over the trusted points (scipy.optimize.least_squares on log k, log g0); ks and ki
follow at the fitted machine's operating point (its setpoint and the currents that
carry the load there), their 95 % intervals from the fit's covariance
(s^2 (J^T J)^-1, s^2 the residual variance) through the delta method.
The probes' delay (whole samples) is found by fitting at each candidate delay and
keeping the one of least residual; their gain is fitted with k and g0 where the sweep
can tell it from them. A parameter the sweep cannot see is reported as not
identifiable (``identifiable``), not guessed. The fit quality is the share of the
measured FRF the model explains (``fit_percent``). No ROS here.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from amb_ros.model.magnet import MagnetPair

Z95 = 1.959964                     # two-sided 95 % of the normal distribution
IDENTIFIABLE = 0.10                # a 95 % half-width above this share of the value: not seen
DISTINCT = 0.5                     # a discrete choice stands when its residual is below this
                                   # share of the next best one's


def fit_percent(measured: ArrayLike, model: ArrayLike) -> float:
    """The share of the measured FRF that ``model`` explains.

    100 (1 - ||S_m - S|| / ||S_m - mean(S_m)||), the 2-norms over the points of the
    complex responses (the normalised-RMSE fit of system identification; 100 is a perfect
    model, 0 no better than the measurement's mean).

    Parameters
    ----------
    measured : array_like of complex
        The measured S_m.
    model : array_like of complex
        The model's S at the same points.

    Returns
    -------
    float
        The fit [%].
    """
    m = np.asarray(measured, dtype=complex)
    return float(100.0 * (1.0 - np.linalg.norm(m - np.asarray(model, dtype=complex)) /
                          np.linalg.norm(m - m.mean())))


def identifiable(value: float, half_width: float, limit: float = IDENTIFIABLE) -> bool:
    """Whether a fitted value is seen by the data: its 95 % interval within ``limit`` of it.

    Parameters
    ----------
    value : float
        The fitted value.
    half_width : float
        Its 95 % half-width.
    limit : float, optional
        The largest half-width as a share of the value.

    Returns
    -------
    bool
    """
    return bool(np.isfinite(half_width) and half_width <= limit * abs(value))


def best_choice(residuals: dict, distinct: float = DISTINCT) -> tuple[object, bool]:
    """The candidate of least residual, and whether it stands.

    Parameters
    ----------
    residuals : dict
        {candidate: residual}.
    distinct : float, optional
        It stands when its residual is below this share of the next best one's.

    Returns
    -------
    candidate : object
    stands : bool
    """
    order = sorted(residuals, key=residuals.get)
    best = order[0]
    stands = len(order) == 1 or residuals[best] < distinct * residuals[order[1]]
    return best, bool(stands)


def stiffness_at(pair: MagnetPair, x: float, i_plus: float, i_minus: float, h: float = 1e-07,
                 hi: float = 0.0001) -> tuple[float, float]:
    """ks and ki of a magnet pair at a position and currents.

    dF/dx at fixed currents and dF/dI for a differential current I (i+ + I, i- - I), by
    central differences of the pair's own force law. At the centre with both at the bias
    current they are 4 k I0^2/g0^3 and 4 k I0/g0^2.

    Parameters
    ----------
    pair : model.magnet.MagnetPair
        The magnet pair.
    x : float
        Position [m].
    i_plus, i_minus : float
        Coil currents [A].
    h : float, optional
        Position step [m].
    hi : float, optional
        Current step [A].

    Returns
    -------
    ks : float
        [N/m].
    ki : float
        [N/A].
    """
    ks = (pair.force(x + h, i_plus, i_minus) - pair.force(x - h, i_plus, i_minus)) / (2 * h)
    ki = (pair.force(x, i_plus + hi, i_minus - hi) -
          pair.force(x, i_plus - hi, i_minus + hi)) / (2 * hi)
    return float(ks), float(ki)


@dataclass
class Fit:
    """A least-squares fit (``fit_sensitivity``).

    Attributes
    ----------
    names : tuple of str
        The parameters' names.
    values : ndarray
        Their fitted values.
    cov : ndarray
        Their covariance, in the log of each.
    residual_rms : float
        The relative residual's rms.
    n_points : int
        Points fitted (real and imaginary parts count apart).
    dof : int
        Degrees of freedom.
    nfev : int
        Model evaluations.
    """
    names: tuple
    values: np.ndarray
    cov: np.ndarray
    residual_rms: float
    n_points: int
    dof: int
    nfev: int

    def correlation(self) -> np.ndarray:
        """The correlation matrix of the fitted (log) parameters.

        Returns
        -------
        ndarray
        """
        d = np.sqrt(np.maximum(np.diag(self.cov), 1e-300))
        return self.cov / np.outer(d, d)

    def derived(self, fn: Callable, step: float = 0.0001) -> tuple[np.ndarray, np.ndarray]:
        """Values derived from the fitted ones, with their 95 % half-widths (delta method).

        Parameters
        ----------
        fn : callable
            values -> array of the derived quantities.
        step : float, optional
            Step in the log of each value.

        Returns
        -------
        values, half_widths : ndarray
        """
        th = np.log(self.values)
        v0 = np.asarray(fn(self.values), dtype=float)
        J = np.zeros((len(v0), len(th)))
        for j in range(len(th)):
            tp, tm = th.copy(), th.copy()
            tp[j] += step
            tm[j] -= step
            J[:, j] = (np.asarray(fn(np.exp(tp))) - np.asarray(fn(np.exp(tm)))) / (2 * step)
        cov = J @ self.cov @ J.T
        return v0, Z95 * np.sqrt(np.maximum(np.diag(cov), 0.0))


def fit_sensitivity(freqs: ArrayLike, measured: ArrayLike, model: Callable, x0: Sequence[float],
                    names: Sequence[str], weights: ArrayLike | None = None) -> Fit:
    """Fit a model of S to a measured S.

    The error is relative to |S_measured| and complex (the phase counts).

    Parameters
    ----------
    freqs : array_like
        Frequencies [Hz].
    measured : array_like of complex
        The measured S at ``freqs``.
    model : callable
        (values, freqs) -> complex S; every value > 0.
    x0 : sequence of float
        The start.
    names : sequence of str
        The parameters' names.
    weights : array_like, optional
        Per point (default 1).

    Returns
    -------
    Fit
    """
    from scipy.optimize import least_squares
    freqs = np.asarray(freqs, dtype=float)
    measured = np.asarray(measured, dtype=complex)
    w = np.ones(len(freqs)) if weights is None else np.asarray(weights, dtype=float)
    if len(freqs) * 2 <= len(x0):
        raise ValueError('%d points cannot fix %d parameters' % (len(freqs), len(x0)))
    scale = w / np.abs(measured)

    def resid(th):
        r = (np.asarray(model(np.exp(th), freqs)) - measured) * scale
        return np.concatenate([r.real, r.imag])
    sol = least_squares(resid, np.log(np.asarray(x0, dtype=float)), diff_step=1e-4,
                        xtol=1e-12, ftol=1e-12, gtol=1e-12, max_nfev=200)
    dof = max(2 * len(freqs) - len(x0), 1)
    s2 = float(np.sum(sol.fun ** 2)) / dof
    JtJ = sol.jac.T @ sol.jac
    cov = s2 * np.linalg.pinv(JtJ)
    rms = math.sqrt(float(np.mean(sol.fun ** 2)))
    return Fit(tuple(names), np.exp(sol.x), cov, rms, len(freqs), dof, int(sol.nfev))
