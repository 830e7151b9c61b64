#!/usr/bin/env python3
"""Every peer side by side on one swing case, in one run, in one table.

The swing case (`scenes/swing.toml`): the paper robot under a weak joint-space spring about
X(t0) with light damping (Kq = 3, Kd = 0.01), gravity making it sag and swing, 2 s at
dt = 1 ms, the law sampled every step and held over it. The reference is our analytic RK4 at
dt = 1e-4 with the same law sampled every 1 ms and held (so only the integration differs),
against which every system's end-effector path is measured at the 1 ms samples:

  ours      the analytic RK4 at 1 ms and the rapier engine at 1 ms, the open chain as
            multibodies (the default) and as impulse joints (`parallel-npd run`)
  MuJoCo    Euler, RK4, implicitfast (`peers/mujoco/compare.py`'s model and loop)
  Pinocchio constraintDynamics with two CONTACT_3D closures, RK4 (`peers/pinocchio/swing.py`)
  Drake     a discrete SAP plant with two ball constraints (`peers/drake/swing.py`)

Per-step times: ours from `parallel-npd run --json` (wall time over the steps of a 10 s run
writing no outputs: recording every 10 ms and the run-time checks included), MuJoCo
from its C rollout replaying its own torques, Pinocchio and Drake from their Python loops (the
law and the bookkeeping in Python: an upper bound on their step).

Usage, from the repository root (Drake needs Python >= 3.12):
    python3.12 -m venv /tmp/peers && /tmp/peers/bin/pip install pin==4.1.0 drake==1.58.0 mujoco==4.0.1
    /tmp/peers/bin/python peers/compare_all.py [--duration 2] [--json]
"""

import argparse
import importlib.util
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCENE = "scenes/swing.toml"


def ours(args, capture=True):
    """Runs the release binary (`PARALLEL_NPD` if set, else `cargo run --release`)."""
    binary = os.environ.get("PARALLEL_NPD")
    cmd = ([binary] if binary else ["cargo", "run", "--release", "--quiet", "--"]) + args
    return subprocess.run(cmd, cwd=ROOT, check=True, text=True,
                          stdout=subprocess.PIPE if capture else None).stdout


def our_path(scene, model, duration, every, tmp):
    csv_path = os.path.join(tmp, f"{model}_{every}.csv")
    ours(["run", scene, "--model", model, "--duration", str(duration), "--record-every",
          str(every), "--csv", csv_path, "--json"])
    rows = [l.split(",") for l in open(csv_path).read().splitlines()[1:]]
    gap = [float(r[11]) for r in rows if r[11]]
    return np.array([[float(r[2]), float(r[3])] for r in rows]), (max(gap) if gap else None)


def our_step_us(scene, model, duration):
    out = json.loads(ours(["run", scene, "--model", model, "--duration", str(duration), "--json"]))
    return 1e6 * out["wall_s"] / (duration / 1e-3)


def peer(script, desc_path, duration):
    out = subprocess.run([sys.executable, os.path.join(ROOT, "peers", script), desc_path,
                          str(duration)], check=True, text=True, stdout=subprocess.PIPE).stdout
    d = json.loads(out)
    return np.array(d["x"]), max(d["gap"]), d["us_per_step"]


def mujoco_rows(desc, reference, duration):
    spec = importlib.util.spec_from_file_location("mj", os.path.join(ROOT, "peers/mujoco/compare.py"))
    mj = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mj)
    law = mj.joint_pd(SCENE, desc)
    nstep = int(round(duration / desc["dt"]))
    rows = []
    for name, integ in [("Euler", mj.mujoco.mjtIntegrator.mjINT_EULER),
                        ("RK4", mj.mujoco.mjtIntegrator.mjINT_RK4),
                        ("implicitfast", mj.mujoco.mjtIntegrator.mjINT_IMPLICITFAST)]:
        model = mj.mujoco.MjModel.from_xml_string(mj.mjcf(desc, "0.02 1"))
        model.opt.integrator = integ
        ee, torques, gap = mj.mujoco_run(model, desc, law, nstep)
        d = np.linalg.norm(ee - reference[: nstep + 1], axis=1).max()
        rows.append((f"MuJoCo {mj.mujoco.__version__}, {name}", mj.time_rollout(model, torques, nstep), d, gap))
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=2.0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        desc = json.loads(ours(["describe", SCENE]))
        desc["law"] = {"kq": 3.0, "kd": 0.01}
        desc_path = os.path.join(tmp, "desc.json")
        json.dump(desc, open(desc_path, "w"))
        # The same law sampled every 1 ms and held, integrated at 1e-4: only the integration
        # differs from the 1 ms runs (a finer control period would change the law's sampling).
        fine = open(os.path.join(ROOT, SCENE)).read().replace("dt = 0.001 ", "dt = 0.0001 ")
        strip = lambda text: text.replace('rrd = "out/{scene}.rrd"', "").replace('plots = "out/{scene}"', "")
        fine_path = os.path.join(tmp, "swing_fine.toml")
        open(fine_path, "w").write(strip(fine))
        # Timing runs write nothing (the scene's own outputs would dominate a 2 s run).
        quiet_path = os.path.join(tmp, "swing_quiet.toml")
        open(quiet_path, "w").write(strip(open(os.path.join(ROOT, SCENE)).read()))
        # The engine with the open chain as impulse joints (`simulation.joints`).
        impulse_path = os.path.join(tmp, "swing_impulse.toml")
        open(impulse_path, "w").write(strip(open(os.path.join(ROOT, SCENE)).read()).replace(
            "[simulation]", '[simulation]\njoints = "impulse"'))
        reference, _ = our_path(fine_path, "analytic", args.duration, 10, tmp)
        rows = []
        for scene, timing, model, name in [
                (SCENE, quiet_path, "analytic", "ours, analytic RK4"),
                (SCENE, quiet_path, "engine", "ours, rapier engine (multibody)"),
                (impulse_path, impulse_path, "engine", "ours, rapier engine (impulse joints)")]:
            x, gap = our_path(scene, model, args.duration, 1, tmp)
            d = np.linalg.norm(x - reference[: len(x)], axis=1).max()
            rows.append((name, our_step_us(timing, model, 10.0), d, gap))
        rows += mujoco_rows(desc, reference, args.duration)
        import pinocchio
        x, gap, us = peer("pinocchio/swing.py", desc_path, args.duration)
        rows.append((f"Pinocchio {pinocchio.__version__}, RK4 (Python loop)", us,
                     np.linalg.norm(x - reference[: len(x)], axis=1).max(), gap))
        import pydrake
        x, gap, us = peer("drake/swing.py", desc_path, args.duration)
        rows.append((f"Drake {pydrake.__version__ if hasattr(pydrake, '__version__') else '1.58'}, SAP (Python loop)",
                     us, np.linalg.norm(x - reference[: len(x)], axis=1).max(), gap))
    if args.json:
        print(json.dumps([{"system": r[0], "us_per_step": r[1], "max_dx_vs_reference_m": r[2],
                           "max_loop_gap_m": r[3]} for r in rows], indent=2))
        return
    print(f"swing case, {args.duration} s at dt = 1 ms; reference: our analytic RK4 at dt = 1e-4")
    print(f"{'system':<44} {'us/step':>9} {'max |dX| vs ref':>16} {'loop gap':>10}")
    for name, us, d, gap in rows:
        g = "-" if gap is None else f"{gap:.1e} m"
        print(f"{name:<44} {us:>9.2f} {d:>14.2e} m {g:>10}")


if __name__ == "__main__":
    main()
