#!/usr/bin/env python3
"""Work-precision diagrams: error against cost for every simulator over its step sizes and
settings, on the same robot, from the same state, under the same sampled law.

The law is digital, as on a real controller and in the scenes: sampled every control period Tc
and held in between. Every simulator integrates the same sampled loop, so a point's error is how
well it integrates the robot between samples, not how the sampling changes the loop.

What it does, in one run on one machine:
  1. runs `examples/work_precision.rs` on each case: the converged reference (our analytic
     model, RK4 at dt = 1/32 ms), our analytic RK4 over dt 0.25-4 ms, our engine with
     multibody and with impulse joints over dt 0.25-2 ms x solver iterations 1/2/4/8 (each dt
     a whole fraction of Tc); each point's largest end-effector error from the reference on a
     4 ms grid and its wall time per simulated ms (the whole run: built, stepped, recorded);
  2. builds the robot in MuJoCo (`peers/mujoco/compare.py`'s MJCF: hinges, the loops closed by
     `connect` constraints) under the scene's joint PD (`compare.py`'s), sampled every Tc, and
     runs Euler, RK4 and implicitfast over the same step sizes, the loop closures at MuJoCo's
     default softness (`--solref`, "0.02 1") and at the stiffest it advises (a time constant
     of two steps, "solref 2dt"): the same error against the same reference, and the cost of
     its C rollout replaying the closed loop's torques per simulated ms (best of five; the
     law's Python is not counted);
  3. where Pinocchio is installed (`pip install pin==4.1.0`), its constraint dynamics
     (`peers/pinocchio/swing.py`'s model: the loops as rigid point constraints) under the same
     sampled law, RK4 over the same step sizes in a Python loop (so its cost includes Python
     between Pinocchio's C++ calls);
     and where Drake is installed (`pip install drake==1.58.0`, Python >= 3.12), its discrete
     plant with SAP (`peers/drake/swing.py`'s: the loops closed by ball constraints) over the
     same step sizes, the law applied between `AdvanceTo` calls;
  4. writes the points as JSON, a Markdown table and one log-log figure per case.

The cases: `scenes/swing.toml` (a weak spring about X(t0); the robot sags and swings; Tc = 4
ms, so every step size fits) and `scenes/baseline_joint_pd.toml` (a set point under a stiffer
joint PD at the scenes' Tc = 1 ms). MuJoCo runs joint-space laws only here; the neural PD's set
points (`scenes/tuned.toml` and the 4-RRR platform's `scenes/platform/four_rrr.toml`, Tc = 1
ms) run on our simulators alone.

Usage (from the repository root, after `pip install mujoco==4.0.1 matplotlib==3.11.2`):
    python3 peers/work_precision.py [--duration 2] [--out out/work_precision]
        [--solref "0.02 1"]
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
    sys.exit("needs MuJoCo: pip install mujoco==4.0.1 matplotlib==3.11.2")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(ROOT, "peers", "mujoco"))
from compare import joint_pd, mjcf  # noqa: E402  (shared with compare.py)

DTS = [0.25e-3, 0.5e-3, 1e-3, 2e-3, 4e-3]
# (scene, control period s, whether MuJoCo runs it)
CASES = [("scenes/swing.toml", 4e-3, True), ("scenes/baseline_joint_pd.toml", 1e-3, True),
         ("scenes/tuned.toml", 1e-3, False), ("scenes/platform/four_rrr.toml", 1e-3, False)]


def peer(path, name):
    """A peer's script as a module (its model builder), or None where the peer is missing."""
    import importlib.util
    spec = importlib.util.spec_from_file_location(name, os.path.join(ROOT, "peers", path))
    module = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(module)
    except ImportError:
        return None
    return module


PINOCCHIO = peer("pinocchio/swing.py", "pinocchio_swing")
DRAKE = peer("drake/swing.py", "drake_swing")
if PINOCCHIO:
    import pinocchio as pin
INTEGRATORS = [("mujoco_euler", mujoco.mjtIntegrator.mjINT_EULER),
               ("mujoco_rk4", mujoco.mjtIntegrator.mjINT_RK4),
               ("mujoco_implicitfast", mujoco.mjtIntegrator.mjINT_IMPLICITFAST)]


def cargo(args):
    """A cargo command at the repository root, its standard output."""
    out = subprocess.run(["cargo"] + args, cwd=ROOT, check=True, text=True,
                         stdout=subprocess.PIPE)
    return out.stdout


