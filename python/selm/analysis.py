"""Rheology from arrays you already have (the estimators of summary.json's analysis, from
selm-core's rheology module): every estimate is an ``Estimate(mean, se)``.

- ``blocking(series)``: mean and standard error of a time-correlated series
  (Flyvbjerg-Petersen blocking);
- ``steady_shear(sigma13, n1, rate)``: eta_p = <sigma_13>/rate and
  Psi_1 = <sigma_11 - sigma_33>/rate^2;
- ``oscillatory_moduli(t, sigma13, gamma0, omega, start=0, t_min=0)``: G' and G'' by least
  squares of sigma_13 = gamma0 [G' sin(w (t - start)) + G'' cos(w (t - start))];
- ``replica_mean(replicas)``: pointwise mean and error over the rows of an (R, T) array.
"""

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


__all__ = ["Estimate", "blocking", "steady_shear", "oscillatory_moduli", "replica_mean"]
