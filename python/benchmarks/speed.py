#!/usr/bin/env python3
"""What the Python layer costs, beside MuJoCo's Python API on the same robot and machine.

Prints (and with --json, one JSON object):
  1. step_overhead_us: Sim.step() called once per physics step, minus the same steps taken in
     one call (Sim.step(steps=N)): what crossing into Python costs per step (target <= 1.5 us);
  2. rollout_over_sweep_1t: simulated seconds per wall second of rollout() on one thread over
     those of the Rust sweep on one thread (sweep("throughput", threads=1)), the same scene,
     law and duration (target >= 0.8);
  3. python_law_us: the cost of one call of a law written in Python (PD + gravity) over the
     same law built in, per control sample;
and MuJoCo's mj_step from Python and its C rollout, per step, on the paper robot (closed by
equality constraints, as peers/mujoco/compare.py builds it), when mujoco is installed
(pip install mujoco==4.0.1).

Usage (from the repository root, the package installed): python3 python/benchmarks/speed.py
"""

import argparse
import importlib.util
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import parallel_npd as npd

ROOT = Path(__file__).resolve().parents[2]


def best_of(f, repeats=5):
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t0)
    return best


def step_overhead(model="analytic", n=5000):
    sim = npd.Sim("paper", model=model)

    def one_by_one():
        sim.reset()
        for _ in range(n):
            sim.step()

    def batched():
        sim.reset()
        sim.step(steps=n)

    per_call = best_of(one_by_one) / n * 1e6
    inside = best_of(batched) / n * 1e6
    return {"per_call_us": per_call, "rust_step_us": inside, "overhead_us": per_call - inside}


def rollout_over_sweep(samples=40, duration=2.0):
    out = Path(tempfile.mkdtemp())
    try:
        t0 = time.perf_counter()
        npd.sweep("throughput", out / "sweep", samples=samples, duration=duration, threads=1)
        sweep_rate = samples * duration / (time.perf_counter() - t0)
    finally:
        shutil.rmtree(out, ignore_errors=True)
    scene = npd.Scene.open("tuned")
    _, control, _ = scene.timing
    steps = round(duration / control)
    vary = [
        {"param": "estimate.lengths", "dist": "uniform", "lo": 0.0, "hi": 0.3},
        {"param": "estimate.bases", "dist": "uniform", "lo": 0.0, "hi": 0.0375},
    ]
    t0 = time.perf_counter()
    npd.rollout(scene, samples, steps=steps, vary=vary, seed=1, threads=1)
    rollout_rate = samples * duration / (time.perf_counter() - t0)
    return {
        "sweep_sim_s_per_wall_s_1t": sweep_rate,
        "rollout_sim_s_per_wall_s_1t": rollout_rate,
        "ratio": rollout_rate / sweep_rate,
    }


class PdGravityPy:
    def __init__(self, params, context):
        self.kp, self.kd = params["kp"], params["kd"]
        self.robot, self.m = context["estimated"], context["actuators"]

    def torque(self, obs):
        _, _, g = self.robot.MCG(obs["x"])
        force = self.kp * (obs["x_d"] - obs["x"]) + g
        return self.robot.resolve(obs["x"], force) - self.kd * obs["qdot"][: self.m]


def python_law(duration=2.0):
    if "pd_python_speed" not in npd.laws():
        npd.register_law("pd_python_speed", PdGravityPy)
    d = npd.Scene.open("tuned").to_dict()
    d["outputs"] = {}
    d["controller"] = {"law": "pd_python_speed", "params": {"kp": 400.0, "kd": 0.5}}
    ours = npd.Scene.from_dict(d)
    d["controller"] = {"law": "pd_gravity", "kp": 400.0, "kd": 0.5, "gravity_model": "estimated"}
    built_in = npd.Scene.from_dict(d)
    t_py = best_of(lambda: ours.run(model="analytic", duration=duration), 3)
    t_rs = best_of(lambda: built_in.run(model="analytic", duration=duration), 3)
    _, control, _ = ours.timing
    samples = duration / control
    return {"per_call_us": (t_py - t_rs) / samples * 1e6, "calls": samples}


def mujoco_figures(n=5000):
    try:
        import mujoco
        from mujoco import rollout
    except ImportError:
        return {"installed": False, "how": "pip install mujoco==4.0.1"}
    spec = importlib.util.spec_from_file_location("compare", ROOT / "peers" / "mujoco" / "compare.py")
    compare = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(compare)
    scene = npd.Scene.open("paper")
    robot = scene.robot
    desc = {"robot": robot.description(), "q0": robot.ik(np.array(scene.x0)).tolist(), "dt": scene.timing[0]}
    model = mujoco.MjModel.from_xml_string(compare.mjcf(desc, "0.02 1"))
    data = mujoco.MjData(model)

    def steps():
        mujoco.mj_resetData(model, data)
        for _ in range(n):
            mujoco.mj_step(model, data)

    per_step = best_of(steps) / n * 1e6
    torques = np.zeros((n, model.nu))
    c_rollout = compare.time_rollout(model, torques, n, repeats=5)
    return {"installed": True, "version": mujoco.__version__, "mj_step_from_python_us": per_step,
            "c_rollout_us": c_rollout}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    report = {
        "parallel_npd": npd.__version__,
        "step_analytic": step_overhead("analytic"),
        "step_engine": step_overhead("engine"),
        "rollout": rollout_over_sweep(),
        "python_law": python_law(),
        "mujoco": mujoco_figures(),
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    s, e, r, p, m = (report[k] for k in ("step_analytic", "step_engine", "rollout", "python_law", "mujoco"))
    print(f"Sim.step from Python, analytic: {s['per_call_us']:.2f} us/step "
          f"(Rust step {s['rust_step_us']:.2f} us, overhead {s['overhead_us']:.2f} us; target <= 1.5)")
    print(f"Sim.step from Python, engine:   {e['per_call_us']:.2f} us/step "
          f"(Rust step {e['rust_step_us']:.2f} us, overhead {e['overhead_us']:.2f} us)")
    print(f"rollout, 1 thread: {r['rollout_sim_s_per_wall_s_1t']:.0f} sim s / wall s; the Rust "
          f"sweep {r['sweep_sim_s_per_wall_s_1t']:.0f}; ratio {r['ratio']:.2f} (target >= 0.8)")
    print(f"a law written in Python: {p['per_call_us']:.1f} us per call more than the same law built in")
    if m["installed"]:
        print(f"MuJoCo {m['version']}, the same robot: mj_step from Python {m['mj_step_from_python_us']:.2f} "
              f"us/step; its C rollout {m['c_rollout_us']:.2f} us/step")
    else:
        print(f"MuJoCo: not installed ({m['how']})")


if __name__ == "__main__":
    sys.exit(main())
