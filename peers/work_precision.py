#!/usr/bin/env python3
"""Work-precision diagrams: error against cost for every simulator over its step sizes and
settings, on the same robot, from the same state, under the same joint-space law.

What it does, in one run on one machine:
  1. runs `examples/work_precision.rs` on each case: the converged reference (our analytic
     model, RK4 at dt = 1/32 ms with the law at every stage), our analytic RK4 over dt
     0.25-4 ms (law continuous, and held over each step), our engine with multibody and with
     impulse joints over dt 0.25-2 ms x solver iterations 1/2/4/8; each point's largest
     end-effector error from the reference on a 4 ms grid and its wall time per simulated ms;
  2. builds the robot in MuJoCo (`peers/mujoco/compare.py`'s MJCF: hinges, the loops closed by
     `connect` constraints) with the scene's joint PD as MuJoCo's own joint springs and dampers
     (the same continuous-time law), and runs Euler, RK4 and implicitfast over dt 0.25-4 ms in
     its C rollout: the same error against the same reference, and its cost per simulated ms
     (best of five rollouts);
  3. writes the points as JSON, a table, and one log-log figure per case.

The cases are `scenes/swing.toml` (a weak spring about X(t0): the robot sags and swings) and
`scenes/baseline_joint_pd.toml` (a set point held by a stiffer joint PD). MuJoCo runs the law
as joint springs, so only joint-space laws can be compared this way; the neural PD's set point
(`scenes/tuned.toml`) runs on our simulators only (`--ours-only CASE`).

Usage (from the repository root, after `pip install mujoco==4.0.1 matplotlib`):
    python3 peers/work_precision.py [--duration 2] [--out out/work_precision]
        [--ours-only scenes/tuned.toml] [--solref "0.02 1"]
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import time
import tomllib

try:
    import mujoco
    import numpy as np
    from mujoco import rollout
except ImportError:
    sys.exit("needs MuJoCo: pip install mujoco==4.0.1 matplotlib")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "peers", "mujoco"))
from compare import mjcf  # noqa: E402  (the MJCF of the robot, shared with compare.py)

MUJOCO_DTS = [0.25e-3, 0.5e-3, 1e-3, 2e-3, 4e-3]
INTEGRATORS = [("mujoco_euler", mujoco.mjtIntegrator.mjINT_EULER),
               ("mujoco_rk4", mujoco.mjtIntegrator.mjINT_RK4),
               ("mujoco_implicitfast", mujoco.mjtIntegrator.mjINT_IMPLICITFAST)]


def cargo(args):
    """A cargo command at the repository root, its standard output."""
    out = subprocess.run(["cargo"] + args, cwd=ROOT, check=True, text=True,
                         stdout=subprocess.PIPE)
    return out.stdout


def ours(scene, duration):
    """Our series and the reference, from the example."""
    return json.loads(cargo(["run", "--release", "--quiet", "-p", "parallel_npd", "--example",
                             "work_precision", "--", scene, "--duration", str(duration)]))


def springs(scene, desc):
    """The scene's joint PD (`control::JointPd`, gains per joint) as MuJoCo joint springs:
    stiffness kq, rest angle at the target's joint angle (offset from q(t0)), damping kd."""
    with open(os.path.join(ROOT, scene), "rb") as f:
        ctrl = tomllib.load(f)["controller"]
    if ctrl.get("law") != "joint_pd":
        sys.exit(f"{scene}: MuJoCo runs joint_pd laws only (as joint springs); "
                 f"use --ours-only for {ctrl.get('law')!r}")
    n = len(desc["robot"]["branches"])
    kq = np.broadcast_to(np.asarray(ctrl["kq"], float), (n,))
    kd = np.broadcast_to(np.asarray(ctrl["kd"], float), (n,))
    if len(desc["targets"]) != 1:
        sys.exit(f"{scene}: one fixed target only")
    q_des = np.array(desc["targets"][0]["q_estimated"][:n])
    q0 = np.array(desc["q0"][:n])
    return [(kq[i], q_des[i] - q0[i], kd[i]) for i in range(n)]


