#!/usr/bin/env python3
"""MuJoCo side by side with parallel_npd on the same robot, from the same state, under the same
control law.

What it does, in one run:
  1. asks `parallel-npd describe SCENE` for the robot (Table I for the shipped scenes), X(t0),
     the joint angles there and at the set point, and the time step;
  2. runs the scene with both of our models (`parallel-npd run --model both --record-every 1`),
     so every step's end-effector position is in a CSV;
  3. writes the robot as MJCF (hinges about z, gravity along -y, the loops closed by `connect`
     equality constraints at the end effector, contacts off) and drives it with the same
     joint-level PD (the scene's law must be `joint_pd`: it needs only joint angles and rates,
     which MuJoCo measures itself), sampled every step and held over it, as ours is, with
     MuJoCo's Euler, RK4 and implicitfast integrators;
  4. reports how far MuJoCo's end-effector trajectory is from our analytic model's and our
     engine's at equal time steps, and microseconds per step of MuJoCo (its C rollout, replaying
     the torques of its own closed-loop run), our engine and our analytic model
     (`examples/bench_report --json`), with the ratios.

The law is closed in MuJoCo, not replayed open loop: this robot under held torques is unstable
(it falls towards a singular configuration), so an open-loop replay measures that instability,
not the simulators.

Usage (from the repository root, after `pip install mujoco==4.0.1`):
    python3 peers/mujoco/compare.py [--scene scenes/swing.toml] [--duration 2] [--json]
"""

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import tomllib

try:
    import mujoco
    import numpy as np
    from mujoco import rollout
except ImportError:
    sys.exit("needs MuJoCo: pip install mujoco==4.0.1 (numpy comes with it)")

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def cargo(args, capture=True):
    """Runs a cargo command at the repository root (release build), returns stdout."""
    cmd = ["cargo"] + args
    out = subprocess.run(cmd, cwd=ROOT, check=True, text=True,
                         stdout=subprocess.PIPE if capture else None)
    return out.stdout


def mjcf(desc, solref):
    """The robot as MJCF. Body frames are placed at the initial configuration, so qpos = 0 is
    the assembled robot (the `connect` anchors are found there) and MuJoCo's joint angles are
    offsets from our q(t0)."""
    robot, q0 = desc["robot"], desc["q0"]
    n = len(robot["branches"])
    theta, phi = q0[:n], q0[n:]
    g = robot["gravity"]
    bodies, equalities, motors = [], [], []
    for i, br in enumerate(robot["branches"]):
        k = i + 1
        payload = ""
        if i == 0 and robot.get("payload") and robot["payload"]["mass"] > 0:
            payload = (f'<body name="payload" pos="{br["b"]} 0 0"><inertial pos="0 0 0" '
                       f'mass="{robot["payload"]["mass"]}" diaginertia="1e-12 1e-12 1e-12"/></body>')
        bodies.append(f"""
    <body name="b{k}_l1" pos="{br['base'][0]} {br['base'][1]} 0" euler="0 0 {theta[i]}">
      <joint name="b{k}_theta" type="hinge" axis="0 0 1"/>
      <inertial pos="{br['a_c']} 0 0" mass="{br['m1']}" diaginertia="{1e-3 * br['i1']} {br['i1']} {br['i1']}"/>
      <body name="b{k}_l2" pos="{br['a']} 0 0" euler="0 0 {phi[i]}">
        <joint name="b{k}_phi" type="hinge" axis="0 0 1"/>
        <inertial pos="{br['b_c']} 0 0" mass="{br['m2']}" diaginertia="{1e-3 * br['i2']} {br['i2']} {br['i2']}"/>
        <site name="b{k}_tip" pos="{br['b']} 0 0"/>
        {payload}
      </body>
    </body>""")
        motors.append(f'<motor joint="b{k}_theta" gear="1"/>')
        if i > 0:
            equalities.append(f'<connect body1="b{k}_l2" body2="b1_l2" anchor="{br["b"]} 0 0" '
                              f'solref="{solref}"/>')
    return f"""<mujoco model="parallel_npd">
  <compiler angle="radian"/>
  <option timestep="{desc['dt']}" gravity="{g[0]} {g[1]} 0">
    <flag contact="disable"/>
  </option>
  <worldbody>{''.join(bodies)}
  </worldbody>
  <equality>{''.join(equalities)}</equality>
  <actuator>{''.join(motors)}</actuator>
</mujoco>"""


