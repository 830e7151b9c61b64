"""The Gymnasium environment passes Gymnasium's checker, resets reproducibly, ends on a fault,
and renders without a display."""

import gymnasium
import numpy as np
from gymnasium.utils.env_checker import check_env

import parallel_npd.gym as pg


def test_the_environment_passes_check_env():
    env = gymnasium.make("parallel_npd/ReachTarget-v0", render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)


def test_reset_with_a_seed_is_reproducible():
    env = gymnasium.make("parallel_npd/ReachTarget-v0")
    a, _ = env.reset(seed=7)
    b, _ = env.reset(seed=7)
    c, _ = env.reset(seed=8)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_a_scripted_policy_reaches_the_target_and_no_torque_ends_in_a_fault():
    env = gymnasium.make("parallel_npd/ReachTarget-v0")
    obs, _ = env.reset(seed=3)
    policy = pg.pd_gravity_policy(env)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        if terminated or truncated:
            break
    assert truncated and not terminated and info["error_m"] < 1e-3
    env.reset(seed=3)
    for _ in range(200):
        obs, reward, terminated, truncated, info = env.step(np.zeros(3, dtype=np.float32))
        if terminated or truncated:
            break
    assert terminated and reward == -100.0 and info["fault"]
    assert np.isfinite(obs).all()


def test_the_reference_episode_scores_the_scene_s_law():
    env = gymnasium.make("parallel_npd/ReachTarget-v0")
    ref = pg.reference_episode(env, seed=3)
    assert ref["fault"] is None and ref["steps"] == 200 and ref["final_error_m"] < 2e-3


def test_render_draws_the_robot():
    env = gymnasium.make("parallel_npd/ReachTarget-v0", render_mode="rgb_array")
    env.reset(seed=1)
    img = env.render()
    assert img.shape == (256, 256, 3) and img.dtype == np.uint8
    assert (img < 255).any(axis=2).sum() > 200  # links, bases, target
