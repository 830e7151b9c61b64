"""The batched rollout: shapes, the same draws for every thread count, open-loop torques as in
a stepped simulation, and the draws a sweep would make."""

import numpy as np
import pytest

import parallel_npd as npd

VARY = [{"param": "robot.payload", "dist": "uniform", "lo": 0.0, "hi": 0.5}]


def test_rollout_gives_n_by_steps_arrays_the_same_on_any_thread_count():
    one = npd.rollout("tuned", 6, steps=100, vary=VARY, seed=4, threads=1)
    two = npd.rollout("tuned", 6, steps=100, vary=VARY, seed=4, threads=2)
    assert one["x"].shape == (6, 100, 2) and one["tau"].shape == (6, 100, 3)
    assert one["q"].shape == (6, 100, 6) and one["values"].shape == (6, 1)
    assert one["params"] == ["robot.payload"]
    for k in ("x", "xdot", "q", "tau", "values"):
        np.testing.assert_array_equal(one[k], two[k])
    assert len(set(one["values"][:, 0])) == 6 and (one["values"] <= 0.5).all()
    np.testing.assert_allclose(one["t"][-1], 0.1)


@pytest.mark.parametrize(
    "scene, law",
    [
        ("tuned", None),
        ("four_rrr", None),
        ("tuned", {"law": "computed_torque", "omega": 28.0, "zeta": 1.0}),
        ("tuned", {"law": "slotine_li", "omega": 28.0, "zeta": 1.0, "gamma": 5.0}),
    ],
)
def test_four_simulations_per_core_give_the_numbers_of_one_at_a_time(scene, law):
    # n = 1 runs its draw alone; n = 4 runs the same first draw in SIMD lanes beside three
    # (the neural PD in lanes on both kinds, Slotine-Li in lanes; a law without state sampled
    # lane by lane).
    vary = [{"param": "estimate.relative_error", "dist": "uniform", "lo": -0.05, "hi": 0.05}]
    alone = npd.rollout(scene, 1, steps=200, vary=vary, seed=4, law=law)
    lanes = npd.rollout(scene, 4, steps=200, vary=vary, seed=4, law=law)
    for k in ("x", "xdot", "q", "tau", "values"):
        np.testing.assert_array_equal(lanes[k][:1], alone[k])
    assert not np.isnan(lanes["x"]).any()


def test_given_torques_roll_out_as_the_stepped_simulation():
    rng = np.random.default_rng(0)
    tau = rng.uniform(-0.5, 0.5, size=(2, 50, 3))
    out = npd.rollout("tuned", 2, steps=50, torques=tau)
    sim = npd.Sim("tuned", law="external")
    for k in range(50):
        sim.step(tau[1, k], steps=1)
    np.testing.assert_allclose(out["x"][1, -1], sim.state()[:2], atol=1e-14)
    np.testing.assert_array_equal(out["tau"][1], tau[1])
    with pytest.raises(npd.SceneError) as e:
        npd.rollout("tuned", 2, steps=50, torques=tau[:, :10])
    assert e.value.field == "torques"


def test_a_fault_leaves_nan_and_says_why():
    out = npd.rollout("tuned", 1, steps=2000, torques=np.zeros((1, 2000, 3)))
    assert out["fault"][0] is not None
    assert np.isnan(out["x"][0, -1]).all() and not np.isnan(out["x"][0, 0]).any()


def test_a_law_given_as_a_controller_table_runs_in_every_simulation():
    law = {"law": "computed_torque", "omega": 28.0, "zeta": 1.0}
    out = npd.rollout("tuned", 3, steps=500, law=law, vary=VARY, seed=2)
    errors = np.linalg.norm(out["x"][:, -1] - np.array([0.1, 0.24]), axis=1)
    # Computed torque without the payload in its model: a few mm off, more for more payload.
    assert (errors > 1e-4).all() and (errors < 2e-2).all()
    order = np.argsort(out["values"][:, 0])
    assert (np.diff(errors[order]) > 0).all()
    with pytest.raises(npd.SceneError) as e:
        npd.rollout("tuned", 1, steps=5, law={"law": "computed_torque", "omega": "fast"})
    assert e.value.field == "law.omega"
