"""Platform robots from Python: the shipped 3-RRR and 4-RRR scenes run on both models with pose
arrays of the task dimension 3, the kinematics and dynamics come back as arrays of that
dimension, bad input raises SceneError naming the field, the task suite gives their rows with
the orientation's errors, and platform sweeps run from Python."""

import textwrap
from pathlib import Path

import numpy as np
import pytest

import parallel_npd as npd


@pytest.mark.parametrize("name,k", [("three_rrr", 3), ("four_rrr", 4)])
def test_a_shipped_platform_scene_runs_with_arrays_of_the_task_dimension(name, k):
    scene = npd.PlatformScene.open(name)
    assert scene.actuators == k
    result = scene.run(model="both", duration=1.0)
    assert result["stop"] is None
    for model in ("engine", "analytic"):
        trace = result["traces"][model]
        n = trace["t"].shape[0]
        assert n == 1001
        assert trace["x"].shape == (n, 3)
        assert trace["xdot"].shape == (n, 3)
        assert trace["x_d"].shape == (n, 3)
        assert trace["tau"].shape == (n, k)
        assert trace["q"].shape == (n, 2 * k)
    engine, analytic = result["traces"]["engine"], result["traces"]["analytic"]
    # The two models agree to about 0.1 mm and 1 mrad (docs/platform.md).
    assert np.max(np.abs(engine["x"][:, :2] - analytic["x"][:, :2])) < 3e-4
    assert np.max(np.abs(engine["x"][:, 2] - analytic["x"][:, 2])) < 3e-3
    summary = result["summary"]["models"]
    assert [m["model"] for m in summary] == ["engine", "analytic"]


def test_the_scene_settles_within_its_tolerances():
    result = npd.PlatformScene.open("four_rrr").run(model="analytic")
    s = result["summary"]["models"][0]
    assert 5.5 < s["settled_at_s"] < 6.7
    assert s["final_position_error_m"] < 1e-5 and s["final_angle_error_rad"] < 5e-5


def test_kinematics_and_dynamics_are_arrays_of_the_task_dimension():
    scene = npd.PlatformScene.open("four_rrr")
    kin = scene.kinematics(np.array([0.0, 0.0, 0.0]))
    assert kin["W"].shape == (8, 3) and kin["S"].shape == (4, 3)
    assert np.allclose(kin["W"][:4], kin["S"])
    assert 0.9 < kin["conditioning"] < 0.93
    dyn = scene.dynamics(np.array([0.005, 0.0, 0.05]), np.array([0.1, 0.0, 1.0]))
    m, c = dyn["M"], dyn["C"]
    assert m.shape == (3, 3) and c.shape == (3, 3) and dyn["G"].shape == (3,)
    assert np.allclose(m, m.T) and np.all(np.linalg.eigvalsh(m) > 0)
    with pytest.raises(npd.SceneError) as e:
        scene.kinematics(np.array([0.0, 0.0]))
    assert e.value.field == "x"


def test_bad_scenes_raise_naming_the_field():
    d = npd.PlatformScene.open("three_rrr").to_dict()
    d["robot"]["platform"]["mass"] = -1.0
    with pytest.raises(npd.SceneError) as e:
        npd.PlatformScene.from_dict(d)
    assert "platform.mass" in str(e.value)
    with pytest.raises(npd.SceneError):
        npd.PlatformScene.open("paper")
    assert "three_rrr" in npd.shipped()["platform_scenes"]


def test_the_suite_gives_platform_rows_with_the_orientation_errors(tmp_path):
    repo = Path(__file__).resolve().parents[2]
    (tmp_path / "suite.toml").write_text(textwrap.dedent(f"""
        description = "a point robot and a platform robot"
        robots = ["{repo / 'scenes' / 'tuned.toml'}", "{repo / 'scenes' / 'platform' / 'four_rrr_step.toml'}"]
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
        tmp_path / "suite.toml", model="engine", threads=2, allow_roots=[repo / "scenes"]
    )
    by = {(r["robot"], r["task"], r["law"]): r for r in rows}
    assert len(rows) == 6
    assert by[("tuned", "set_point", "neural_pd")]["rms_angle_error_rad"] is None
    turning = by[("four_rrr_step", "circle_turning", "computed_torque")]
    assert turning["fault"] is None
    # Computed torque with the exact model: micrometres and tens of microradians.
    assert 1e-6 < turning["rms_error_m"] < 1e-5
    assert 1e-5 < turning["rms_angle_error_rad"] < 2e-4


def test_a_platform_sweep_runs_from_python_and_keeps_its_rows(tmp_path):
    repo = Path(__file__).resolve().parents[2]
    sweep = repo / "sweeps" / "platform_three_rrr_poses.toml"
    out = tmp_path / "poses"
    summary = npd.sweep(sweep, out, samples=4, duration=1.0, threads=2)
    assert summary["samples"] == 4 and summary["done"] == 4
    assert summary["faults"] == 0
    rows = (out / "rows.csv").read_text().splitlines()
    assert rows[0].startswith("sample,initial.offset,initial.psi,target.offset")
    assert len(rows) == 5
    with pytest.raises(npd.SceneError, match="out: .* already holds a sweep"):
        npd.sweep(sweep, out, samples=4, duration=1.0)
    again = npd.sweep(sweep, out, samples=4, duration=1.0, resume=True)
    assert again["done"] == 4
    with pytest.raises(npd.SceneError, match="shard: not taken by a platform sweep"):
        npd.sweep(sweep, tmp_path / "sharded", shard=(1, 2))
