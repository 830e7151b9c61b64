"""The Gymnasium environment, on a point robot and on a platform robot alike: it passes
Gymnasium's checker, resets reproducibly, a scripted policy reaches the target, no torque ends
in a fault, the scene's own law is the reference, and it renders without a display."""

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import parallel_npd.gym as pg

# (scene, task dimension, actuators)
SCENES = [("tuned", 2, 3), ("four_rrr", 3, 4)]


@pytest.mark.parametrize("scene,dim,m", SCENES)
def test_the_environment_passes_check_env(scene, dim, m):
    env = gymnasium.make("parallel_npd/ReachTarget-v0", scene=scene, render_mode="rgb_array")
    assert env.observation_space.shape == (3 * dim + 4 * m,)
    assert env.action_space.shape == (m,)
    check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("scene,dim,m", SCENES)
def test_reset_with_a_seed_is_reproducible(scene, dim, m):
    env = gymnasium.make("parallel_npd/ReachTarget-v0", scene=scene)
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


@pytest.mark.parametrize("scene,dim,m", SCENES)
def test_a_scripted_policy_reaches_the_target_and_no_torque_ends_in_a_fault(scene, dim, m):
    env = gymnasium.make("parallel_npd/ReachTarget-v0", scene=scene)
    obs, _ = env.reset(seed=3)
    policy = pg.pd_gravity_policy(env)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    assert truncated and not terminated and info["error_m"] < 1e-3
    env.reset(seed=3)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(np.zeros(m, dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated and reward == -100.0 and info["fault"]
    assert np.isfinite(obs).all()


@pytest.mark.parametrize("scene,dim,m", SCENES)
def test_the_reference_episode_scores_the_scene_s_law(scene, dim, m):
    env = gymnasium.make("parallel_npd/ReachTarget-v0", scene=scene)
    ref = pg.reference_episode(env, seed=3)
    assert ref["fault"] is None and ref["steps"] == 200 and ref["final_error_m"] < 2e-3


@pytest.mark.parametrize("scene,dim,m", SCENES)
def test_render_draws_the_robot(scene, dim, m):
    env = gymnasium.make("parallel_npd/ReachTarget-v0", scene=scene, render_mode="rgb_array")
    env.reset(seed=1)
    img = env.render()
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8
    assert (img < 255).any(axis=2).sum() > 200  # links, bases, target