def ours(scene, duration, period):
    """Our series and the reference, from the example."""
    return json.loads(cargo(["run", "--release", "--quiet", "-p", "parallel_npd", "--example",
                             "work_precision", "--", scene, "--duration", str(duration),
                             "--control-period", str(period)]))


def closed_loop(model, desc, law, period, grid, duration):
    """MuJoCo under `law` sampled every `period` and held, from our X(t0) at rest: the end
    effector on the grid (from its first point after t = 0), the torque of every step, or the
    reason it failed."""
    data = mujoco.MjData(model)
    dt = model.opt.timestep
    n = len(desc["robot"]["branches"])
    q0 = np.array(desc["q0"][:n])
    adr = [model.joint(f"b{k}_theta").qposadr[0] for k in range(1, n + 1)]
    dof = [model.joint(f"b{k}_theta").dofadr[0] for k in range(1, n + 1)]
    tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "b1_tip")
    hold, every = round(period / dt), round(grid / dt)
    steps = round(duration / dt)
    torques = np.zeros((steps, model.nu))
    ee = []
    mujoco.mj_forward(model, data)
    tau = np.zeros(model.nu)
    for k in range(steps):
        if k % hold == 0:
            tau = law(k * dt, q0 + data.qpos[adr], data.qvel[dof])
        torques[k] = tau
        data.ctrl[:] = tau
        mujoco.mj_step(model, data)
        if (k + 1) % every == 0:
            mujoco.mj_kinematics(model, data)
            x = data.site_xpos[tip][:2].copy()
            if not np.all(np.isfinite(x)) or np.linalg.norm(x) > 10.0:
                return None, torques, f"diverged at t = {(k + 1) * dt:g} s"
            ee.append(x)
    return np.array(ee), torques, None


def rollout_cost(model, torques, duration, repeats=5):
    """Wall time per simulated ms of MuJoCo's C rollout replaying `torques`, us (best of
    `repeats`)."""
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    ctrl = np.ascontiguousarray(torques[None, :, :])
    out = np.zeros((1, len(torques), state0.size))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout.rollout(model, data, state0[None, :], ctrl, state=out)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / (duration * 1e3)


def mujoco_series(desc, law, case, solref):
    """Every MuJoCo integrator over the step sizes that fit the case's control period."""
    period, grid, duration = case["control_period_s"], case["grid_s"], case["duration_s"]
    x_ref = np.asarray(case["reference"]["x"])[1:]
    points = []
    for (name, integ), stiff in [(i, s) for s in (False, True) for i in INTEGRATORS]:
        for dt in [d for d in DTS if d <= period * (1 + 1e-9)]:
            # The stiffest loop closures MuJoCo advises: a time constant of two steps.
            ref = f"{2 * dt:g} 1" if stiff else solref
            model = mujoco.MjModel.from_xml_string(mjcf(desc, ref))
            model.opt.integrator = integ
            model.opt.timestep = dt
            ee, torques, fault = closed_loop(model, desc, law, period, grid, duration)
            err = None
            if ee is not None:
                err = float(np.max(np.linalg.norm(ee - x_ref[: len(ee)], axis=1)))
            points.append({"method": name + (" solref 2dt" if stiff else ""), "dt_s": dt,
                           "control_period_s": period,
                           "iterations": None, "max_dx_m": err,
                           "us_per_sim_ms": rollout_cost(model, torques, duration),
                           "fault": fault})
            print(".", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    return points


def pinocchio_run(desc, law, dt, case):
    """Pinocchio's constraint dynamics (the loops as rigid 3-D point constraints, a small
    proximal regularisation; `peers/pinocchio/swing.py`'s model) under `law` sampled every
    control period, integrated by RK4 in a Python loop: its end effector on the grid and its
    wall time per simulated ms (the whole loop: Pinocchio's C++ calls and the Python between
    them)."""
    model, tips, constraints = PINOCCHIO.build(desc)
    data = model.createData()
    cmodels, cdatas = pin.StdVec_RigidConstraintModel(), pin.StdVec_RigidConstraintData()
    for c in constraints:
        cmodels.append(c)
        cdatas.append(c.createData())
    pin.initConstraintDynamics(model, data, cmodels, cdatas)
    prox = pin.ProximalSettings(1e-12, 1e-10, 10)
    n = len(desc["robot"]["branches"])
    q0 = np.array(desc["q0"][:n])
    iq = [model.joints[model.getJointId(f"b{i}_theta")].idx_q for i in range(n)]
    iv = [model.joints[model.getJointId(f"b{i}_theta")].idx_v for i in range(n)]

    def accel(q, v, tau):
        return pin.constraintDynamics(model, data, q, v, tau, cmodels, cdatas, prox)

    hold = round(case["control_period_s"] / dt)
    every = round(case["grid_s"] / dt)
    steps = round(case["duration_s"] / dt)
    q, v, tau = np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv)
    ee = []
    start = time.perf_counter()
    for k in range(steps):
        if k % hold == 0:
            tau = np.zeros(model.nv)
            tau[iv] = law(k * dt, q0 + q[iq], v[iv])
        k1a = accel(q, v, tau)
        k2v, k2a = v + 0.5 * dt * k1a, accel(q + 0.5 * dt * v, v + 0.5 * dt * k1a, tau)
        k3v, k3a = v + 0.5 * dt * k2a, accel(q + 0.5 * dt * k2v, v + 0.5 * dt * k2a, tau)
        k4v, k4a = v + dt * k3a, accel(q + dt * k3v, v + dt * k3a, tau)
        q = q + dt / 6 * (v + 2 * k2v + 2 * k3v + k4v)
        v = v + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        if (k + 1) % every == 0:
            pin.forwardKinematics(model, data, q)
            j, p = tips[0]
            ee.append((data.oMi[j] * p).translation[:2].copy())
    wall = time.perf_counter() - start
    return np.array(ee), 1e6 * wall / (case["duration_s"] * 1e3)


