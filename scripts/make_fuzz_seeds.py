#!/usr/bin/env python3
"""Writes the seed corpora of the libFuzzer targets (fuzz/corpus/<target>/), small valid and
nearly valid inputs for every reader, so that fuzzing starts from the formats' real structure.

    /usr/bin/python3 scripts/make_fuzz_seeds.py      # needs python3-numpy, python3-opencv

Deterministic: the same script writes the same bytes (the corpora are committed).
"""
import os
import shutil
import struct

import cv2
import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
OUT = os.path.join(ROOT, "fuzz", "corpus")


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, name), "wb") as f:
        f.write(data if isinstance(data, bytes) else data.encode())


def lzf_literal(raw):
    """LZF stream of literal runs only (control byte n-1, then n <= 32 bytes): valid LZF."""
    out = bytearray()
    for i in range(0, len(raw), 32):
        chunk = raw[i:i + 32]
        out.append(len(chunk) - 1)
        out += chunk
    return bytes(out)


def pcd_seeds():
    w, h = 4, 3
    rng = np.random.default_rng(1)
    xyz = np.zeros((h, w, 3), np.float32)
    for y in range(h):
        for x in range(w):
            z = 0.5 + 0.01 * x
            xyz[y, x] = ((x - 2) / 100 * z, (y - 1.5) / 100 * z, z)
    xyz[1, 1] = np.nan
    rgb = rng.integers(0, 1 << 24, (h, w)).astype(np.uint32)
    head = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F U\nCOUNT 1 1 1 1\n"
            f"WIDTH {w}\nHEIGHT {h}\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS {w * h}\n")
    rows = "".join(f"{p[0]:.6g} {p[1]:.6g} {p[2]:.6g} {c}\n" for p, c in zip(xyz.reshape(-1, 3), rgb.reshape(-1)))
    put("pcd", "ascii.pcd", head + "DATA ascii\n" + rows)
    aos = b"".join(struct.pack("<fffI", *p, int(c)) for p, c in zip(xyz.reshape(-1, 3), rgb.reshape(-1)))
    put("pcd", "binary.pcd", head.encode() + b"DATA binary\n" + aos)
    soa = xyz[..., 0].tobytes() + xyz[..., 1].tobytes() + xyz[..., 2].tobytes() + rgb.tobytes()
    comp = lzf_literal(soa)
    put("pcd", "compressed.pcd", head.encode() + b"DATA binary_compressed\n" + struct.pack("<II", len(comp), len(soa)) + comp)
    put("pcd", "xyz_only.pcd", head.replace("x y z rgb", "x y z").replace("4 4 4 4", "4 4 4").replace("F F F U", "F F F")
        .replace("1 1 1 1", "1 1 1") + "DATA ascii\n" + "".join(f"{p[0]:.6g} {p[1]:.6g} {p[2]:.6g}\n" for p in xyz.reshape(-1, 3)))
    put("pcd", "truncated.pcd", head.encode() + b"DATA binary\n" + aos[:20])


def packed(*parts):
    out = b""
    for p in parts[:-1]:
        out += struct.pack("<I", len(p)) + p
    return out + parts[-1]


def frame_seeds():
    w, h = 8, 6
    intr = (f"%YAML:1.0\n---\nmodel: realsense-d415\nwidth: {w}\nheight: {h}\nfx: 20.\nfy: 20.\ncx: 4.\ncy: 3.\n"
            "depth_scale: 1.0000000000000000e-03\n").encode()
    color = np.zeros((h, w, 3), np.uint8)
    color[..., 2] = 200
    color[2:4, 3:5] = (40, 60, 220)
    depth = np.full((h, w), 800, np.uint16)
    depth[2:4, 3:5] = 760
    depth[0, 0] = 0
    png_c = cv2.imencode(".png", color)[1].tobytes()
    png_d = cv2.imencode(".png", depth)[1].tobytes()
    put("frame_dir", "frame.bin", packed(intr, png_c, png_d))
    put("frame_dir", "jpeg_colour.bin", packed(intr, cv2.imencode(".jpg", color)[1].tobytes(), png_d))
    put("frame_dir", "distorted.bin", packed(intr + b"distortion: [ -0.05, 0.01, 0.0, 0.0, 0.0 ]\n", png_c, png_d))
    put("frame_dir", "grey_colour.bin", packed(intr, cv2.imencode(".png", color[..., 0])[1].tobytes(), png_d))