def read_trace(path):
    """Our CSV, split by model: times, X, torques."""
    rows = {"engine": [], "analytic": []}
    with open(path) as f:
        for r in csv.DictReader(f):
            rows[r["model"]].append(r)
    out = {}
    for model, rs in rows.items():
        if not rs:
            continue
        taus = sorted(k for k in rs[0] if k.startswith("tau_"))
        out[model] = {
            "t": np.array([float(r["t"]) for r in rs]),
            "x": np.array([[float(r["x"]), float(r["y"])] for r in rs]),
            "tau": np.array([[float(r[k]) for k in taus] for r in rs]),
        }
    return out


def joint_pd(scene_path, desc):
    """The scene's joint PD as a function of MuJoCo's joint angles and rates (our
    `control::JointPd`: tau = Kq wrap(q_a,d - q_a) - Kd q_a')."""
    with open(os.path.join(ROOT, scene_path), "rb") as f:
        ctrl = tomllib.load(f)["controller"]
    if ctrl.get("law") != "joint_pd":
        sys.exit(f"{scene_path}: the MuJoCo side implements the joint_pd law only "
                 f"(got {ctrl.get('law')!r}); try scenes/swing.toml or scenes/baseline_joint_pd.toml")
    n = len(desc["robot"]["branches"])
    kq, kd = np.asarray(ctrl["kq"], float), np.asarray(ctrl["kd"], float)
    kq = np.diag(np.broadcast_to(kq, (n,))) if kq.ndim <= 1 else kq
    kd = np.diag(np.broadcast_to(kd, (n,))) if kd.ndim <= 1 else kd
    targets = [(t["t"], np.array(t["q_estimated"][:n])) for t in desc["targets"]]

    def law(t, q_a, qd_a):
        q_des = [q for (t0, q) in targets if t0 <= t + 1e-12][-1]
        e = (q_des - q_a + math.pi) % (2 * math.pi) - math.pi
        return kq @ e - kd @ qd_a
    return law


def mujoco_run(model, desc, law, nstep):
    """The closed loop in MuJoCo from qpos = qvel = 0 (our X(t0) at rest): every step, reads the
    active joints, evaluates the law, holds the torque over the step. Returns the end effector
    at every step, the torques applied and the largest loop-closure gap."""
    data = mujoco.MjData(model)
    n = len(desc["robot"]["branches"])
    q0 = np.array(desc["q0"][:n])
    adr = [model.joint(f"b{k}_theta").qposadr[0] for k in range(1, n + 1)]
    dof = [model.joint(f"b{k}_theta").dofadr[0] for k in range(1, n + 1)]
    tips = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"b{k}_tip") for k in range(1, n + 1)]
    mujoco.mj_forward(model, data)
    ee = np.zeros((nstep + 1, 2))
    torques = np.zeros((nstep, model.nu))
    ee[0] = data.site_xpos[tips[0]][:2]
    gap = 0.0
    for k in range(nstep):
        q_a = q0 + data.qpos[adr]
        torques[k] = law(k * model.opt.timestep, q_a, data.qvel[dof])
        data.ctrl[:] = torques[k]
        mujoco.mj_step(model, data)
        mujoco.mj_kinematics(model, data)
        ee[k + 1] = data.site_xpos[tips[0]][:2]
        gap = max(gap, max(np.linalg.norm(data.site_xpos[s] - data.site_xpos[tips[0]]) for s in tips))
    return ee, torques, gap


