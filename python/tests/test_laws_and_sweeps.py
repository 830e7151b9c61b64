"""Laws written in Python run in scenes, the suite and sweeps beside the built-in ones; sweeps,
shards and merges from Python give the tool's files; a sweep's shards on a local Dask cluster
merge into the same samples as one run."""

import textwrap

import numpy as np
import pytest

import parallel_npd as npd
from conftest import REPO


class PdGravityPy:
    """Eq. (14) written in Python: (S^T)^+ [Kp X~ + G] - Kd q_a', on the estimated model."""

    def __init__(self, params, context):
        self.kp, self.kd = params["kp"], params["kd"]
        self.robot = context["estimated"]
        self.m = context["actuators"]

    def torque(self, obs):
        _, _, g = self.robot.MCG(obs["x"])
        force = self.kp * (obs["x_d"] - obs["x"]) + g
        return self.robot.resolve(obs["x"], force) - self.kd * obs["qdot"][: self.m]


class IntegralPy(PdGravityPy):
    """The same with an integral of the error as its state (an adaptive law)."""

    def initial_state(self):
        return np.zeros(2)

    def evaluate(self, obs, z):
        tau = self.torque(obs) + self.robot.resolve(obs["x"], 200.0 * z)
        return tau, obs["x_d"] - obs["x"]


npd.register_law("pd_python", PdGravityPy)
npd.register_law("integral_python", IntegralPy)


def with_law(d, law):
    d["controller"] = dict(law)
    return npd.Scene.from_dict(d)


def test_a_python_law_runs_like_the_same_law_built_in(tuned_dict):
    ours = with_law(dict(tuned_dict), {"law": "pd_python", "params": {"kp": 400.0, "kd": 0.5}})
    theirs = with_law(
        dict(tuned_dict), {"law": "pd_gravity", "kp": 400.0, "kd": 0.5, "gravity_model": "estimated"}
    )
    a = ours.run(model="analytic", duration=1.0)["traces"]["analytic"]["x"]
    b = theirs.run(model="analytic", duration=1.0)["traces"]["analytic"]["x"]
    np.testing.assert_allclose(a, b, atol=1e-12)
    assert "pd_python" in npd.laws() and "slotine_li" in npd.laws()
    adaptive = with_law(dict(tuned_dict), {"law": "integral_python", "params": {"kp": 400.0, "kd": 0.5}})
    assert adaptive.compare(duration=0.3)["summary"]["max_dx_m"] < 1e-3


def test_a_python_law_that_fails_stops_the_run_with_its_message(tuned_dict):
    class Broken:
        def __init__(self, params, context):
            pass

        def torque(self, obs):
            raise ValueError("no torque today")

    npd.register_law("broken_python", Broken)
    r = with_law(tuned_dict, {"law": "broken_python"}).run(model="analytic", duration=0.1)
    assert "no torque today" in r["stop"]
    with pytest.raises(npd.SceneError):
        npd.register_law("broken_python", Broken)  # taken
    with pytest.raises(npd.SceneError):
        npd.register_law("neural_pd", Broken)  # built in


def test_a_python_law_appears_in_the_suite_beside_the_built_in_laws(tmp_path):
    (tmp_path / "suite.toml").write_text(textwrap.dedent(f"""
        description = "a Python law in the suite"
        robots = ["{REPO / 'scenes' / 'tuned.toml'}"]
        duration = 2.0
        window = 1.0
        [[laws]]
        name = "neural_pd"
        [[laws]]
        name = "pd_gravity"
        controller = {{ law = "pd_gravity", kp = 400.0, kd = 0.5, gravity_model = "estimated" }}
        [[laws]]
        name = "pd_python"
        controller = {{ law = "pd_python", params = {{ kp = 400.0, kd = 0.5 }} }}
        [[tasks]]
        name = "set_point"
        [[tasks]]
        name = "payload"
        disturbance = [{{ kind = "payload", start = 1.0, mass = 0.2 }}]
    """))
    rows = npd.suite(
        tmp_path / "suite.toml", model="analytic", threads=2, allow_roots=[REPO / "scenes"]
    )
    by = {(r["task"], r["law"]): r for r in rows}
    assert len(rows) == 6
    for task in ("set_point", "payload"):
        assert by[(task, "pd_python")]["rms_error_m"] == pytest.approx(
            by[(task, "pd_gravity")]["rms_error_m"], rel=1e-9, abs=1e-12
        )