def mujoco_point(model, ref, duration, repeats=5):
    """One MuJoCo setting: the largest end-effector error on the reference's grid and the
    rollout's wall time per simulated ms (best of `repeats`), or the reason it failed."""
    nstep = int(round(duration / model.opt.timestep))
    every = int(round(ref["grid_s"] / model.opt.timestep))
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    ctrl = np.zeros((1, nstep, model.nu))
    states = np.zeros((1, nstep, state0.size))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout.rollout(model, data, state0[None, :], ctrl, state=states)
        best = min(best, time.perf_counter() - t0)
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "b1_tip")
    x_ref = np.asarray(ref["reference"]["x"])
    worst = 0.0
    for g in range(1, min(len(x_ref), nstep // every + 1)):
        mujoco.mj_setState(model, data, states[0, g * every - 1], spec)
        mujoco.mj_kinematics(model, data)
        x = data.site_xpos[tip][:2]
        if not np.all(np.isfinite(x)):
            return None, 1e3 * best / (duration * 1e3), "not finite"
        worst = max(worst, float(np.linalg.norm(x - x_ref[g])))
    return worst, 1e6 * best / (duration * 1e3), None


def mujoco_series(scene, ref, duration, solref):
    """Every MuJoCo integrator over its step sizes on `scene`."""
    desc = json.loads(cargo(["run", "--release", "--quiet", "--bin", "parallel-npd", "--",
                             "describe", scene]))
    law = springs(scene, desc)
    points = []
    for name, integ in INTEGRATORS:
        for dt in MUJOCO_DTS:
            model = mujoco.MjModel.from_xml_string(mjcf(desc, solref, law))
            model.opt.integrator = integ
            model.opt.timestep = dt
            err, cost, fault = mujoco_point(model, ref, duration)
            if err is not None and err > 1.0:
                err, fault = None, f"diverged ({err:.3g} m)"
            points.append({"method": name, "dt_s": dt, "iterations": None, "max_dx_m": err,
                           "us_per_sim_ms": cost, "fault": fault})
            print(".", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return points


def series_of(points):
    """Points grouped by method (and, for the engine, iterations), ordered by dt."""
    groups = {}
    for p in points:
        key = p["method"] + (f" ({p['iterations']} it.)" if p["iterations"] else "")
        groups.setdefault(key, []).append(p)
    return {k: sorted(v, key=lambda p: p["dt_s"]) for k, v in groups.items()}


def table(case):
    """The case as a Markdown table: per series, error and cost at each dt."""
    lines = [f"{case['scene']}, {case['duration_s']} s: error (max |dX|, m) / cost (us per "
             f"simulated ms); reference self-error {case['reference']['self_error_m']:.1e} m",
             "", "| series | " + " | ".join(f"dt {1e3 * d:g} ms" for d in MUJOCO_DTS) + " |",
             "|---|" + "---|" * len(MUJOCO_DTS)]
    for name, pts in series_of(case["series"]).items():
        by_dt = {round(p["dt_s"] * 1e6): p for p in pts}
        cells = []
        for d in MUJOCO_DTS:
            p = by_dt.get(round(d * 1e6))
            if p is None:
                cells.append("")
            elif p["max_dx_m"] is None:
                cells.append(f"fault / {p['us_per_sim_ms']:.0f}")
            else:
                cells.append(f"{p['max_dx_m']:.1e} / {p['us_per_sim_ms']:.0f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def figure(case, path):
    """The log-log diagram of one case."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 5.5))
    styles = {"analytic": ("tab:blue", "o"), "engine_multibody": ("tab:green", "s"),
              "engine_impulse": ("tab:olive", "D"), "mujoco": ("tab:red", "^")}
    for name, pts in series_of(case["series"]).items():
        pts = [p for p in pts if p["max_dx_m"] is not None and p["max_dx_m"] > 0]
        if not pts:
            continue
        family = next((k for k in styles if name.startswith(k)), "mujoco")
        color, marker = styles[family]
        dashed = "zoh" in name or "implicit" in name or "(1 it.)" in name or "(2 it.)" in name
        ax.loglog([p["us_per_sim_ms"] for p in pts], [p["max_dx_m"] for p in pts],
                  marker=marker, color=color, linestyle="--" if dashed else "-",
                  alpha=0.55 if "it.)" in name and "(4 it.)" not in name else 1.0,
                  label=name.replace("_", " "))
    ax.set_xlabel("cost: wall time per simulated ms (us)")
    ax.set_ylabel("error: max |dX| from the converged reference (m)")
    ax.set_title(f"{os.path.basename(case['scene'])}: work-precision "
                 f"({case['machine']}, {case['date']})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--out", default="out/work_precision")
    ap.add_argument("--cases", nargs="*",
                    default=["scenes/swing.toml", "scenes/baseline_joint_pd.toml"])
    ap.add_argument("--ours-only", nargs="*", default=["scenes/tuned.toml"])
    ap.add_argument("--solref", default="0.02 1",
                    help="MuJoCo solref of the loop closures (default: MuJoCo's own)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    machine = f"{platform.machine()}, {os.cpu_count()} cores"
    report = {"mujoco_version": mujoco.__version__, "solref": args.solref, "machine": machine,
              "date": time.strftime("%Y-%m-%d"), "cases": []}
    for scene in args.cases + args.ours_only:
        case = ours(scene, args.duration)
        if scene in args.cases:
            case["series"] += mujoco_series(scene, case, args.duration, args.solref)
        case.update(machine=machine, date=report["date"])
        report["cases"].append(case)
        name = os.path.splitext(os.path.basename(scene))[0]
        figure(case, os.path.join(args.out, f"{name}.png"))
        print(table(case) + "\n")
    for case in report["cases"]:
        del case["reference"]["t"], case["reference"]["x"]
    with open(os.path.join(args.out, "work_precision.json"), "w") as f:
        json.dump(report, f, indent=1)
    print(f"written: {args.out}/work_precision.json and one PNG per case")


if __name__ == "__main__":
    main()
