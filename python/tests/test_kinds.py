"""Every kind of robot through the one ``Scene``: point and platform scenes run on both models
with arrays of their task dimension (2, or a platform's 3), their robots give kinematics and
dynamics of that dimension, bad input raises SceneError naming the field, the stepping
simulation, the rollout, a Python law, the task suite and sweeps (shards and merge included)
take both kinds from the same calls."""

import textwrap
from pathlib import Path

import numpy as np
import pytest

import parallel_npd as npd

REPO = Path(__file__).resolve().parents[2]

# (shipped scene, task dimension, actuators)
KINDS = [("tuned", 2, 3), ("three_rrr", 3, 3), ("four_rrr", 3, 4)]


@pytest.mark.parametrize("name,dim,m", KINDS)
def test_a_shipped_scene_runs_with_arrays_of_its_task_dimension(name, dim, m):
    scene = npd.Scene.open(name)
    assert scene.kind == ("point" if dim == 2 else "platform")
    assert scene.x0.shape == (dim,) and scene.robot.dim == dim and scene.robot.n == m
    result = scene.run(model="both", duration=1.0, every_sample=True)
    assert result["stop"] is None
    for model in ("engine", "analytic"):
        trace = result["traces"][model]
        n = trace["t"].shape[0]
        assert n == 101  # every 10 ms of 1 s, both ends
        for key in ("x", "xdot", "x_d"):
            assert trace[key].shape == (n, dim)
        assert trace["tau"].shape == (n, m) and trace["q"].shape == (n, 2 * m)
    engine, analytic = result["traces"]["engine"], result["traces"]["analytic"]
    # The two models agree to a fraction of a millimetre (and of a milliradian).
    assert np.max(np.abs(engine["x"][:, :2] - analytic["x"][:, :2])) < 5e-4
    if dim == 3:
        assert np.max(np.abs(engine["x"][:, 2] - analytic["x"][:, 2])) < 5e-3
    assert [r["model"] for r in result["summary"]["runs"]] == ["engine", "analytic"]


def test_a_platform_scene_settles_within_its_tolerances():
    result = npd.Scene.open("four_rrr").run(model="analytic")
    s = result["summary"]["runs"][0]
    # Measured: settled 6.08 s (1.08 s after the last jump), to 1e-7 m and 1e-6 rad.
    assert 5.5 < s["settle_time_1mm_s"] < 6.7
    assert s["final_error_m"] < 1e-5 and s["final_angle_error_rad"] < 5e-5


@pytest.mark.parametrize("name,dim,m", KINDS)
def test_kinematics_and_dynamics_are_arrays_of_the_task_dimension(name, dim, m):
    robot = npd.Scene.open(name).robot
    x = npd.Scene.open(name).x0
    s, w = robot.S(x), robot.W(x)
    assert s.shape == (m, dim) and w.shape == (2 * m, dim)
    np.testing.assert_allclose(w[:m], s, rtol=0, atol=1e-12)
    mm, c, g = robot.MCG(x, np.full(dim, 0.05))
    assert mm.shape == (dim, dim) and c.shape == (dim, dim) and g.shape == (dim,)
    assert np.allclose(mm, mm.T) and np.all(np.linalg.eigvalsh(mm) > 0)
    q = robot.ik(x)
    np.testing.assert_allclose(robot.fk(q[:m], guess=x), x, atol=1e-9)
    assert robot.singularity(x)["cond_s"] >= 1.0
    # The torques that hold the robot still: gravity through S^T tau = G.
    tau = robot.resolve(x, g)
    np.testing.assert_allclose(s.T @ tau, g, atol=1e-9)
    with pytest.raises(npd.SceneError) as e:
        robot.S(np.zeros(dim + 1))
    assert e.value.field == "x"


def test_bad_scenes_raise_naming_the_field():
    d = npd.Scene.open("three_rrr").to_dict()
    d["robot"]["platform"]["mass"] = -1.0
    with pytest.raises(npd.SceneError) as e:
        npd.Scene.from_dict(d)
    assert "platform.mass" in str(e.value)
    d = npd.Scene.open("tuned").to_dict()
    d["initial"]["x"] = [0.147, 0.218, 0.0]
    with pytest.raises(npd.SceneError) as e:
        npd.Scene.from_dict(d)
    assert "initial.x" in str(e.value)
    assert {"paper", "three_rrr", "four_rrr"} <= set(npd.shipped()["scenes"])
    assert npd.Robot.preset("four_rrr").kind == "platform"


