#!/usr/bin/env python3
"""The Gymnasium environment with three policies: random torques, a scripted PD + gravity from
the observation, and the scene's own law (the paper's neural PD on the tuned scene) as the
reference a learned policy has to beat. Nothing is trained.

Usage: python3 python/examples/reach_target.py [--episodes 5]
"""

import argparse

import gymnasium
import numpy as np

import parallel_npd.gym as pg


def episode(env, policy, seed):
    obs, info = env.reset(seed=seed)
    total = 0.0
    for _ in range(env.unwrapped.max_steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        total += reward
        if terminated or truncated:
            break
    return total, info["error_m"], info["fault"]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--episodes", type=int, default=5)
    args = ap.parse_args()
    env = gymnasium.make("parallel_npd/ReachTarget-v0")
    scripted = pg.pd_gravity_policy(env)
    rows = {"random": [], "scripted PD + gravity": [], "neural PD (the scene's law)": []}
    for seed in range(args.episodes):
        rows["random"].append(episode(env, lambda _obs: env.action_space.sample(), seed))
        rows["scripted PD + gravity"].append(episode(env, scripted, seed))
        ref = pg.reference_episode(env, seed)
        rows["neural PD (the scene's law)"].append((ref["return"], ref["final_error_m"], ref["fault"]))
    print(f"{'policy':<30} {'mean return':>12} {'final |X~| mm':>14} {'faults':>7}")
    for name, results in rows.items():
        ret = np.mean([r[0] for r in results])
        err = np.median([r[1] for r in results]) * 1e3
        faults = sum(r[2] is not None for r in results)
        print(f"{name:<30} {ret:>12.1f} {err:>14.3f} {faults:>7}")
    env.close()


if __name__ == "__main__":
    main()