def drake_run(desc, law, dt, case):
    """Drake's discrete plant of step `dt` (SAP; `peers/drake/swing.py`'s: the loops closed by
    ball constraints) under `law` sampled every control period: its end effector on the grid
    and its wall time per simulated ms (the Python loop over control periods included)."""
    plant, context, simulator, thetas, tips = DRAKE.build(desc, dt)
    actuation = plant.get_actuation_input_port()
    n = len(desc["robot"]["branches"])
    period, grid = case["control_period_s"], case["grid_s"]
    periods, every = round(case["duration_s"] / period), round(grid / period)
    body, point = tips[0]
    ee = []
    start = time.perf_counter()
    for k in range(periods):
        q_a = np.array([thetas[i].get_angle(context) for i in range(n)])
        qd_a = np.array([thetas[i].get_angular_rate(context) for i in range(n)])
        actuation.FixValue(context, law(k * period, q_a, qd_a))
        simulator.AdvanceTo((k + 1) * period)
        if (k + 1) % every == 0:
            x = plant.CalcPointsPositions(context, body.body_frame(), point, plant.world_frame())
            ee.append(x[:2, 0].copy())
    wall = time.perf_counter() - start
    return np.array(ee), 1e6 * wall / (case["duration_s"] * 1e3)


def loop_series(method, run, desc, law, case):
    """A peer driven from Python (`run(desc, law, dt, case)` -> end effector on the grid and
    cost) over the step sizes that fit the case's control period."""
    x_ref = np.asarray(case["reference"]["x"])[1:]
    points = []
    for dt in [d for d in DTS if d <= case["control_period_s"] * (1 + 1e-9)]:
        ee, cost = run(desc, law, dt, case)
        err = float(np.max(np.linalg.norm(ee - x_ref[: len(ee)], axis=1)))
        points.append({"method": method, "dt_s": dt,
                       "control_period_s": case["control_period_s"], "iterations": None,
                       "max_dx_m": err, "us_per_sim_ms": cost, "fault": None})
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
    dts = [d for d in DTS if d <= case["control_period_s"] * (1 + 1e-9)]
    lines = [f"{case['scene']}, {case['duration_s']} s, law held over "
             f"{1e3 * case['control_period_s']:g} ms: error (max |dX|, m) / cost (us per "
             f"simulated ms); the reference's own error {case['reference']['self_error_m']:.1e} m",
             "", "| series | " + " | ".join(f"dt {1e3 * d:g} ms" for d in dts) + " |",
             "|---|" + "---|" * len(dts)]
    for name, pts in series_of(case["series"]).items():
        by_dt = {round(p["dt_s"] * 1e6): p for p in pts}
        cells = []
        for d in dts:
            p = by_dt.get(round(d * 1e6))
            if p is None:
                cells.append("")
            elif p["max_dx_m"] is None:
                cells.append(f"fault / {p['us_per_sim_ms']:.0f}")
            else:
                cells.append(f"{p['max_dx_m']:.1e} / {p['us_per_sim_ms']:.0f}")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def front(points):
    """The points no other beats on both error and cost, cheapest first."""
    pts = sorted(points, key=lambda p: (p["us_per_sim_ms"], p["max_dx_m"]))
    out, best = [], float("inf")
    for p in pts:
        if p["max_dx_m"] < best:
            out.append(p)
            best = p["max_dx_m"]
    return out


