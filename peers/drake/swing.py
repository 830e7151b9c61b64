#!/usr/bin/env python3
"""Drake 1.58 on the swing case: a discrete MultibodyPlant (SAP, the scene's dt) with each
branch a chain of revolute joints about z from the world, the loops closed by two
`AddBallConstraint`s between branch 1's tip and the others', the joint PD computed from the
plant's state and held over each step.

Usage: python peers/drake/swing.py DESCRIBE.json DURATION  -> JSON on stdout:
  {"t": [...], "x": [[x, y], ...], "gap": [...], "us_per_step": ...}
(`pip install drake==1.58.0`, Python >= 3.12; `peers/compare_all.py` runs it.)
"""

import json
import sys
import time

import numpy as np
from pydrake.math import RigidTransform
from pydrake.multibody.plant import DiscreteContactApproximation, MultibodyPlant
from pydrake.multibody.tree import (FixedOffsetFrame, RevoluteJoint, RotationalInertia,
                                    SpatialInertia)
from pydrake.systems.analysis import Simulator


def link(plant, name, mass, com, izz):
    inertia = SpatialInertia.MakeFromCentralInertia(
        mass, np.array([com, 0.0, 0.0]), RotationalInertia(1e-3 * izz, izz, izz))
    return plant.AddRigidBody(name, inertia)


def build(desc, dt):
    """The robot as a discrete plant of step `dt` (SAP), assembled at q0: the plant, its
    context, a simulator on it, the actuated and elbow joints and every branch's tip (a body
    and the point on it)."""
    robot, q0 = desc["robot"], desc["q0"]
    n = len(robot["branches"])
    plant = MultibodyPlant(time_step=dt)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kSap)
    plant.mutable_gravity_field().set_gravity_vector([*robot["gravity"], 0.0])
    thetas, phis, tips = [], [], []
    z = np.array([0.0, 0.0, 1.0])
    for i, br in enumerate(robot["branches"]):
        l1 = link(plant, f"b{i}_l1", br["m1"], br["a_c"], br["i1"])
        m2 = br["m2"] + (robot["payload"]["mass"] if i == 0 and robot.get("payload") else 0.0)
        c2 = (br["m2"] * br["b_c"] + (m2 - br["m2"]) * br["b"]) / m2
        l2 = link(plant, f"b{i}_l2", m2, c2, br["i2"])
        base = plant.AddFrame(
            FixedOffsetFrame(f"A{i}", plant.world_frame(), RigidTransform(np.array([*br["base"], 0.0]))))
        thetas.append(plant.AddJoint(RevoluteJoint(f"b{i}_theta", base, l1.body_frame(), z, 0.0)))
        elbow = plant.AddFrame(
            FixedOffsetFrame(f"E{i}", l1.body_frame(), RigidTransform(np.array([br["a"], 0.0, 0.0]))))
        phis.append(plant.AddJoint(RevoluteJoint(f"b{i}_phi", elbow, l2.body_frame(), z, 0.0)))
        plant.AddJointActuator(f"tau{i}", thetas[-1])
        tips.append((l2, np.array([br["b"], 0.0, 0.0])))
    for body, p in tips[1:]:
        plant.AddBallConstraint(tips[0][0], tips[0][1], body, p)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    for i in range(n):
        thetas[i].set_angle(context, q0[i])
        phis[i].set_angle(context, q0[n + i])
    simulator = Simulator(plant, context)
    simulator.Initialize()
    return plant, context, simulator, thetas, tips


def main():
    desc = json.load(open(sys.argv[1]))
    duration = float(sys.argv[2])
    q0 = desc["q0"]
    n = len(desc["robot"]["branches"])
    dt = desc["dt"]
    plant, context, simulator, thetas, tips = build(desc, dt)
    kq, kd = desc["law"]["kq"], desc["law"]["kd"]
    actuation = plant.get_actuation_input_port()

    def tip(k):
        body, p = tips[k]
        return plant.CalcPointsPositions(context, body.body_frame(), p, plant.world_frame())[:2, 0]

    steps = int(round(duration / dt))
    ts, xs, gaps = [], [], []
    start = time.perf_counter()
    for k in range(steps + 1):
        x = tip(0)
        ts.append(k * dt)
        xs.append(x.tolist())
        gaps.append(max(float(np.linalg.norm(tip(i) - x)) for i in range(1, n)))
        if k == steps:
            break
        tau = [kq * (q0[i] - thetas[i].get_angle(context)) - kd * thetas[i].get_angular_rate(context)
               for i in range(n)]
        actuation.FixValue(context, np.array(tau))
        simulator.AdvanceTo((k + 1) * dt)
    wall = time.perf_counter() - start
    json.dump({"t": ts, "x": xs, "gap": gaps, "us_per_step": 1e6 * wall / steps}, sys.stdout)


if __name__ == "__main__":
    main()