def sweep_file(tmp_path, laws):
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent(f"""
        description = "payload"
        scene = "{REPO / 'scenes' / 'tuned.toml'}"
        samples = 6
        seed = 3
        duration = 1.0
    """) + laws + textwrap.dedent("""
        [[vary]]
        param = "robot.payload"
        dist = "uniform"
        lo = 0.0
        hi = 1.0
    """))
    return path


def test_a_sweep_runs_a_python_law_and_reads_back_as_arrays(tmp_path):
    laws = textwrap.dedent("""
        [[laws]]
        name = "pd_gravity"
        controller = { law = "pd_gravity", kp = 400.0, kd = 0.5, gravity_model = "estimated" }
        [[laws]]
        name = "pd_python"
        controller = { law = "pd_python", params = { kp = 400.0, kd = 0.5 } }
    """)
    summary = npd.sweep(
        sweep_file(tmp_path, laws), tmp_path / "out", threads=2, allow_roots=[REPO / "scenes"]
    )
    assert {l["law"] for l in summary["laws"]} == {"pd_gravity", "pd_python"}
    assert npd.read_summary(tmp_path / "out") == summary
    s = npd.read_samples(tmp_path / "out")
    assert s["id"].dtype == np.float64 and s["settled"].dtype == bool
    ours = s["final_error_m"][np.array(s["law"]) == "pd_python"]
    theirs = s["final_error_m"][np.array(s["law"]) == "pd_gravity"]
    np.testing.assert_allclose(ours, theirs, rtol=1e-9)


def columns_without_wall_time(path):
    s = npd.read_samples(path)
    return {k: v for k, v in s.items() if k != "wall_s"}


def assert_same_samples(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray) and a[k].dtype == np.float64:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        else:
            assert list(a[k]) == list(b[k]), k


def test_shards_merged_are_one_run(tmp_path):
    one = tmp_path / "one"
    npd.sweep("payload", one, samples=6, duration=0.5)
    shards = [tmp_path / f"s{k}" for k in (1, 2)]
    for k, d in enumerate(shards, start=1):
        npd.sweep("payload", d, samples=6, duration=0.5, shard=(k, 2))
    npd.merge(tmp_path / "merged", shards)
    assert_same_samples(columns_without_wall_time(one), columns_without_wall_time(tmp_path / "merged"))


def test_a_sweep_on_a_local_dask_cluster_merges_into_one_run(tmp_path):
    distributed = pytest.importorskip("distributed", reason="pip install 'parallel_npd[dask]'")
    from parallel_npd.dask import sweep_on_dask

    one = tmp_path / "one"
    npd.sweep("payload", one, samples=6, duration=0.5)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    with distributed.Client(cluster) as client:
        summary = sweep_on_dask(client, "payload", tmp_path / "dask", shards=3, samples=6, duration=0.5)
    cluster.close()
    assert summary["samples"] == 6 and summary["laws"][0]["runs"] == 6
    assert_same_samples(columns_without_wall_time(one), columns_without_wall_time(tmp_path / "dask"))


def test_a_sweep_reads_scenes_only_under_its_directory_or_an_allowed_root(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "tuned.toml").write_text((REPO / "scenes" / "tuned.toml").read_text())
    (tmp_path / "mine").mkdir()
    path = tmp_path / "mine" / "sweep.toml"
    path.write_text(
        f'description = "payload"\nscene = "{elsewhere / "tuned.toml"}"\nsamples = 2\n'
        'duration = 0.1\n[[vary]]\nparam = "robot.payload"\ndist = "uniform"\nlo = 0.0\nhi = 1.0\n'
    )
    with pytest.raises(npd.SceneError, match="allow-root"):
        npd.sweep(path, tmp_path / "out", threads=1)
    with pytest.raises(npd.SceneError, match="allow_roots"):
        npd.sweep(path, tmp_path / "out", threads=1, allow_roots=[tmp_path / "missing"])
    summary = npd.sweep(path, tmp_path / "out", threads=1, allow_roots=[elsewhere])
    assert summary["samples"] == 2
