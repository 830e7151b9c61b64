"""Kinematic calibration from Python: collect -> calibrate -> a scene with the calibrated
estimate, on a point and a platform robot; the measurement CSV both ways; bad data refused."""

import numpy as np
import pytest

import parallel_npd as npd

from conftest import REPO


def _offset_scene(name, offsets):
    d = npd.Scene.open(name).to_dict()
    d["outputs"] = {}
    d["robot"]["encoder_offsets"] = offsets
    return npd.Scene.from_dict(d)


@pytest.mark.parametrize(
    "name, offsets",
    [("tuned_uncertain", [0.01, -0.02, 0.005]), ("four_rrr", [0.01, -0.02, 0.005, 0.0])],
)
def test_collect_calibrate_run_recovers_the_true_geometry(name, offsets):
    scene = _offset_scene(name, offsets)
    data = npd.collect(scene, poses=40, seed=3, camera_noise=0.0, encoder_noise=0.0)
    n = len(offsets)
    assert data["theta"].shape == (40, n)
    assert data["x"].shape[0] == 40
    report = npd.calibrate(scene, data, hold_out=5)
    assert report["rank"] == report["parameters"]
    fitted = {e["name"]: e["value"] for e in report["estimates"]}
    for i, o in enumerate(offsets):
        assert abs(fitted[f"branches[{i}].encoder_offset"] - o) < 1e-9
    assert abs(fitted["branches[0].a"] - 0.1) < 1e-9
    assert report["held_out_poses"] == 8
    calibrated = scene.with_estimate(report["estimate"])
    result = calibrated.run(model="analytic", duration=0.5)
    assert result["traces"]["analytic"]["x"].shape[1] == data["x"].shape[1]


def test_noisy_calibration_reports_intervals_and_held_out_error():
    scene = npd.Scene.open("uncalibrated")
    data = npd.collect(scene, poses=40, seed=1)
    report = npd.calibrate(scene, data)
    before, after = report["held_out_rms_m"]
    assert before > 1e-3 and 1e-5 < after < 1e-3
    assert 0.5 < report["residual_scale"] < 2.0
    assert all(e["std_error"] > 0 for e in report["estimates"])


def test_measurements_round_trip_through_csv(tmp_path):
    scene = npd.Scene.open("four_rrr")
    data = npd.collect(scene, poses=12, seed=2, camera_noise=1e-4, select="o4", candidates=60)
    path = tmp_path / "rig.csv"
    npd.write_measurements(scene, data, path)
    back = npd.read_measurements(scene, path)
    np.testing.assert_array_equal(back["theta"], data["theta"])
    np.testing.assert_array_equal(back["x"], data["x"])


def test_the_elbows_read_too_calibrate_their_offsets_and_round_trip(tmp_path):
    scene = _offset_scene("four_rrr", [0.01, -0.02, 0.005, 0.0])
    elbows = [0.02, 0.0, -0.01, 0.005]
    data = npd.collect(
        scene, poses=12, seed=4, camera_noise=0.0, encoder_noise=0.0, elbows=True,
        elbow_offsets=elbows,
    )
    assert data["phi"].shape == (12, 4)
    report = npd.calibrate(scene, data, hold_out=0)
    fitted = {e["name"]: e["value"] for e in report["estimates"]}
    for i, o in enumerate(elbows):
        assert abs(fitted[f"branches[{i}].elbow_offset"] - o) < 1e-9
    path = tmp_path / "elbows.csv"
    npd.write_measurements(scene, data, path)
    assert path.read_text().startswith("pose,theta_1,theta_2,theta_3,theta_4,phi_1,")
    back = npd.read_measurements(scene, path)
    np.testing.assert_array_equal(back["phi"], data["phi"])
    assert "phi" not in npd.collect(scene, poses=3, seed=4)
    with pytest.raises(npd.SceneError, match="phi"):
        npd.calibrate(scene, {**data, "phi": data["phi"][:5]})
    with pytest.raises(npd.SceneError, match="elbows"):
        npd.collect(scene, poses=3, elbow_noise=1e-3)


def test_bad_data_is_refused_by_name(tmp_path):
    scene = npd.Scene.open("tuned")
    with pytest.raises(npd.SceneError, match="theta"):
        npd.calibrate(scene, {"theta": [[1.0, 2.0]], "x": [[0.1, 0.2]]})
    with pytest.raises(npd.SceneError, match="data.x"):
        npd.calibrate(scene, {"theta": [[1.0, 2.0, 3.0]], "x": [[0.1, 0.2, 0.3]]})
    bad = tmp_path / "bad.csv"
    bad.write_text("pose,theta_1,theta_2,theta_3,x,y\n0,1,nan,3,0.1,0.2\n")
    with pytest.raises(npd.SceneError, match="row 1, theta_2"):
        npd.read_measurements(scene, bad)
    with pytest.raises(npd.SceneError, match="select"):
        npd.collect(scene, poses=5, select="o9")


def test_identify_dynamics_from_a_run_log_and_from_arrays(tmp_path):
    scene = npd.Scene.open("excitation")
    log = tmp_path / "log.csv"
    scene.run(model="analytic", duration=5.0, csv=log)
    report = npd.identify_dynamics(scene, log, consistent=True)
    assert report["rank"] == 13
    rel = sorted(
        abs(b["value"] - b["nominal"]) / max(abs(b["nominal"]), 1e-3)
        for b in report["base"]
        if not b["name"].startswith("damping")
    )
    # Measured: median 0.10 %; the unconstrained passive damping -2e-5, the consistent one 0.
    assert 4e-4 < rel[len(rel) // 2] < 3e-3
    assert "damping.passive" in " ".join(report["inconsistent"])
    assert report["consistent"]["damping"]["passive"] >= 0.0
    rerun = scene.with_estimate(report["estimate"]).run(model="analytic", duration=1.0)
    assert rerun["stop"] is None
    trace = scene.run(model="analytic", duration=5.0, every_sample=True)["traces"]["analytic"]
    again = npd.identify_dynamics(scene, {"t": trace["t"], "x": trace["x"], "tau": trace["tau"]})
    assert again["rank"] == 13
    with pytest.raises(npd.SceneError, match="tau"):
        npd.identify_dynamics(scene, {"t": [0.0], "x": [[0.1, 0.2]]})


def test_excite_designs_a_trajectory_and_the_scene_that_follows_it():
    report = npd.excite("tuned", harmonics=3, period=2.0, starts=1, iterations=300, samples=40)
    assert report["condition"] < report["start_condition"]
    assert np.asarray(report["sine"]).shape == (3, 2)
    assert report["peak_torque"] > 0.0 and report["least_distance"] > 0.1
    scene = npd.Scene.from_dict(report["scene"])
    assert scene.to_dict()["target"]["path"]["kind"] == "fourier"
    with pytest.raises(npd.SceneError, match="harmonics"):
        npd.excite("tuned", harmonics=0)
    with pytest.raises(npd.SceneError, match="criterion"):
        npd.excite("tuned", criterion="best")
