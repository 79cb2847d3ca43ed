#!/usr/bin/env python3
"""Re-targets the built-in detector's ONNX graph to another (square) input size.

    /usr/bin/python3 scripts/resize_detector.py data/models/applenet.onnx --size 320 --out data/models/applenet.onnx

The network is fully convolutional; only the in-graph decoding depends on the size: the
stride-16 cell-centre grid initializer and the final Reshape to 1 x 5 x N. Both are rewritten
and the input shape is set. The size must be a multiple of 32.
"""
import argparse

import numpy as np
import onnx
from onnx import numpy_helper

STRIDE = 16


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("model")
    ap.add_argument("--size", type=int, required=True)
    ap.add_argument("--out", required=True)
    a = ap.parse_args()
    if a.size % 32:
        raise SystemExit("--size must be a multiple of 32")
    m = onnx.load(a.model)
    g = m.graph
    n = a.size // STRIDE
    for d, v in zip(g.input[0].type.tensor_type.shape.dim, [1, 3, a.size, a.size]):
        d.dim_value = v
    ys, xs = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    grid = np.stack([(xs + 0.5) * STRIDE, (ys + 0.5) * STRIDE, np.zeros_like(xs), np.zeros_like(ys)], 0)[None].astype(np.float32)
    for i, t in enumerate(g.initializer):
        if t.name == "grid":
            g.initializer[i].CopyFrom(numpy_helper.from_array(grid, "grid"))
    reshape = [nd for nd in g.node if nd.op_type == "Reshape" and nd.output[0] == g.output[0].name][0]
    for nd in g.node:
        if nd.op_type == "Constant" and nd.output[0] == reshape.input[1]:
            nd.attribute[0].t.CopyFrom(numpy_helper.from_array(np.array([1, 5, n * n], np.int64)))
    for d, v in zip(g.output[0].type.tensor_type.shape.dim, [1, 5, n * n]):
        d.dim_value = v
    onnx.checker.check_model(m)
    onnx.save(m, a.out)
    print(f"wrote {a.out}: input {a.size}x{a.size}, output 1x5x{n * n}")


if __name__ == "__main__":
    main()
