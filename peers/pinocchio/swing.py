#!/usr/bin/env python3
"""Pinocchio 4.1 on the swing case: the three branches as kinematic trees from the ground, the
loops closed by two CONTACT_3D rigid constraints between branch 1's tip and the others',
`constraintDynamics` with a small proximal regularisation (the planar model leaves the z rows
of a 3-D point constraint empty), RK4 at the scene's dt with the joint PD held over each step.

Usage: python peers/pinocchio/swing.py DESCRIBE.json DURATION  -> JSON on stdout:
  {"t": [...], "x": [[x, y], ...], "gap": [...], "us_per_step": ...}
(`pip install pin==4.1.0`; `peers/compare_all.py` runs it.)
"""

import json
import sys
import time

import numpy as np
import pinocchio as pin


def build(desc):
    """The robot at q = 0 with every joint angle measured from the assembled pose q0."""
    robot, q0 = desc["robot"], desc["q0"]
    n = len(robot["branches"])
    model = pin.Model()
    model.gravity = pin.Motion(np.array([*robot["gravity"], 0.0]), np.zeros(3))
    tips = []
    for i, br in enumerate(robot["branches"]):
        base = pin.SE3(pin.utils.rotate("z", q0[i]), np.array([*br["base"], 0.0]))
        j1 = model.addJoint(0, pin.JointModelRZ(), base, f"b{i}_theta")
        inertia = lambda m, c, izz: pin.Inertia(m, np.array([c, 0.0, 0.0]), np.diag([1e-3 * izz, izz, izz]))
        model.appendBodyToJoint(j1, inertia(br["m1"], br["a_c"], br["i1"]), pin.SE3.Identity())
        elbow = pin.SE3(pin.utils.rotate("z", q0[n + i]), np.array([br["a"], 0.0, 0.0]))
        j2 = model.addJoint(j1, pin.JointModelRZ(), elbow, f"b{i}_phi")
        m2 = br["m2"]
        body = inertia(m2, br["b_c"], br["i2"])
        if i == 0 and robot.get("payload"):
            body = body + pin.Inertia(robot["payload"]["mass"], np.array([br["b"], 0, 0]), np.zeros((3, 3)))
        model.appendBodyToJoint(j2, body, pin.SE3.Identity())
        tips.append((j2, pin.SE3(np.eye(3), np.array([br["b"], 0.0, 0.0]))))
    constraints = [
        pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, model, tips[0][0], tips[0][1], j, p, pin.ReferenceFrame.LOCAL)
        for j, p in tips[1:]
    ]
    return model, tips, constraints


def main():
    desc = json.load(open(sys.argv[1]))
    duration = float(sys.argv[2])
    model, tips, constraints = build(desc)
    data = model.createData()
    models = pin.StdVec_RigidConstraintModel()
    for c in constraints:
        models.append(c)
    cdatas = pin.StdVec_RigidConstraintData()
    for c in constraints:
        cdatas.append(c.createData())
    constraints = models
    pin.initConstraintDynamics(model, data, constraints, cdatas)
    prox = pin.ProximalSettings(1e-12, 1e-10, 10)
    n = len(desc["robot"]["branches"])
    kq, kd = desc["law"]["kq"], desc["law"]["kd"]
    dt = desc["dt"]
    q = np.zeros(model.nq)
    v = np.zeros(model.nv)
    theta_index = [model.joints[model.getJointId(f"b{i}_theta")].idx_q for i in range(n)]

    def accel(q, v, tau):
        return pin.constraintDynamics(model, data, q, v, tau, constraints, cdatas, prox)

    def tip(q, k):
        pin.forwardKinematics(model, data, q)
        j, p = tips[k]
        return (data.oMi[j] * p).translation[:2]

    steps = int(round(duration / dt))
    ts, xs, gaps = [], [], []
    start = time.perf_counter()
    for k in range(steps + 1):
        x = tip(q, 0)
        ts.append(k * dt)
        xs.append(x.tolist())
        gaps.append(max(float(np.linalg.norm(tip(q, i) - x)) for i in range(1, n)))
        if k == steps:
            break
        # The joint PD towards q_a(t0) (= 0 here), held over the step.
        tau = np.zeros(model.nv)
        for i, iq in enumerate(theta_index):
            tau[iq] = -kq * q[iq] - kd * v[iq]
        k1v, k1a = v, accel(q, v, tau)
        q2, v2 = q + 0.5 * dt * k1v, v + 0.5 * dt * k1a
        k2v, k2a = v2, accel(q2, v2, tau)
        q3, v3 = q + 0.5 * dt * k2v, v + 0.5 * dt * k2a
        k3v, k3a = v3, accel(q3, v3, tau)
        q4, v4 = q + dt * k3v, v + dt * k3a
        k4v, k4a = v4, accel(q4, v4, tau)
        q = q + dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        v = v + dt / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
    wall = time.perf_counter() - start
    json.dump({"t": ts, "x": xs, "gap": gaps, "us_per_step": 1e6 * wall / steps}, sys.stdout)


if __name__ == "__main__":
    main()
