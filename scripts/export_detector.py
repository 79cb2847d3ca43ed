#!/usr/bin/env python3
"""Re-exports a built-in detector ONNX (either layout train_detector.py has written) in the
size-agnostic `fcos` layout: the raw head, 1 x 5 x H/16 x W/16 (l t r b distances before
softplus, in strides; the apple logit), with dynamic height and width, so the C++ runtime runs
it at any input size (--input-size, tiling) and decodes the boxes itself.

    /usr/bin/python3 scripts/export_detector.py --model data/models/applenet.onnx --out data/models/applenet.onnx

The weights are read back exactly (BatchNorm folded into the convolutions; see init_from_onnx).
Checks that OpenCV DNN and torch agree at several input sizes.
"""
import argparse
import os
import sys
import tempfile

import cv2
import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import train_detector as td  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--model", required=True, help="applenet ONNX to read")
    ap.add_argument("--out", required=True, help="ONNX to write (written via a temporary, then renamed)")
    args = ap.parse_args()
    torch.set_num_threads(2)
    net = td.AppleNet()
    td.init_from_onnx(net, args.model, [np.full((td.INPUT, td.INPUT, 3), 114, np.uint8)] * 16)
    net.eval()
    raw = td.RawHead(net).eval()
    d = os.path.dirname(os.path.abspath(args.out))
    fd, tmp = tempfile.mkstemp(suffix=".onnx", dir=d)
    os.close(fd)
    try:
        td.export_raw(raw, tmp)
        worst = td.check_opencv(raw, tmp, [(384, 384), (448, 448), (640, 640), (384, 640)])
        os.chmod(tmp, 0o644)  # mkstemp makes it private
        os.replace(tmp, args.out)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    print(f"wrote {args.out}: fcos layout, dynamic input; OpenCV/torch max difference {worst:.2e}")


if __name__ == "__main__":
    main()
