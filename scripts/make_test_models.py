#!/usr/bin/env python3
"""Writes the tiny ONNX models the detector tests load (tests/data/models/).

    /usr/bin/python3 scripts/make_test_models.py

Each model maps a 1x3x64x64 image to a fixed output tensor (GlobalAveragePool -> zero-weight
1x1 Conv -> + constant -> Reshape [-> Transpose]), so every decoder is checked against exact
boxes. The same boxes are written out in tests/test_detect.cpp. One more, fcos_any_size.onnx,
takes any input size (dynamic H and W): a zero-weight 1x1 Conv of stride 16 with a constant
bias, so every stride-16 cell of the input gives the same box. Needs Debian's python3-onnx.
"""
import os

import numpy as np
import onnx
from onnx import TensorProto, helper, numpy_helper

OUT = os.path.join(os.path.dirname(__file__), "..", "tests", "data", "models")
S = 64  # input side
C = 3   # classes

# (cx, cy, w, h, class, score) in input pixels; anchors chosen per layout below.
BOXES = [
    (20.0, 24.0, 16.0, 12.0, 0, 0.90),  # kept
    (40.0, 40.0, 20.0, 20.0, 2, 0.80),  # kept
    (41.0, 41.0, 20.0, 20.0, 2, 0.70),  # IoU 0.82 with the previous: hard NMS removes it
    (10.0, 50.0, 8.0, 8.0, 1, 0.10),    # below the 0.25 threshold
]


def constant_model(path, out_shape, values, transpose=False):
    """values: array of shape out_shape (after the optional transpose)."""
    values = np.asarray(values, np.float32)
    pre = values.transpose(0, 2, 1) if transpose else values  # what Reshape must produce
    k = int(np.prod(pre.shape))
    nodes = [
        helper.make_node("GlobalAveragePool", ["images"], ["g"]),
        helper.make_node("Conv", ["g", "W"], ["c"], kernel_shape=[1, 1]),
        helper.make_node("Add", ["c", "B"], ["a"]),
        helper.make_node("Reshape", ["a", "shape"], ["r" if transpose else "output0"]),
    ]
    if transpose:
        nodes.append(helper.make_node("Transpose", ["r"], ["output0"], perm=[0, 2, 1]))
    inits = [
        numpy_helper.from_array(np.zeros((k, 3, 1, 1), np.float32), "W"),
        numpy_helper.from_array(pre.reshape(1, k, 1, 1), "B"),
        numpy_helper.from_array(np.array(pre.shape, np.int64), "shape"),
    ]
    graph = helper.make_graph(nodes, "pomona_test",
                              [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, S, S])],
                              [helper.make_tensor_value_info("output0", TensorProto.FLOAT, list(values.shape))], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 11)])
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, path)


def main():
    os.makedirs(OUT, exist_ok=True)
    anchors = [0, 5, 6, 9]
    # YOLOv8: 1 x (4 + C) x N, N = 16
    n = 16
    v8 = np.zeros((1, 4 + C, n), np.float32)
    for a, (cx, cy, w, h, cls, sc) in zip(anchors, BOXES):
        v8[0, :4, a] = (cx, cy, w, h)
        v8[0, 4 + cls, a] = sc
    constant_model(os.path.join(OUT, "yolov8_tiny.onnx"), v8.shape, v8)
    # YOLOv5: 1 x N x (5 + C), N = 3 anchors x 8 cells = 24 (not the YOLOX grid count 84)
    n = 24
    v5 = np.zeros((1, n, 5 + C), np.float32)
    for a, (cx, cy, w, h, cls, sc) in zip(anchors, BOXES):
        v5[0, a, :5] = (cx, cy, w, h, 1.0)
        v5[0, a, 5 + cls] = sc
    constant_model(os.path.join(OUT, "yolov5_tiny.onnx"), v5.shape, v5, transpose=True)
    # YOLOX: raw grid outputs, strides 8/16/32 over 64 px: 64 + 16 + 4 = 84 rows.
    rows = []
    for s in (8, 16, 32):
        g = S // s
        rows += [(s, gx, gy) for gy in range(g) for gx in range(g)]
    yx = np.zeros((1, len(rows), 5 + C), np.float32)
    for i, (cx, cy, w, h, cls, sc) in enumerate(BOXES):
        s = 8 if i % 2 == 0 else 16  # both strides used; every box on a cell of its own
        gx, gy = int(cx // s), int(cy // s)
        r = rows.index((s, gx, gy))
        yx[0, r, :5] = (cx / s - gx, cy / s - gy, np.log(w / s), np.log(h / s), 1.0)
        yx[0, r, 5 + cls] = sc
    constant_model(os.path.join(OUT, "yolox_tiny.onnx"), yx.shape, yx, transpose=True)
    # Dynamic height and width, fcos layout 1 x 5 x H/16 x W/16: on every cell l = t = r = b =
    # softplus(0.5) strides (15.5 px) and the apple logit 2 (score 0.881).
    nodes = [helper.make_node("Conv", ["images", "W", "B"], ["output0"], kernel_shape=[1, 1], strides=[16, 16])]
    inits = [numpy_helper.from_array(np.zeros((5, 3, 1, 1), np.float32), "W"),
             numpy_helper.from_array(np.array([0.5, 0.5, 0.5, 0.5, 2.0], np.float32), "B")]
    graph = helper.make_graph(nodes, "pomona_test_any_size",
                              [helper.make_tensor_value_info("images", TensorProto.FLOAT, [1, 3, "H", "W"])],
                              [helper.make_tensor_value_info("output0", TensorProto.FLOAT, [1, 5, "GH", "GW"])], inits)
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 11)])
    model.ir_version = 7
    onnx.checker.check_model(model)
    onnx.save(model, os.path.join(OUT, "fcos_any_size.onnx"))
    # An output no layout fits: 1 x 7.
    constant_model(os.path.join(OUT, "bad_shape.onnx"), (1, 1, 7), np.zeros((1, 1, 7), np.float32))
    with open(os.path.join(OUT, "not_a_model.onnx"), "w") as f:
        f.write("this is not an ONNX protobuf\n")
    print("wrote", sorted(os.listdir(OUT)))


if __name__ == "__main__":
    main()