@pytest.mark.parametrize("name,dim,m", KINDS)
def test_the_stepping_simulation_takes_either_kind(name, dim, m):
    scene = npd.Scene.open(name)
    sim = npd.Sim(scene, law="external")
    assert sim.dim == dim
    assert sim.state().shape == (2 * dim + 4 * m,)
    x0 = scene.x0
    target = x0 + np.r_[0.002, 0.0, np.zeros(dim - 2)]
    sim.reset(x=x0.tolist(), target=target.tolist())
    np.testing.assert_allclose(sim.observation()["x_d"], target)
    assert sim.step(np.zeros(m), steps=5)
    with pytest.raises(npd.SceneError):
        sim.reset(x=x0.tolist()[:dim - 1])
    # Under the scene's law, the same run as the scene's.
    run = scene.run(model="analytic", duration=0.2, every_sample=True)["traces"]["analytic"]
    law = npd.Sim(scene)
    assert law.step(steps=200)
    np.testing.assert_array_equal(law.observation()["x"], run["x"][-1])


@pytest.mark.parametrize("name,dim,m", KINDS)
def test_a_rollout_of_either_kind_has_arrays_of_its_dimension(name, dim, m):
    out = npd.rollout(name, n=3, steps=20, seed=4, threads=2)
    assert out["x"].shape == (3, 20, dim) and out["tau"].shape == (3, 20, m)
    assert all(f is None for f in out["fault"])


def test_a_law_written_in_python_runs_on_every_kind():
    class Hold:
        """A joint spring about the start's actuated angles."""

        def __init__(self, ctx):
            self.theta0 = None
            self.m = ctx["actuators"]

        def torque(self, obs):
            theta = obs["q"][: self.m]
            if self.theta0 is None:
                self.theta0 = theta.copy()
            return -40.0 * (theta - self.theta0) - 0.5 * obs["qdot"][: self.m]

    kinds = []

    def factory(params, ctx):
        kinds.append((ctx["kind"], len(ctx["x_d"])))
        return Hold(ctx)

    npd.register_law("python_hold_any_kind", factory)
    for name in ("tuned", "four_rrr"):
        d = npd.Scene.open(name).to_dict()
        d["controller"] = {"law": "python_hold_any_kind"}
        result = npd.Scene.from_dict(d).run(model="analytic", duration=0.3)
        assert result["stop"] is None
    # Built for the scene's check and again for its run, on each kind.
    assert sorted(set(kinds)) == [("platform", 3), ("point", 2)]


def test_the_suite_gives_platform_rows_with_the_orientation_errors(tmp_path):
    (tmp_path / "suite.toml").write_text(textwrap.dedent(f"""
        description = "a point robot and a platform robot"
        robots = ["{REPO / 'scenes' / 'tuned.toml'}", "{REPO / 'scenes' / 'platform' / 'four_rrr_step.toml'}"]
        duration = 2.0
        window = 1.0
        [[laws]]
        name = "neural_pd"
        [[laws]]
        name = "computed_torque"
        controller = {{ law = "computed_torque", omega = 28.0, zeta = 1.0 }}
        platform = {{ law = "computed_torque", omega = 28.0, zeta = 1.0 }}
        [[tasks]]
        name = "set_point"
        [[tasks]]
        name = "circle_turning"
        path = {{ kind = "circle", radius = 0.01, period = 2.0 }}
        heading = {{ amplitude = 0.1 }}
        robots = ["four_rrr_step"]
    """))
    rows = npd.suite(
        tmp_path / "suite.toml", model="engine", threads=2, allow_roots=[REPO / "scenes"]
    )
    by = {(r["robot"], r["task"], r["law"]): r for r in rows}
    assert len(rows) == 6
    assert by[("tuned", "set_point", "neural_pd")]["rms_angle_error_rad"] is None
    turning = by[("four_rrr_step", "circle_turning", "computed_torque")]
    assert turning["fault"] is None
    # Computed torque with the exact model: micrometres and tens of microradians.
    assert 1e-6 < turning["rms_error_m"] < 1e-5
    assert 1e-5 < turning["rms_angle_error_rad"] < 2e-4


def test_a_platform_sweep_runs_resumes_and_merges_its_shards_from_python(tmp_path):
    sweep = REPO / "sweeps" / "platform_three_rrr_poses.toml"
    out = tmp_path / "poses"
    summary = npd.sweep(sweep, out, samples=4, duration=1.0, threads=2)
    assert summary["samples"] == 4 and summary["laws"][0]["runs"] == 4
    assert summary["laws"][0]["faults"] == {}
    rows = (out / "samples.csv").read_text().splitlines()
    assert rows[0].startswith("id,law,sweep,rejected_draws,initial.offset,initial.psi")
    assert len(rows) == 5
    with pytest.raises(npd.SceneError, match="holds a sweep already"):
        npd.sweep(sweep, out, samples=4, duration=1.0)
    again = npd.sweep(sweep, out, samples=4, duration=1.0, resume=True)
    assert again == summary
    shards = [tmp_path / f"shard{k}" for k in (1, 2)]
    for k, shard in enumerate(shards, start=1):
        npd.sweep(sweep, shard, samples=4, duration=1.0, shard=(k, 2))
    merged = npd.merge(tmp_path / "merged", shards)
    assert merged == summary
    samples = npd.read_samples(tmp_path / "merged")
    assert samples["xd_psi"].shape == (4,)
