"""The robot from Python: kinematics against finite differences, eq. (8)'s properties, the
inverse dynamics against the forward dynamics, redundancy resolution."""

import numpy as np
import pytest

import parallel_npd as npd

X = np.array([0.12, 0.22])


@pytest.mark.parametrize("preset", ["paper", "five_bar", "four_branch"])
def test_ik_and_fk_invert_each_other_and_s_is_the_rate_map(preset):
    r = npd.Robot.preset(preset)
    # The start of the shipped scene of that robot: inside its workspace.
    x = np.array(npd.Scene.open({"paper": "tuned"}.get(preset, preset)).x0)
    q = r.ik(x)
    assert q.shape == (2 * r.n,)
    np.testing.assert_allclose(r.fk(q[: r.n], guess=x), x, atol=1e-12)
    v, h = np.array([0.03, -0.02]), 1e-6
    dq = (r.ik(x + h * v) - r.ik(x - h * v)) / (2 * h)
    np.testing.assert_allclose(r.S(x) @ v, dq[: r.n], atol=1e-7)
    np.testing.assert_allclose(r.W(x) @ v, dq, atol=1e-7)


def test_the_task_space_dynamics_keep_properties_1_and_2():
    r = npd.Robot.preset("paper")
    v = np.array([0.05, -0.02])
    m, c, g = r.MCG(X, v)
    np.testing.assert_allclose(m, m.T, atol=1e-14)
    assert np.linalg.eigvalsh(m).min() > 0
    h = 1e-6
    m_dot = (r.MCG(X + h * v)[0] - r.MCG(X - h * v)[0]) / (2 * h)
    np.testing.assert_allclose(m_dot, c + c.T, atol=1e-7)
    assert g[1] > 0  # G of eq. (8) is the force that holds the weight


def test_the_inverse_dynamics_gives_the_acceleration_asked():
    r = npd.Robot.preset("paper")
    v, a = np.array([0.05, -0.02]), np.array([0.3, -0.1])
    tau = r.inverse_dynamics(X, v, a)
    np.testing.assert_allclose(r.forward_dynamics(X, v, tau), a, atol=1e-10)
    # Within limits and with a preload: the same acceleration, every drive on its side.
    tau = r.inverse_dynamics(X, v, a, limits=[3.0, 3.0, 3.0], preload=0.2)
    np.testing.assert_allclose(r.forward_dynamics(X, v, tau), a, atol=1e-9)
    assert np.abs(tau).max() <= 3.0 + 1e-12 and np.abs(tau).min() >= 0.2 - 1e-12


def test_redundancy_resolution_is_least_norm_and_names_what_it_cannot_do():
    r = npd.Robot.preset("paper")
    f = np.array([1.0, 2.0])
    tau = r.resolve(X, f)
    s = r.S(X)
    np.testing.assert_allclose(s.T @ tau, f, atol=1e-12)
    np.testing.assert_allclose(tau, np.linalg.pinv(s.T) @ f, atol=1e-12)
    with pytest.raises(npd.SceneError) as e:
        r.resolve(X, np.array([100.0, 0.0]), limits=[1.0, 1.0, 1.0])
    assert "out of reach" in str(e.value)
    with pytest.raises(npd.SceneError):
        r.ik(np.array([5.0, 5.0]))
    with pytest.raises(npd.SceneError):
        r.ik(np.array([0.1, 0.2, 0.3]))
