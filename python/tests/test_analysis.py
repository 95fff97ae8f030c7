"""selm.analysis on series with known answers: blocking against the exact error of an AR(1)
mean, eta_p and Psi_1, G' and G'' recovered within their errors, replica means, Maxwell
modes and the i-Rheo transform of a known spectrum, LAOS of a synthetic Chebyshev stress."""

import numpy as np
import pytest

from selm import analysis


def ar1(rng, n, phi, scale=1.0):
    e = rng.normal(0.0, scale, n)
    x = np.empty(n)
    x[0] = e[0] / np.sqrt(1 - phi**2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    return x


def test_blocking_gives_the_error_of_a_correlated_mean():
    """AR(1) with phi = 0.9 and unit innovations: var x = 1/(1 - phi^2), and the mean of n
    samples has variance var x (1 + phi)/(1 - phi)/n. At blocking's plateau (blocks of
    >= 2^8, >= 256 blocks) its estimate has a relative error of about 1/sqrt(2*256) = 4.4 %;
    allowed: 20 % (4.5 of those)."""
    rng = np.random.default_rng(5)
    n, phi = 1 << 16, 0.9
    x = ar1(rng, n, phi)
    exact = np.sqrt(1 / (1 - phi**2) * (1 + phi) / (1 - phi) / n)
    m, se = analysis.blocking(x)
    assert abs(se / exact - 1) < 0.2, se / exact
    assert abs(m) < 4 * exact
    # uncorrelated: the naive error
    w = rng.normal(size=n)
    assert abs(analysis.blocking(w).se / (w.std(ddof=1) / np.sqrt(n)) - 1) < 0.1
    with pytest.raises(ValueError, match="series"):
        analysis.blocking([1.0])
    with pytest.raises(ValueError, match=r"series\[1\]: NaN is not finite"):
        analysis.blocking([1.0, np.nan, 2.0])


def test_steady_shear_recovers_eta_p_and_psi_1():
    rng = np.random.default_rng(6)
    rate, eta, psi = 2e-3, 1.3e4, 4.0e6
    n = 1 << 14
    s13 = eta * rate + ar1(rng, n, 0.8, scale=2.0)
    n1 = psi * rate**2 + ar1(rng, n, 0.8, scale=2.0)
    r = analysis.steady_shear(s13, n1, rate)
    assert r["samples"] == n
    assert abs(r["eta_p"].mean - eta) < 4 * r["eta_p"].se
    assert abs(r["psi_1"].mean - psi) < 4 * r["psi_1"].se
    assert r["eta_p"].se > 0 and r["psi_1"].se > 0
    with pytest.raises(ValueError, match="rate"):
        analysis.steady_shear(s13, n1, 0.0)


def test_oscillatory_moduli_recover_g1_and_g2():
    """White noise of sd s on sigma_13: least squares gives var G' ~ 2 s^2 / (gamma0^2 n);
    the estimates within 4 errors of the truth, and the errors within 20 % of that."""
    rng = np.random.default_rng(7)
    g0, w, g1, g2, s = 0.05, 2 * np.pi / 500.0, 300.0, 120.0, 3.0
    t = np.arange(0.0, 20000.0, 2.0)
    sig = g0 * (g1 * np.sin(w * t) + g2 * np.cos(w * t)) + rng.normal(0, s, t.size)
    r = analysis.oscillatory_moduli(t, sig, g0, w)
    expected_se = np.sqrt(2 * s**2 / (g0**2 * t.size))
    for key, truth in [("storage_modulus", g1), ("loss_modulus", g2)]:
        e = r[key]
        assert abs(e.mean - truth) < 4 * e.se, (key, e)
        assert abs(e.se / expected_se - 1) < 0.2, (key, e.se, expected_se)
    assert r["periods"] == pytest.approx((t[-1] - t[0]) * w / (2 * np.pi))
    # after a transient
    late = analysis.oscillatory_moduli(t, sig, g0, w, t_min=10000.0)
    assert late["samples"] == (t >= 10000.0).sum()


def test_replica_mean_is_the_pointwise_mean_and_error():
    rng = np.random.default_rng(8)
    reps = rng.normal(size=(6, 50))
    m, se = analysis.replica_mean(reps)
    assert np.allclose(m, reps.mean(axis=0), rtol=0, atol=1e-14)
    assert np.allclose(se, reps.std(axis=0, ddof=1) / np.sqrt(6), rtol=1e-12, atol=0)
    with pytest.raises(ValueError, match="R >= 2"):
        analysis.replica_mean(reps[:1])


def test_maxwell_modes_and_the_irheo_transform_recover_a_maxwell_spectrum():
    # G = 2 e^(-t/10) + 0.5 e^(-t/300) on log-spaced times: the transform on a dense grid and
    # the fitted modes give G', G'' within 2 % at w = 3e-3 .. 1 (docs/physics.md's figures)
    t = np.concatenate([[0.0], np.geomspace(0.5, 3000.0, 400)])
    g = 2.0 * np.exp(-t / 10.0) + 0.5 * np.exp(-t / 300.0)
    w = np.array([3e-3, 1e-2, 1e-1, 1.0])
    exact = analysis.maxwell_moduli([10.0, 300.0], [2.0, 0.5], w)
    tau, modes = analysis.maxwell_modes(t, g)
    assert np.all(modes > 0)
    fit = analysis.maxwell_moduli(tau, modes, w)
    irheo = analysis.dynamic_moduli(t, g, w, oversample=20)
    for got in (fit, irheo):
        assert np.allclose(got[0], exact[0], rtol=0.02) and np.allclose(got[1], exact[1], rtol=0.02)
    with pytest.raises(ValueError, match="ascending"):
        analysis.maxwell_modes(t[::-1], g)


def test_laos_gives_the_chebyshev_coefficients_of_a_synthetic_stress():
    # s13 = gamma0 (e1 x + e3 T3(x)) + gamma0 w (v1 y + v3 T3(y)), x = sin, y = cos of w t
    gamma0, w, e1, e3, v1, v3 = 2.0, 1.0, 1.0, 0.2, 0.5, -0.1
    t = np.linspace(0.0, 4 * 2 * np.pi / w, 4000, endpoint=False)
    x, y = np.sin(w * t), np.cos(w * t)
    cheb3 = lambda z: 4 * z ** 3 - 3 * z  # noqa: E731
    stress = np.zeros((t.size, 6))
    stress[:, 4] = gamma0 * (e1 * x + e3 * cheb3(x)) + gamma0 * w * (v1 * y + v3 * cheb3(y))
    a = analysis.laos(t, stress, gamma0, w)
    assert a["kind"] == "LAOS" and a["cycles"] == 3
    e = [c["mean"] for c in a["chebyshev_elastic"]]
    v = [c["mean"] for c in a["chebyshev_viscous"]]
    assert e[:2] == pytest.approx([e1, e3], abs=1e-9) and v[:2] == pytest.approx([v1, v3], abs=1e-9)
    assert a["s"]["mean"] == pytest.approx(1 - (e1 - 3 * e3) / (e1 + e3), abs=1e-9)
    with pytest.raises(ValueError, match="cycles"):
        analysis.laos(t[:100], stress[:100], gamma0, w)