def figure(case, path):
    """The log-log diagram of one case: a line per method over dt (the engine's: its front
    over dt x iterations, every setting a faint point)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(10.5, 5.5))
    styles = {"analytic": ("tab:blue", "o"), "engine_multibody": ("tab:green", "s"),
              "engine_impulse": ("tab:olive", "D"), "mujoco_euler": ("tab:red", "^"),
              "mujoco_rk4": ("tab:purple", "v"), "mujoco_implicitfast": ("tab:orange", "<"),
              "pinocchio_rk4": ("tab:brown", "P"), "drake_sap": ("tab:gray", "X")}
    done = [p for p in case["series"] if p["max_dx_m"] is not None and p["max_dx_m"] > 0]
    methods = dict.fromkeys(p["method"] for p in done)
    for method in methods:
        pts = [p for p in done if p["method"] == method]
        color, marker = styles[next(k for k in styles if method.startswith(k))]
        cost = lambda ps: [p["us_per_sim_ms"] for p in ps]  # noqa: E731
        err = lambda ps: [p["max_dx_m"] for p in ps]  # noqa: E731
        label = method.replace("_", " ")
        if method.startswith("engine"):
            ax.scatter(cost(pts), err(pts), color=color, marker=marker, alpha=0.25, s=18)
            pts, label = front(pts), label + " (front over dt x iterations)"
        else:
            pts = sorted(pts, key=lambda p: -p["dt_s"])
        ax.loglog(cost(pts), err(pts), marker=marker, color=color,
                  linestyle="--" if "2dt" in method else "-", label=label)
    ax.set_xlabel("cost: wall time per simulated ms (us)")
    ax.set_ylabel("error: max |dX| from the converged reference (m)")
    ax.set_title(f"{os.path.basename(case['scene'])}, law held over "
                 f"{1e3 * case['control_period_s']:g} ms ({case['machine']}, {case['date']})",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--out", default="out/work_precision")
    ap.add_argument("--solref", default="0.02 1",
                    help="MuJoCo solref of the loop closures (default: MuJoCo's own)")
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    machine = f"{platform.machine()}, {os.cpu_count()} cores"
    report = {"mujoco_version": mujoco.__version__, "solref": args.solref, "machine": machine,
              "pinocchio_version": pin.__version__ if PINOCCHIO else None,
              "drake": DRAKE is not None,
              "date": time.strftime("%Y-%m-%d"), "cases": []}
    tables = []
    for scene, period, with_mujoco in CASES:
        case = ours(scene, args.duration, period)
        if with_mujoco:
            desc = json.loads(cargo(["run", "--release", "--quiet", "--bin", "parallel-npd",
                                     "--", "describe", scene]))
            law = joint_pd(scene, desc)
            case["series"] += mujoco_series(desc, law, case, args.solref)
            if PINOCCHIO:
                case["series"] += loop_series("pinocchio_rk4", pinocchio_run, desc, law, case)
            if DRAKE:
                case["series"] += loop_series("drake_sap", drake_run, desc, law, case)
        case.update(machine=machine, date=report["date"])
        name = os.path.splitext(os.path.basename(scene))[0]
        figure(case, os.path.join(args.out, f"{name}.png"))
        tables.append(table(case))
        print(tables[-1] + "\n", flush=True)
        del case["reference"]["t"], case["reference"]["x"]
        report["cases"].append(case)
    with open(os.path.join(args.out, "work_precision.json"), "w") as f:
        json.dump(report, f, indent=1)
    with open(os.path.join(args.out, "work_precision.md"), "w") as f:
        f.write("\n\n".join(tables) + "\n")
    print(f"written: {args.out}/work_precision.json, work_precision.md and one PNG per case")


if __name__ == "__main__":
    main()
