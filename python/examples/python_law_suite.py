#!/usr/bin/env python3
"""A law written in Python in the task suite beside the built-in ones: PD + the estimated
gravity with an integral of the error (an adaptive law: the integral is its state), on the
shipped suite's robots and three of its tasks. Prints the rows as a Markdown table.

Usage (from the repository root): python3 python/examples/python_law_suite.py
"""

import tempfile
import textwrap
from pathlib import Path

import numpy as np

import parallel_npd as npd

ROOT = Path(__file__).resolve().parents[2]


class PidGravity:
    """`tau = (S-hat^T)^+ [Kp e + Ki z + G-hat] - Kd q_a'`, `z' = e`: eq. (14) with an integral."""

    def __init__(self, params, context):
        self.kp, self.ki, self.kd = params["kp"], params["ki"], params["kd"]
        self.robot, self.m = context["estimated"], context["actuators"]

    def initial_state(self):
        return np.zeros(2)

    def evaluate(self, obs, z):
        e = obs["x_d"] - obs["x"]
        _, _, g = self.robot.MCG(obs["x"])
        tau = self.robot.resolve(obs["x"], self.kp * e + self.ki * z + g)
        return tau - self.kd * obs["qdot"][: self.m], e


def main():
    npd.register_law("pid_gravity_py", PidGravity)
    robots = ", ".join(f'"{ROOT / "scenes" / r}"' for r in ("tuned.toml", "five_bar.toml", "four_branch.toml"))
    suite = textwrap.dedent(f"""
        description = "a Python law beside the built-in ones"
        robots = [{robots}]
        duration = 8.0
        window = 3.0
        [[laws]]
        name = "neural_pd"
        [[laws]]
        name = "pd_estimated_gravity"
        controller = {{ law = "pd_gravity", kp = 400.0, kd = 0.5, gravity_model = "estimated" }}
        [[laws]]
        name = "slotine_li"
        controller = {{ law = "slotine_li", omega = 28.0, zeta = 1.0, gamma = 5.0 }}
        [[laws]]
        name = "pid_gravity_py"
        controller = {{ law = "pid_gravity_py", params = {{ kp = 400.0, ki = 400.0, kd = 0.5 }} }}
        [[tasks]]
        name = "set_point"
        [[tasks]]
        name = "payload"
        disturbance = [{{ kind = "payload", start = 4.0, mass = 0.2 }}]
        [[tasks]]
        name = "wrong_kinematics"
        estimate = {{ relative_error = 0.05 }}
    """)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "suite.toml"
        path.write_text(suite)
        rows = npd.suite(path, model="analytic", allow_roots=[ROOT / "scenes"])
    laws = list(dict.fromkeys(r["law"] for r in rows))
    print("| robot | task | " + " | ".join(laws) + " |")
    print("|---|---|" + "---|" * len(laws))
    for robot in dict.fromkeys(r["robot"] for r in rows):
        for task in dict.fromkeys(r["task"] for r in rows):
            cells = []
            for law in laws:
                r = next(r for r in rows if (r["robot"], r["task"], r["law"]) == (robot, task, law))
                if r["fault"]:
                    cells.append(f"stopped: {r['fault']}")
                else:
                    settle = r["settle_time_1mm_s"]
                    settle = "never" if settle is None else f"{settle:.2f} s"
                    cells.append(f"{settle} / {1e3 * r['max_error_m']:.2f} mm")
            print(f"| {robot} | {task} | " + " | ".join(cells) + " |")
    print("\nAnalytic model; settle time (within 1 mm for good) / largest |X~| after 3 s.")


if __name__ == "__main__":
    main()