def json_seeds():
    put("detections_json", "one.json", '{"detections": [{"box_xyxy_px": [10, 12, 40, 44], "score": 0.9, "id": "a0", '
        '"class": "apple", "class_id": 0}]}')
    put("detections_json", "list.json", '[{"box_xyxy_px": [1.5, 2, 3, 4]}, {"box_xyxy_px": [0, 0, 1e3, 1e3], "id": 7}]')
    put("detections_json", "empty.json", '{"detections": []}')
    fruit = ('{"id": "a0", "box_xyxy_px": [140.4, 138.4, 232.4, 236.8], "score": 0.87, "status": "ok", '
             '"center_m": [-0.119, -0.045, 0.553], "radius_m": 0.0413, "diameter_mm": 82.5, '
             '"center_sigma_m": [0.0005, 0.0005, 0.0005], "radius_sigma_m": 0.0005, "visible_fraction": 0.61, '
             '"n_points": 467, "cluster": 0, "pick_rank": 0, "approach_clear": true, "center_base_m": [0.1, 0.2, 0.3]}')
    put("results_json", "frame.json", '{"frames": [{"source": "fr", "camera": {"fx": 615.4, "fy": 615.7, "cx": 321.2, '
        '"cy": 238.6, "width": 640, "height": 480}, "fruits": [' + fruit + ', {"id": "a1", "box_xyxy_px": [1, 2, 3, 4], '
        '"status": "too_few_points"}], "clusters": [{"id": 0, "fruit_ids": ["a0"]}], "pick_order": ["a0"]}]}')
    put("results_json", "empty.json", '{"frames": []}')


def calib_seeds():
    put("poses_csv", "poses.csv", "image,tx,ty,tz,qx,qy,qz,qw\n"
        "view_00.png,0.41,-0.02,0.38,0.01,0.99,0.02,0.05\n"
        "view_01.png,0.45,0.03,0.40,-0.05,0.98,0.1,0.12\n"
        "view_02.png,0.38,0.06,0.35,0.08,0.97,-0.1,0.18\n")
    put("poses_csv", "crlf.csv", "image, tx, ty, tz, qx, qy, qz, qw\r\nview_00.png,0.41,-0.02,0.38,0,0,0,1\r\n")
    put("board_yaml", "chessboard.yaml", "%YAML:1.0\n---\ntype: chessboard\ncols: 9\nrows: 6\nsquare_m: 0.03\n")
    put("board_yaml", "charuco.yaml", "%YAML:1.0\n---\ntype: charuco\ncols: 9\nrows: 6\nsquare_m: 0.03\n"
        "marker_m: 0.022\ndictionary: DICT_4X4_50\n")
    put("board_yaml", "board.json", '{"type": "chessboard", "cols": 7, "rows": 5, "square_m": 0.025}')
    mat = ("!!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
           "   data: [ 1., 0., 0., 0.05, 0., 1., 0., 0.01, 0., 0., 1., 0.1, 0., 0., 0., 1. ]\n")
    put("handeye_yaml", "eye_in_hand.yaml", "%YAML:1.0\n---\nmode: eye_in_hand\nT_gripper_camera: " + mat +
        "T_base_board: " + mat + "translation_m: [ 0.05, 0.01, 0.1 ]\nquaternion_xyzw: [ 0., 0., 0., 1. ]\n")
    put("handeye_yaml", "eye_to_hand.yaml", "%YAML:1.0\n---\nmode: eye_to_hand\nT_base_camera: " + mat)


def model_seeds():
    src = os.path.join(ROOT, "tests", "data", "models")
    for f in sorted(os.listdir(src)):
        d = os.path.join(OUT, "onnx_model")
        os.makedirs(d, exist_ok=True)
        shutil.copyfile(os.path.join(src, f), os.path.join(d, f))


def pipeline_seeds():
    rng = np.random.default_rng(7)
    for i in range(4):
        put("pipeline", f"random{i}.bin", rng.integers(0, 256, 64 + 800 * i, dtype=np.uint8).tobytes())
    # A frame with one box over a dip in depth: the bytes consumed first choose size and boxes.
    put("pipeline", "one_box.bin", bytes([32, 24, 128, 128, 128, 1, 100, 100, 200, 200, 255, 64]) + bytes(range(1, 256)) * 4)


if __name__ == "__main__":
    if os.path.isdir(OUT):
        shutil.rmtree(OUT)
    pcd_seeds()
    frame_seeds()
    json_seeds()
    calib_seeds()
    model_seeds()
    pipeline_seeds()
    n = sum(len(fs) for _, _, fs in os.walk(OUT))
    print(f"wrote {n} seeds under {OUT}")
