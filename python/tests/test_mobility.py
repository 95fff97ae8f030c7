"""selm.Mobility: the operators against the selm command's matrix, the covariance of the
sample, the divergence, the radius, and the errors."""

import json

import numpy as np
import pytest

import selm
from conftest import selm_cmd

AT = np.array([[3.1, 5.7, 9.2], [8.4, 6.3, 10.9], [14.2, 20.5, 2.6]])
ARGS = dict(cells=(12, 12, 12), dx=2.0, viscosity=0.7, strain=0.3)


def cli_matrix(kernel="peskin4"):
    at = [a for x in AT for a in ("--at", ",".join(repr(float(v)) for v in x))]
    p = selm_cmd("mobility", "--cells", "12,12,12", "--dx", "2", "--viscosity", "0.7",
                 "--strain", "0.3", "--kernel", kernel, "--json", *at)
    return np.array(json.loads(p.stdout)["mobility"])


@pytest.mark.parametrize("kernel", ["peskin4", "es6"])
def test_mdot_is_the_cli_mobility(kernel):
    m = selm.Mobility(kernel=kernel, **ARGS)
    h = cli_matrix(kernel)
    # the same matrix (the same code path: equal to round-off, here exactly)
    assert np.abs(m.matrix(AT) - h).max() <= 1e-14 * np.abs(h).max()
    f = np.array([[1.0, -2.0, 0.5], [0.3, 0.7, -1.1], [-0.4, 0.2, 0.9]])
    v = m.mdot(AT, f)
    assert v.shape == (3, 3) and v.dtype == np.float64
    assert np.abs(v.ravel() - h @ f.ravel()).max() <= 1e-14 * np.abs(h).max() * 9
    assert np.allclose(h, h.T, rtol=0, atol=1e-14 * np.abs(h).max())


def test_sqrt_mdot_w_has_covariance_h():
    """K samples: each entry of the sample covariance has standard deviation
    sqrt((H_ii H_jj + H_ij^2) / K) (Gaussian fourth moments); all 36 entries within 5 of
    those (about 6e-7 chance each of a false alarm)."""
    m = selm.Mobility(**ARGS)
    x = AT[:2]
    h = m.matrix(x)
    k = 3000
    s = np.array([m.sqrt_mdot_w(x, 17, step).ravel() for step in range(k)])
    cov = s.T @ s / k
    sd = np.sqrt((np.outer(np.diag(h), np.diag(h)) + h**2) / k)
    assert (np.abs(cov - h) < 5 * sd).all(), np.abs(cov - h) / sd
    # seedable: the same (seed, step), the same sample; another step, another
    assert np.array_equal(m.sqrt_mdot_w(x, 17, 5), m.sqrt_mdot_w(x, 17, 5))
    assert not np.array_equal(m.sqrt_mdot_w(x, 17, 5), m.sqrt_mdot_w(x, 17, 6))
    assert not np.array_equal(m.sqrt_mdot_w(x, 17, 5), m.sqrt_mdot_w(x, 18, 5))


def test_div_m_is_the_divergence_of_the_matrix():
    """Against central differences of the dense matrix at step 1e-3 dx (error O(h) where a
    stencil crosses a join of the kernel's pieces: 1e-3 of the largest component)."""
    m = selm.Mobility(**ARGS)
    d = m.div_m(AT)
    h = 1e-3 * ARGS["dx"]
    want = np.zeros(9)
    for jb in range(9):
        xp, xm = AT.copy(), AT.copy()
        xp.flat[jb] += h
        xm.flat[jb] -= h
        want += (m.matrix(xp)[:, jb] - m.matrix(xm)[:, jb]) / (2 * h)
    assert np.abs(d.ravel() - want).max() < 1e-3 * np.abs(want).max()
    assert np.abs(want).max() > 0


def test_radius_and_properties():
    m = selm.Mobility(**ARGS)
    assert m.hydrodynamic_radius() == pytest.approx(1.2546 * 2.0)
    assert selm.Mobility(kernel="es6", **ARGS).hydrodynamic_radius() == pytest.approx(1.5024 * 2.0)
    assert m.cells == (12, 12, 12) and m.dx == 2.0 and m.viscosity == 0.7
    assert m.kernel == "peskin4" and m.frame_strain == pytest.approx(0.3)
    # a large strain is remapped into the frame, as a run does
    assert selm.Mobility((12, 12, 12), 2.0, 0.7, strain=1.25).frame_strain == pytest.approx(0.25)
    # every registered kernel makes an operator, with its radius
    assert "peskin4" in selm.KERNELS
    for k in selm.KERNELS:
        op = selm.Mobility(kernel=k, **ARGS)
        assert op.kernel == k and 0.5 < op.hydrodynamic_radius() / ARGS["dx"] < 2.0


def test_bad_input_is_named():
    m = selm.Mobility(**ARGS)
    with pytest.raises(ValueError, match=r"positions: an array of shape \(N, 3\)"):
        m.mdot(AT[:, :2], AT[:, :2])
    with pytest.raises(ValueError, match=r"forces: 2 rows for 3 positions"):
        m.mdot(AT, AT[:2])
    with pytest.raises(ValueError, match=r"positions\[1\]"):
        m.mdot(np.array([[1.0, 2, 3], [np.nan, 0, 0]]), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="cells: 3 is too small"):
        selm.Mobility((3, 12, 12), 1.0, 1.0)
    with pytest.raises(ValueError, match="dx"):
        selm.Mobility((12, 12, 12), 0.0, 1.0)
    with pytest.raises(ValueError, match='kernel: "gauss" is not known'):
        selm.Mobility((12, 12, 12), 1.0, 1.0, kernel="gauss")
    with pytest.raises(ValueError, match="needs a remap"):
        selm.Mobility((12, 12, 10), 1.0, 1.0, strain=0.9)
