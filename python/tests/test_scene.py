"""Scenes from files, names, text and dicts; runs, comparisons and Theorem 4 as numpy and dicts;
errors with the command-line tool's messages and field paths."""

import numpy as np
import pytest

import parallel_npd as npd
from conftest import REPO


def test_a_scene_opens_by_name_by_path_from_text_and_from_a_dict(tuned_dict):
    by_name = npd.Scene.open("tuned")
    by_path = npd.Scene.open(REPO / "scenes" / "tuned.toml")
    by_text = npd.Scene.from_toml((REPO / "scenes" / "tuned.toml").read_text(), "tuned.toml")
    by_dict = npd.Scene.from_dict(tuned_dict)
    runs = [s.run(model="analytic", duration=0.3) for s in (by_name, by_path, by_text, by_dict)]
    finals = [r["traces"]["analytic"]["x"][-1] for r in runs]
    for f in finals[1:]:
        np.testing.assert_array_equal(f, finals[0])
    assert by_name.law == "neural_pd" and by_name.timing == (0.001, 0.001, 10.0)
    assert "tuned" in npd.shipped()["scenes"]


def test_a_run_gives_the_trace_as_arrays_and_the_summary_as_a_dict():
    r = npd.Scene.open("tuned").run(model="both", duration=1.0)
    assert set(r["traces"]) == {"engine", "analytic"}
    a = r["traces"]["analytic"]
    n = len(a["t"])
    assert a["x"].shape == (n, 2) and a["tau"].shape == (n, 3) and a["q"].shape == (n, 6)
    assert np.isnan(a["loop_gap"]).all() and not np.isnan(r["traces"]["engine"]["loop_gap"]).any()
    # The summary is the tool's `run --json`: the engine first, 7.8 mm after 1 s.
    assert r["stop"] is None
    assert 7.8e-3 / 2 < r["summary"]["final_error_m"] < 7.8e-3 * 2
    assert [run["model"] for run in r["summary"]["runs"]] == ["engine", "analytic"]


def test_compare_and_check_report_as_the_tool_does():
    s = npd.Scene.open("tuned")
    c = s.compare(duration=0.5)
    # The engine and the analytic model agree to about 1e-5 m over 0.5 s of the tuned scene.
    assert 1e-7 < c["summary"]["max_dx_m"] < 1e-3
    assert c["engine"]["x"].shape == c["analytic"]["x"].shape
    t4 = s.check(duration=0.5)
    assert t4["at_target"]["mu_satisfies_21"] is True
    assert t4["along_run"]["mu_bound"] <= t4["at_target"]["mu_bound"]
    assert npd.Scene.open("baseline_pd_gravity").check()["at_target"] is None


def test_outputs_are_written_as_from_the_tool(tmp_path):
    s = npd.Scene.open("tuned")
    s.run(model="analytic", duration=0.2, csv=tmp_path / "run.csv", rrd=tmp_path / "run.rrd")
    lines = (tmp_path / "run.csv").read_text().splitlines()
    assert lines[0].startswith("model,t,x,y") and len(lines) == 22
    assert (tmp_path / "run.rrd").stat().st_size > 1000


def test_bad_input_is_a_scene_error_with_the_field(tuned_dict):
    tuned_dict["controller"]["kp"] = -1.0
    with pytest.raises(npd.SceneError) as e:
        npd.Scene.from_dict(tuned_dict)
    assert e.value.field == "controller.kp"
    assert "must be positive definite" in str(e.value)
    with pytest.raises(npd.SceneError) as e:
        npd.Scene.open("no_such_scene")
    assert "no shipped scene of that name" in str(e.value)
    with pytest.raises(npd.SceneError) as e:
        npd.Scene.from_toml("[robot]\npreset = 3\n", "bad.toml")
    assert str(e.value).startswith("bad.toml:2:10: robot.preset:")
    with pytest.raises(npd.SceneError) as e:
        npd.Scene.open("tuned").run(model="both", duration=-1.0)
    with pytest.raises(npd.SceneError) as e:
        npd.Scene.open("tuned").run(model="neither")
    assert e.value.field == "model"


def test_ctrl_c_stops_a_long_run_with_its_outputs_complete(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    csv = tmp_path / "long.csv"
    # About a minute of wall time: a test process slowed by a loaded machine still signals the
    # run while it runs.
    code = (
        "import parallel_npd as npd\n"
        f"npd.Scene.open('tuned').run(model='engine', duration=5000.0, csv={str(csv)!r})\n"
    )
    child = subprocess.Popen([sys.executable, "-c", code], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 30
    while not (csv.exists() and csv.stat().st_size > 10_000) and time.time() < deadline:
        time.sleep(0.1)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=30)
    assert child.returncode != 0 and "KeyboardInterrupt" in err, err
    lines = csv.read_text().splitlines()
    assert len(lines) > 10 and all(len(l.split(",")) == len(lines[0].split(",")) for l in lines)
