"""The stepping simulation: under the scene's law it is the scene's run; under given torques
it is the open loop; a fault ends it and says why; reset is reproducible."""

import numpy as np
import pytest

import parallel_npd as npd


@pytest.mark.parametrize("model", ["analytic", "engine"])
def test_stepping_under_the_law_is_the_scene_s_run(model):
    scene = npd.Scene.open("tuned")
    run = scene.run(model=model, duration=0.5, every_sample=True)["traces"][model]
    sim = npd.Sim(scene, model=model)
    assert sim.step(steps=500)
    obs = sim.observation()
    assert obs["t"] == pytest.approx(0.5)
    np.testing.assert_array_equal(obs["x"], run["x"][-1])
    assert (obs["loop_gap"] is None) == (model == "analytic")


def test_given_torques_drive_it_open_loop_and_a_fall_is_a_fault():
    sim = npd.Sim("tuned", law="external")
    state = sim.state()
    assert state.shape == (4 + 12,)
    # No torque: the robot falls until a singular pose stops it.
    ok = sim.step(np.zeros(3), steps=2000)
    assert not ok and "singular" in sim.fault or "unreachable" in sim.fault
    assert not sim.step(steps=1)
    sim.reset()
    assert sim.fault is None and sim.t == 0.0
    np.testing.assert_array_equal(sim.state(), state)
    with pytest.raises(npd.SceneError):
        sim.step(np.zeros(2))
    with pytest.raises(npd.SceneError):
        npd.Sim("tuned").step(np.zeros(3))


def test_reset_moves_the_start_and_target_and_checks_them():
    sim = npd.Sim("tuned", law="external")
    sim.reset(x=[0.13, 0.22], target=[0.12, 0.23])
    obs = sim.observation()
    np.testing.assert_allclose(obs["x"], [0.13, 0.22])
    np.testing.assert_allclose(obs["x_d"], [0.12, 0.23])
    with pytest.raises(npd.SceneError) as e:
        sim.reset(x=[1.0, 1.0])
    assert e.value.field is not None and e.value.field.startswith("initial")
