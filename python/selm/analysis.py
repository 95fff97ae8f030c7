"""Rheology from arrays you already have (the estimators of summary.json's analysis, from
selm-core's rheology module): every estimate is an ``Estimate(mean, se)``.

- ``blocking(series)``: mean and standard error of a time-correlated series
  (Flyvbjerg-Petersen blocking);
- ``steady_shear(sigma13, n1, rate)``: eta_p = <sigma_13>/rate and
  Psi_1 = <sigma_11 - sigma_33>/rate^2;
- ``oscillatory_moduli(t, sigma13, gamma0, omega, start=0, t_min=0)``: G' and G'' by least
  squares of sigma_13 = gamma0 [G' sin(w (t - start)) + G'' cos(w (t - start))];
- ``replica_mean(replicas)``: pointwise mean and error over the rows of an (R, T) array;
- ``dynamic_moduli(t, g, omega, oversample=1)``: G'(w), G''(w) of G(t) by the i-Rheo
  transform (summary.json's green_kubo moduli);
- ``maxwell_modes(t, g, per_decade=8)``: Maxwell modes (tau, g) fitted to G(t) by
  non-negative least squares, and ``maxwell_moduli(tau, g, omega)`` their G', G'';
- ``laos(t, stress, gamma0, omega, start=0)``: the LAOS analysis of a schedule's
  oscillatory segment (Fourier harmonics, Q, Chebyshev e_n, v_n, G'_M, G'_L, eta'_M,
  eta'_L, S, T, N1 harmonics), as summary.json holds it.
"""

import json
from typing import NamedTuple

import numpy as np

from . import _selm


class Estimate(NamedTuple):
    mean: float
    se: float


def _f64(a):
    return np.ascontiguousarray(a, dtype=np.float64)


def blocking(series) -> Estimate:
    """Mean and standard error of a time-correlated series, by blocking."""
    return Estimate(*_selm.blocking(_f64(series)))


def steady_shear(sigma13, n1, rate: float) -> dict:
    """{"eta_p": Estimate, "psi_1": Estimate, "samples": int} from the stress series
    (sigma_13 and sigma_11 - sigma_33 [amu nm^-1 ns^-2]) at shear rate ``rate`` [1/ns]."""
    r = _selm.steady_shear(_f64(sigma13), _f64(n1), float(rate))
    return {"eta_p": Estimate(*r["eta_p"]), "psi_1": Estimate(*r["psi_1"]), "samples": r["samples"]}


def oscillatory_moduli(t, sigma13, gamma0: float, omega: float, start: float = 0.0,
                       t_min: float = 0.0) -> dict:
    """{"storage_modulus": Estimate, "loss_modulus": Estimate, "samples", "periods"}: G' and
    G'' of sigma_13(t) under the strain gamma0 sin(omega (t - start)), over t >= t_min."""
    r = _selm.oscillatory_moduli(_f64(t), _f64(sigma13), float(gamma0), float(omega),
                                 float(start), float(t_min))
    return {"storage_modulus": Estimate(*r["storage_modulus"]),
            "loss_modulus": Estimate(*r["loss_modulus"]),
            "samples": r["samples"], "periods": r["periods"]}


def replica_mean(replicas):
    """(mean, se) arrays, pointwise over the rows (replicas) of an (R, T) array."""
    return _selm.replica_mean(_f64(np.atleast_2d(replicas)))


def dynamic_moduli(t, g, omega, oversample: int = 1):
    """(G', G'') arrays at ``omega`` [rad/ns] from G(t) at ascending times ``t`` [ns] from 0."""
    return _selm.dynamic_moduli(_f64(t), _f64(g), _f64(np.atleast_1d(omega)), int(oversample))


def maxwell_modes(t, g, per_decade: int = 8):
    """(tau, g) arrays: the Maxwell modes fitted to G(t), g >= 0, tau fixed ``per_decade``
    a decade from the first positive time to the last."""
    return _selm.maxwell_modes(_f64(t), _f64(g), int(per_decade))


def maxwell_moduli(tau, g, omega):
    """(G', G'') of Maxwell modes at ``omega``: sum g (w tau)^2/(1 + (w tau)^2), sum g w
    tau/(1 + (w tau)^2)."""
    x = np.outer(np.atleast_1d(omega), np.asarray(tau))
    g = np.asarray(g)
    return (x * x / (1 + x * x)) @ g, (x / (1 + x * x)) @ g


def laos(t, stress, gamma0: float, omega: float, start: float = 0.0) -> dict:
    """The LAOS analysis (a dict as summary.json's segment ``analysis``; estimates as
    {"mean", "se"}) of stress records ``t`` [ns] and ``stress`` (n, 6) (Voigt xx, yy, zz, xy,
    xz, yz) under the strain gamma0 sin(omega (t - start)); the first quarter of the whole
    cycles (at least one) is left out as the transient."""
    r = json.loads(_selm.laos(_f64(t), _f64(np.atleast_2d(stress)), float(gamma0), float(omega),
                              float(start)))
    if "analysis" not in r:
        raise ValueError(r.get("note", "no LAOS analysis of these records"))
    return r["analysis"]


__all__ = ["Estimate", "blocking", "steady_shear", "oscillatory_moduli", "replica_mean", "dynamic_moduli",
           "maxwell_modes", "maxwell_moduli", "laos"]
