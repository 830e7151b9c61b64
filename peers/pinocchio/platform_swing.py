#!/usr/bin/env python3
"""Pinocchio 4.1 against the crate's analytic model on a platform robot's swing.

Ours: `examples/platform_swing.rs` (the task-space model of `parallel_npd::model::platform`,
RK4 at dt = 1 ms, the actuated joints' spring sampled every step and held over it).
Pinocchio: the same robot as a kinematic tree from the ground (every branch an RZ-RZ chain,
the platform on a PX-PY-RZ chain), each branch's tip held on its attachment point by a
CONTACT_3D rigid constraint, `constraintDynamics` with a small proximal regularisation (the
planar model leaves the z rows of a 3-D point constraint empty), RK4 at the same dt with the
same held spring. The two share nothing but the description.

Usage, from the repository root (`pip install pin==4.1.0`):
    python peers/pinocchio/platform_swing.py [three_rrr|four_rrr] [DURATION] [--json]
It runs `cargo run --release --example platform_swing` (or the binary in `PLATFORM_SWING`)
and prints the largest differences of the platform's path.
"""

import json
import os
import subprocess
import sys
import time

import numpy as np
import pinocchio as pin

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def ours(robot, duration):
    binary = os.environ.get("PLATFORM_SWING")
    cmd = [binary] if binary else ["cargo", "run", "--release", "--quiet", "--example",
                                   "platform_swing", "--"]
    out = subprocess.run(cmd + [robot, str(duration), "--json"], cwd=ROOT, check=True,
                         text=True, stdout=subprocess.PIPE).stdout
    return json.loads(out)


def link_inertia(m, c, izz):
    return pin.Inertia(m, np.array([c, 0.0, 0.0]), np.diag([1e-3 * izz, izz, izz]))


def build(desc):
    """The tree at q = 0 for the branches (angles measured from q0) and q = x0 for the platform."""
    robot, q0 = desc["robot"], desc["q0"]
    k = len(robot["branches"])
    model = pin.Model()
    model.gravity = pin.Motion(np.array([*robot["gravity"], 0.0]), np.zeros(3))
    tips, thetas = [], []
    for i, br in enumerate(robot["branches"]):
        base = pin.SE3(pin.utils.rotate("z", q0[i]), np.array([*br["base"], 0.0]))
        j1 = model.addJoint(0, pin.JointModelRZ(), base, f"b{i}_theta")
        model.appendBodyToJoint(j1, link_inertia(br["m1"], br["a_c"], br["i1"]), pin.SE3.Identity())
        elbow = pin.SE3(pin.utils.rotate("z", q0[k + i]), np.array([br["a"], 0.0, 0.0]))
        j2 = model.addJoint(j1, pin.JointModelRZ(), elbow, f"b{i}_phi")
        model.appendBodyToJoint(j2, link_inertia(br["m2"], br["b_c"], br["i2"]), pin.SE3.Identity())
        tips.append((j2, pin.SE3(np.eye(3), np.array([br["b"], 0.0, 0.0]))))
        thetas.append(j1)
    px = model.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), "platform_x")
    py = model.addJoint(px, pin.JointModelPY(), pin.SE3.Identity(), "platform_y")
    rz = model.addJoint(py, pin.JointModelRZ(), pin.SE3.Identity(), "platform_psi")
    p = robot["platform"]
    izz = p["inertia"]
    body = pin.Inertia(p["mass"], np.array([*p["com"], 0.0]), np.diag([izz, izz, izz]))
    model.appendBodyToJoint(rz, body, pin.SE3.Identity())
    constraints = pin.StdVec_RigidConstraintModel()
    for (j, tip), br in zip(tips, robot["branches"]):
        attach = pin.SE3(np.eye(3), np.array([*br["attach"], 0.0]))
        constraints.append(pin.RigidConstraintModel(
            pin.ContactType.CONTACT_3D, model, j, tip, rz, attach, pin.ReferenceFrame.LOCAL))
    return model, constraints, thetas, (px, py, rz), tips


def swing(desc, duration):
    model, constraints, thetas, platform, tips = build(desc)
    data = model.createData()
    cdatas = pin.StdVec_RigidConstraintData()
    for c in constraints:
        cdatas.append(c.createData())
    pin.initConstraintDynamics(model, data, constraints, cdatas)
    prox = pin.ProximalSettings(1e-12, 1e-10, 10)
    kq, kd, dt = desc["law"]["kq"], desc["law"]["kd"], desc["dt"]
    iq = [model.joints[j].idx_q for j in thetas]
    iv = [model.joints[j].idx_v for j in thetas]
    ip = [model.joints[j].idx_q for j in platform]
    q = np.zeros(model.nq)
    q[ip] = desc["x0"]
    v = np.zeros(model.nv)

    def accel(q, v, tau):
        return pin.constraintDynamics(model, data, q, v, tau, constraints, cdatas, prox)

    def gap(q):
        pin.forwardKinematics(model, data, q)
        worst = 0.0
        for c, (j, tip) in zip(constraints, tips):
            a = (data.oMi[j] * tip).translation
            b = (data.oMi[c.joint2_id] * c.joint2_placement).translation
            worst = max(worst, float(np.linalg.norm(a - b)))
        return worst

    steps = int(round(duration / dt))
    path, gaps = [q[ip].tolist()], [gap(q)]
    start = time.perf_counter()
    for _ in range(steps):
        tau = np.zeros(model.nv)
        tau[iv] = -kq * q[iq] - kd * v[iv]
        k1v, k1a = v, accel(q, v, tau)
        k2v, k2a = v + 0.5 * dt * k1a, accel(q + 0.5 * dt * k1v, v + 0.5 * dt * k1a, tau)
        k3v, k3a = v + 0.5 * dt * k2a, accel(q + 0.5 * dt * k2v, v + 0.5 * dt * k2a, tau)
        k4v, k4a = v + dt * k3a, accel(q + dt * k3v, v + dt * k3a, tau)
        q = q + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        v = v + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        path.append(q[ip].tolist())
        gaps.append(gap(q))
    wall = time.perf_counter() - start
    return np.array(path), max(gaps), 1e6 * wall / steps


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    robot = args[0] if args else "three_rrr"
    duration = float(args[1]) if len(args) > 1 else 1.0
    desc = ours(robot, duration)
    theirs, gap, us = swing(desc, duration)
    mine = np.array(desc["x"])
    position = float(np.max(np.linalg.norm(mine[:, :2] - theirs[:, :2], axis=1)))
    angle = float(np.max(np.abs(mine[:, 2] - theirs[:, 2])))
    travel = float(np.max(np.linalg.norm(mine[:, :2] - mine[0, :2], axis=1)))
    result = {
        "robot": robot, "duration_s": duration, "dt_s": desc["dt"],
        "max_position_difference_m": position, "max_angle_difference_rad": angle,
        "platform_travel_m": travel, "pinocchio_loop_gap_m": gap,
        "us_per_step": {"ours": desc["us_per_step"], "pinocchio_python_loop": us},
    }
    if "--json" in sys.argv:
        json.dump(result, sys.stdout)
        print()
    else:
        print(f"{robot}, {duration} s at dt = {desc['dt']} s: the platform travels {travel:.2e} m;")
        print(f"  ours - Pinocchio: position {position:.2e} m, angle {angle:.2e} rad "
              f"(Pinocchio's loop gap {gap:.1e} m)")
        print(f"  per step: ours {desc['us_per_step']:.1f} us, Pinocchio (Python loop) {us:.0f} us")


if __name__ == "__main__":
    main()
