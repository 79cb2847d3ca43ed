"""The Python bindings (python/pomona_module.cpp), run by ctest with PYTHONPATH=build/python."""
import os
import subprocess
import sys

import numpy as np
import pytest

import pomona

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SAMPLE = os.path.join(ROOT, "data", "samples", "d415_orchard")


def default_config():
    """The defaults: the built-in detector."""
    return pomona.PipelineConfig()


def test_config_defaults_round_trip_and_errors(tmp_path):
    c = pomona.PipelineConfig()
    assert c.sensor == "realsense-d415"
    c.sensor = "azure-kinect"
    assert c.depth_noise[1] > 0  # time of flight: a linear term
    c.radius_max_m = 0.06
    assert c.align_boxes is True
    c.align_boxes = False
    assert c.fruit_spheroid is False  # opt-in (fit/spheroid_fit.hpp)
    c.fruit_spheroid = True
    path = str(tmp_path / "p.yaml")
    c.save(path)
    back = pomona.PipelineConfig.load(path)
    assert back.sensor == "azure-kinect" and back.radius_max_m == 0.06 and back.align_boxes is False
    assert back.fruit_spheroid is True
    assert "gate_chi2" in back.dump()
    with pytest.raises(pomona.Error, match="unknown sensor"):
        c.sensor = "kinect"
    (tmp_path / "bad.yaml").write_text("%YAML:1.0\n---\nthreads: \"two\"\n")
    with pytest.raises(pomona.Error, match="key 'threads': expected an integer, got a string"):
        pomona.PipelineConfig.load(str(tmp_path / "bad.yaml"))
    c = pomona.PipelineConfig()
    c.depth_noise = (-0.001, 0.0, 0.002)
    with pytest.raises(pomona.Error, match="depth_noise.sigma0_m"):
        pomona.Pipeline(c)


def test_process_numpy_frame_gives_fruits_and_targets():
    f = pomona.read_frame(SAMPLE)
    assert f["color"].shape[2] == 3 and f["color"].dtype == np.uint8
    assert f["depth"].dtype == np.uint16 and f["depth"].shape == f["color"].shape[:2]
    p = pomona.Pipeline(default_config())
    s = p.process(f["color"], f["depth"], f["K"], depth_scale=f["depth_scale"])
    assert s["world_frame"] == "camera"
    assert set(s["box_alignment"]) == {"offset_px", "width_ratio", "height_ratio", "n_fits"}
    assert s["box_alignment"]["width_ratio"] >= 1.0
    located = [x for x in s["fruits"] if x["center_m"] is not None]
    assert len(located) >= 5
    for x in located:
        assert 0.025 <= x["radius_m"] <= 0.065 and 0.2 < x["center_m"][2] < 3
        # The depth fit's own radius, and the box's reading where it joined (sigma 0: none).
        assert 0.025 <= x["depth_radius_m"] <= 0.065
        assert (x["box_radius_sigma_m"] > 0) == (x["box_radius_m"] > 0)
        # The frame's size prior, where it joined: the radius lies between the fruit's own
        # reading and the prior's mean; elsewhere it is the reading.
        if x["size_prior_sigma_m"] > 0:
            lo, hi = sorted((x["measured_radius_m"], x["size_prior_m"]))
            assert lo - 1e-12 <= x["radius_m"] <= hi + 1e-12
        else:
            assert x["measured_radius_m"] == x["radius_m"]
    assert any(x["size_prior_sigma_m"] > 0 for x in located)
    assert s["targets"], s["skipped"]
    t = s["targets"][0]
    T = t["T_world_target"]
    assert T.shape == (4, 4) and np.allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    assert np.allclose(T[:3, 3], t["position_m"])
    # Metres as float depth give the same answer as uint16 + depth_scale.
    p2 = pomona.Pipeline(default_config())
    s2 = p2.process(f["color"], f["depth"].astype(np.float32) * f["depth_scale"], f["K"])
    assert [x["center_m"] for x in s2["fruits"]] == [x["center_m"] for x in s["fruits"]]
    # A 3x3 K works like the dict (no distortion in this sample).
    K = np.array([[f["K"]["fx"], 0, f["K"]["cx"]], [0, f["K"]["fy"], f["K"]["cy"]], [0, 0, 1]])
    s3 = pomona.Pipeline(default_config()).process(f["color"], f["depth"], K)
    assert len(s3["fruits"]) == len(s["fruits"])


