import jax.numpy as jnp
import numpy as np
import pytest

from fuzzy_acs_jax.colony import ColonyConfig, Params, attract


def test_linear_membership_hand_values():
    p = Params(d_sc=5.0, d_sa=20.0)
    d = jnp.array([0.0, 5.0, 10.0, 15.0, 25.0, 40.0])
    np.testing.assert_allclose(attract.membership(d, p, "linear"), [1, 1, 0.75, 0.5, 0, 0], atol=1e-7)


def test_sigmoid_membership_is_centred_and_monotone():
    p = Params(d_sc=5.0, d_sa=20.0)
    mu = np.asarray(attract.membership(jnp.linspace(0, 40, 81), p, "sigmoid"))
    assert np.all(np.diff(mu) < 0)
    assert float(attract.membership(jnp.array(15.0), p, "sigmoid")) == pytest.approx(0.5)
    assert mu[0] > 0.98 and mu[-1] < 0.02


def test_pod_kernel_hand_values():
    # d_th = 75: f(d) = 1 - min(75, d) / 75
    rays = jnp.array([[0.0, 75.0, 37.5, 150.0]])
    f = np.array([1.0, 0.0, 0.5, 0.0])
    pod = np.asarray(attract.polar_density(rays, 75.0))[0]
    expected = [0.1667 * f[3] + 0.6667 * f[0] + 0.1667 * f[1],
                0.1667 * f[0] + 0.6667 * f[1] + 0.1667 * f[2],
                0.1667 * f[1] + 0.6667 * f[2] + 0.1667 * f[3],
                0.1667 * f[2] + 0.6667 * f[3] + 0.1667 * f[0]]
    np.testing.assert_allclose(pod, expected, rtol=1e-6)


def test_band_weights_table_4_1():
    p = Params()
    lens = jnp.array([10.0, 50.0, 50.5, 100.0, 100.5, 150.0])
    np.testing.assert_array_equal(attract.band_weight(lens, 150.0, p), [1, 1, 2, 2, 3, 3])


def test_eta_terms_on_the_graph(thesis_problem):
    g = thesis_problem.graph
    valid = np.asarray(g.nbr) >= 0
    for shape in ("linear", "sigmoid", "polar_mean"):
        e = np.asarray(attract.eta_fuzzy(g, Params(), shape))
        assert e.shape == valid.shape and np.all((e >= 0.05 - 1e-7) & (e <= 1))
    for mode in ("band_pod", "band", "pod"):
        e = np.asarray(attract.eta_polar(g, Params(), mode))
        assert np.all(np.isfinite(e)) and np.all(e[valid] > 0)
    eg = np.asarray(attract.eta_goal(g))
    # the A*-like term prefers the move whose l_ij + |j - goal| is smallest
    i = int(g.start)
    through = np.asarray(g.step_len[i] + g.goal_dist[np.maximum(g.nbr[i], 0)])
    assert np.argmax(np.where(valid[i], eg[i], -1)) == np.argmin(np.where(valid[i], through, np.inf))
    eta = np.asarray(attract.eta_power(g, Params(beta3=2.0), ColonyConfig()))
    assert np.all(eta[~valid] == 0) and np.all(eta[valid] > 0)
    # a zero exponent switches a term off
    off = np.asarray(attract.eta_power(g, Params(beta1=0.0, beta2=0.0, beta3=0.0), ColonyConfig()))
    np.testing.assert_array_equal(off[valid], 1.0)