def time_rollout(model, torques, nstep, repeats=20):
    """Microseconds per step of MuJoCo's C rollout (best of `repeats`)."""
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state0 = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    ctrl = np.ascontiguousarray(torques[:nstep][None, :, :])
    out = np.zeros((1, nstep, state0.size))
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout.rollout(model, data, state0[None, :], ctrl, state=out)
        best = min(best, time.perf_counter() - t0)
    return 1e6 * best / nstep


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scene", default="scenes/swing.toml")
    ap.add_argument("--duration", type=float, default=2.0)
    ap.add_argument("--solref", default="0.02 1",
                    help="MuJoCo solref of the loop closures (default: MuJoCo's own)")
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    args = ap.parse_args()

    run = ["run", "--release", "--quiet", "--bin", "parallel-npd", "--"]
    desc = json.loads(cargo(run + ["describe", args.scene]))
    with tempfile.TemporaryDirectory() as tmp:
        trace_csv = os.path.join(tmp, "trace.csv")
        cargo(run + ["run", args.scene, "--model", "both", "--duration", str(args.duration),
                     "--record-every", "1", "--csv", trace_csv, "--json"])
        ours = read_trace(trace_csv)
    bench = json.loads(cargo(["run", "--release", "--quiet", "-p", "parallel_npd", "--features",
                              "bench", "--example", "bench_report", "--",
                              "--json", "--seconds", "1"]))

    an = ours["analytic"]
    law = joint_pd(args.scene, desc)
    nstep = len(an["t"]) - 1
    report = {"scene": args.scene, "duration_s": args.duration, "dt_s": desc["dt"],
              "steps": nstep, "mujoco_version": mujoco.__version__, "solref": args.solref,
              "integrators": {}}
    for name, integ in [("euler", mujoco.mjtIntegrator.mjINT_EULER),
                        ("rk4", mujoco.mjtIntegrator.mjINT_RK4),
                        ("implicitfast", mujoco.mjtIntegrator.mjINT_IMPLICITFAST)]:
        model = mujoco.MjModel.from_xml_string(mjcf(desc, args.solref))
        model.opt.integrator = integ
        ee, torques, gap = mujoco_run(model, desc, law, nstep)
        d_an = np.linalg.norm(ee - an["x"][: nstep + 1], axis=1)
        entry = {"max_dx_vs_analytic_m": float(d_an.max()),
                 "final_dx_vs_analytic_m": float(d_an[-1]),
                 "max_loop_gap_m": float(gap),
                 "us_per_step": time_rollout(model, torques, nstep)}
        if "engine" in ours:
            en = ours["engine"]
            d_en = np.linalg.norm(ee - en["x"][: nstep + 1], axis=1)
            entry["max_dx_vs_engine_m"] = float(d_en.max())
        report["integrators"][name] = entry
    if "engine" in ours:
        d = np.linalg.norm(ours["engine"]["x"] - an["x"], axis=1)
        report["engine_vs_analytic_max_dx_m"] = float(d.max())
    report["ours_us_per_step"] = {"analytic_rk4": bench["analytic_rk4_step_us"],
                                  "analytic_closed_loop": bench["analytic_closed_loop_step_us"],
                                  "engine_closed_loop": bench["engine_step_us"]}
    eu, rk = report["integrators"]["euler"], report["integrators"]["rk4"]
    report["ratios"] = {
        "mujoco_euler_over_our_analytic_rk4": eu["us_per_step"] / bench["analytic_rk4_step_us"],
        "mujoco_rk4_over_our_analytic_rk4": rk["us_per_step"] / bench["analytic_rk4_step_us"],
        "our_engine_over_mujoco_euler": bench["engine_step_us"] / eu["us_per_step"],
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return
    print(f"{args.scene}: {nstep} steps of {desc['dt'] * 1e3:g} ms, MuJoCo {mujoco.__version__}, "
          f"loop closures solref = {args.solref}")
    print(f"{'MuJoCo':<14} {'max|dX| vs analytic':>20} {'vs engine':>12} "
          f"{'loop gap':>10} {'us/step':>9}")
    for name, e in report["integrators"].items():
        print(f"{name:<14} {e['max_dx_vs_analytic_m'] * 1e3:>17.4f} mm "
              f"{e.get('max_dx_vs_engine_m', float('nan')) * 1e3:>9.4f} mm "
              f"{e['max_loop_gap_m'] * 1e6:>7.2f} um {e['us_per_step']:>9.2f}")
    if "engine_vs_analytic_max_dx_m" in report:
        print(f"our engine vs our analytic model: max|dX| = "
              f"{report['engine_vs_analytic_max_dx_m'] * 1e3:.4f} mm")
    o = report["ours_us_per_step"]
    print(f"ours, us/step: analytic RK4 (robot) {o['analytic_rk4']:.2f}, analytic closed loop "
          f"{o['analytic_closed_loop']:.2f}, engine closed loop {o['engine_closed_loop']:.2f}")
    for k, v in report["ratios"].items():
        print(f"{k}: {v:.2f}")


if __name__ == "__main__":
    main()