def test_fusion_and_mark_picked_and_given_detections():
    f = pomona.read_frame(SAMPLE)
    p = pomona.Pipeline(default_config())
    a = p.process(f["color"], f["depth"], f["K"])
    b = p.process(f["color"], f["depth"], f["K"])
    assert len(b["known"]) == len(a["known"])
    assert all(k["n_views"] == 2 for k in b["known"])
    first = b["targets"][0]["fruit_id"]
    assert p.mark_picked(first) and not p.mark_picked(first)
    box = a["fruits"][0]["box_xyxy_px"]
    s = pomona.Pipeline(default_config()).process(f["color"], f["depth"], f["K"], detections=[box])
    assert len(s["fruits"]) == 1 and s["fruits"][0]["id"] == "d0"


def test_bad_input_names_the_field():
    f = pomona.read_frame(SAMPLE)
    p = pomona.Pipeline(default_config())
    with pytest.raises(pomona.Error, match="depth: expected an HxW array"):
        p.process(f["color"], f["depth"][:100], f["K"])
    with pytest.raises(pomona.Error, match="color: expected an HxWx3"):
        p.process(f["color"][:, :, 0], f["depth"], f["K"])
    with pytest.raises(pomona.Error, match="K: "):
        p.process(f["color"], f["depth"], {"fx": 500})
    with pytest.raises(pomona.Error, match="no hand-eye calibration"):
        p.process(f["color"], f["depth"], f["K"], pose=np.eye(4))
    p.set_hand_eye("eye-in-hand", np.eye(4))
    bad = np.eye(4)
    bad[0, 1] = 0.3
    with pytest.raises(pomona.Error, match="not a rigid transform"):
        p.process(f["color"], f["depth"], f["K"], pose=bad)
    with pytest.raises(pomona.Error, match="not finite"):
        p.process(f["color"], f["depth"], f["K"], pose=[0, 0, float("nan"), 0, 0, 0, 1])
    with pytest.raises(pomona.Error, match="T_base_gripper"):
        p.process(f["color"], f["depth"], f["K"])


def test_eye_in_hand_targets_are_in_the_base_frame():
    f = pomona.read_frame(SAMPLE)
    cam = pomona.Pipeline(default_config()).process(f["color"], f["depth"], f["K"])
    p = pomona.Pipeline(default_config())
    T_gripper_camera = pomona.pose_from_xyz_quaternion([0.0, -0.05, 0.08, 0, 0, 0, 1])
    p.set_hand_eye("eye-in-hand", T_gripper_camera)
    pose = [0.5, 0.1, 0.4, 0, 0, 0.38268343, 0.92387953]  # 45 degrees about z
    s = p.process(f["color"], f["depth"], f["K"], pose=pose)
    T_base_camera = pomona.pose_from_xyz_quaternion(pose) @ T_gripper_camera
    for a, b in zip(cam["fruits"], s["fruits"]):
        if a["center_m"] is None:
            continue
        expect = T_base_camera @ np.array([*a["center_m"], 1.0])
        assert np.allclose(b["center_base_m"], expect[:3], atol=1e-9)


def test_arm_steps_and_workspace():
    arm = pomona.CartesianArm.load(os.path.join(ROOT, "calib", "arm_axes_example.yaml"))
    steps = arm.to_steps([0.4, 0.0, 0.4])
    assert abs(steps[0] - (80 * 400 - 2400)) < 100
    with pytest.raises(pomona.Error, match="outside the arm's z range"):
        arm.to_steps([0.4, 0.0, 0.9])


def test_examples_print_the_same_targets():
    exe = os.environ.get("POMONA_CONTROLLER_EXAMPLE")
    if not exe:
        pytest.skip("POMONA_CONTROLLER_EXAMPLE not set (run through ctest)")
    cfg = os.path.join(os.environ.get("POMONA_TEST_TMP", "/tmp"), "example_config.yaml")
    c = pomona.PipelineConfig()
    c.standoff_m = 0.1  # a config file that differs from the defaults
    c.save(cfg)
    args = ["--config", cfg, SAMPLE, SAMPLE, SAMPLE]
    cpp = subprocess.run([exe, *args], capture_output=True, text=True, check=True).stdout
    py = subprocess.run([sys.executable, os.path.join(ROOT, "examples", "controller.py"), *args],
                        capture_output=True, text=True, check=True).stdout
    lines = cpp.strip().splitlines()
    assert len(lines) == 3 and all(len(l.split(": ")[1].split()) == 4 for l in lines), cpp
    # The picked fruit is forgotten; this frame still shows that apple (a failed pick), so it comes
    # back under a new id.
    assert len({l.split(": ")[1].split()[0] for l in lines}) == 3
    assert py == cpp
