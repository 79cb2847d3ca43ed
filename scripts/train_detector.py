#!/usr/bin/env python3
"""Train Pomona's built-in apple detector from scratch on AppleBBCH81 (CPU, Debian's torch).

    /usr/bin/python3 scripts/train_detector.py --data ../shared/data/applebbch81 \
        --out data/models --minutes 80 --epochs 28                      # from scratch
    /usr/bin/python3 scripts/train_detector.py --init data/models/applenet.onnx \
        --epochs 60 --minutes 105 --lr 0.002 --warmup-epochs 2 --input 384   # fine-tune

(the two stages of the shipped model: data/models/MODEL_CARD.md). The network is a small
anchor-free single-class detector (one stride-16 head, FCOS-style box distances, IoU-aware
score), trained at --input (416). The exported ONNX is the raw head with dynamic height and
width (Pomona's `fcos` layout: 1 x 5 x H/16 x W/16, l t r b distances before softplus and the
apple logit), so the C++ runtime runs it at any input size and decodes the boxes itself;
--export-size is the size it is checked and recorded at (the runtime's default).

The split is by source photo (crop names are <photo>_<n>): crops of one photo overlap, so a
split by crop would leak. Validation AP50 is measured on the held-out photos every epoch and
the best epoch is exported.
"""
import argparse
import json
import math
import os
import random
import time

import cv2
import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

INPUT = 416          # network input (square, letterboxed)
STRIDE = 16
GRID = INPUT // STRIDE


def conv(ci, co, s=1, k=3):
    return nn.Sequential(nn.Conv2d(ci, co, k, s, k // 2, bias=False), nn.BatchNorm2d(co), nn.ReLU(inplace=True))


class AppleNet(nn.Module):
    """stride 16 (the shipped stages 1-3): one top-down fusion of /32 into /16, one head at /16.
    stride 8: the same, then the /16 head's features are upsampled and fused with /8 (a second
    top-down step of a feature pyramid) into one head at /8, so that apples of 12-32 px at the
    network input get a cell of their own instead of sharing one with a neighbour."""

    def __init__(self, stride=16):
        super().__init__()
        if stride not in (8, 16):
            raise SystemExit(f"--head-stride must be 8 or 16, not {stride}")
        self.stride = stride
        self.stem = nn.Sequential(conv(3, 16, 2), conv(16, 32, 2), conv(32, 32))          # /4
        self.s8 = nn.Sequential(conv(32, 64, 2), conv(64, 64))                            # /8
        self.s16 = nn.Sequential(conv(64, 128, 2), conv(128, 128))                        # /16
        self.s32 = nn.Sequential(conv(128, 192, 2), conv(192, 192))                       # /32
        self.reduce = conv(192 + 128, 128, k=1)
        self.fuse = conv(128, 128)
        self.head = conv(128, 128)
        if stride == 16:
            self.box = nn.Conv2d(128, 4, 1)
            self.cls = nn.Conv2d(128, 1, 1)
            nn.init.constant_(self.cls.bias, -4.0)
        else:
            self.reduce8 = conv(128 + 64, 64, k=1)
            self.head8 = conv(64, 64)
            self.box8 = nn.Conv2d(64, 4, 1)
            self.cls8 = nn.Conv2d(64, 1, 1)
            nn.init.constant_(self.cls8.bias, -4.0)

    def forward(self, x):
        f8 = self.s8(self.stem(x))
        f16 = self.s16(f8)
        f32 = self.s32(f16)
        up = F.interpolate(f32, scale_factor=2.0, mode="nearest")
        h = self.head(self.fuse(self.reduce(torch.cat([up, f16], 1))))
        if self.stride == 16:
            return self.box(h), self.cls(h)   # raw ltrb (stride units, pre-softplus), logits
        up8 = F.interpolate(h, scale_factor=2.0, mode="nearest")
        h8 = self.head8(self.reduce8(torch.cat([up8, f8], 1)))
        return self.box8(h8), self.cls8(h8)


class RawHead(nn.Module):
    """The size-agnostic export (the `fcos` layout of Pomona's decoder): 1 x 5 x H/s x W/s,
    raw l t r b distances (softplus x stride gives pixels) and the apple logit."""

    def __init__(self, net):
        super().__init__()
        self.net = net

    def forward(self, x):
        box, cls = self.net(x)
        return torch.cat([box, cls], 1)


def export_raw(raw, path):
    torch.onnx.export(raw, torch.zeros(1, 3, 384, 384), path, opset_version=11, input_names=["images"],
                      output_names=["output0"], dynamic_axes={"images": {2: "h", 3: "w"}, "output0": {2: "gh", 3: "gw"}})


def check_opencv(raw, path, sizes):
    """OpenCV 4.6 must load the export and agree with torch at every size; returns the worst gap."""
    cvnet = cv2.dnn.readNetFromONNX(path)
    worst = 0.0
    gen = torch.Generator().manual_seed(0)
    for h, w in sizes:
        x = torch.rand(1, 3, h, w, generator=gen)
        cvnet.setInput(x.numpy())
        out_cv = cvnet.forward()
        with torch.no_grad():
            out_t = raw(x).numpy()
        if out_cv.shape != out_t.shape:
            raise SystemExit(f"{path}: OpenCV output {out_cv.shape} != torch {out_t.shape} at {h}x{w}")
        worst = max(worst, float(np.abs(out_cv - out_t).max()))
    if worst > 1e-3:
        raise SystemExit(f"{path}: OpenCV and torch disagree by {worst}")
    return worst


def init_from_onnx(net, path, imgs):
    """Starts from an exported model (fine-tuning). The export folded each BatchNorm into its conv
    (W' = W g / s, b' = beta - g m / s); the conv takes W' and the BatchNorm is set so that it adds
    b' in eval mode *and* normalises like a trained layer in train mode: its statistics (mean m,
    var v of W' x) are measured on training images, then g = sqrt(v), beta = m + b'."""
    import onnx
    from onnx import numpy_helper
    model = onnx.load(path)
    weights = {t.name: numpy_helper.to_array(t) for t in model.graph.initializer}
    modules = dict(net.named_modules())
    bns = {}
    skipped = []
    for node in model.graph.node:
        if node.op_type != "Conv" or not node.name.startswith("/net/"):
            continue
        name = node.name[len("/net/"):-len("/Conv")].split("/")[-1]   # module name, e.g. stem.0.0, box
        w = torch.from_numpy(weights[node.input[1]].copy())
        b = torch.from_numpy(weights[node.input[2]].copy())
        if name not in modules:
            # A stride-16 model's output convs (box, cls) when training a stride-8 net: the layers
            # both nets share are taken, the stride-8 branch starts from its random initialisation.
            skipped.append(name)
            continue
        conv_m = modules[name]
        if tuple(w.shape) != tuple(conv_m.weight.shape):
            raise SystemExit(f"{path}: {node.name} has weights {tuple(w.shape)}, the net expects {tuple(conv_m.weight.shape)}")
        conv_m.weight.data.copy_(w)
        if conv_m.bias is not None:
            conv_m.bias.data.copy_(b)
        else:  # conv + BatchNorm: the BatchNorm is the next module
            bn = modules[name[:-1] + "1"]  # conv stem.0.0 -> its BatchNorm stem.0.1
            bn.weight.data.fill_(1.0); bn.bias.data.copy_(b)
            bn.running_mean.zero_(); bn.running_var.fill_(1.0 - bn.eps)
            bns[bn] = [b, 0, torch.zeros_like(b), torch.zeros_like(b)]
    # Measure the conv outputs' statistics with the exact (eval-mode) network.
    def hook(bn, inp, out):
        x = inp[0].detach().double()
        st = bns[bn]
        st[1] += x.shape[0] * x.shape[2] * x.shape[3]
        st[2] += x.sum((0, 2, 3)).float(); st[3] += (x * x).sum((0, 2, 3)).float()
    handles = [bn.register_forward_hook(hook) for bn in bns]
    net.eval()
    with torch.no_grad():
        for i in range(0, min(len(imgs), 256), 16):
            net(to_tensor(imgs[i:i + 16]))
    for h in handles:
        h.remove()
    for bn, (b, n, s1, s2) in bns.items():
        m = s1 / n
        v = (s2 / n - m * m).clamp(min=1e-6)
        bn.weight.data.copy_(v.sqrt()); bn.bias.data.copy_(m + b)
        bn.running_mean.copy_(m); bn.running_var.copy_(v - bn.eps)
    net.train()
    print(f"initialised from {path} ({len(bns)} conv+BatchNorm layers"
          + (f"; not in this net, left out: {', '.join(skipped)}" if skipped else "") + ")", flush=True)


def load_split(data, val_fraction, seed):
    """One data set's split by photo (the same seed gives the same split as before: adding a data
    set never moves a photo of another between train and validation)."""
    names = sorted(f[:-4] for f in os.listdir(os.path.join(data, "images")) if f.endswith(".jpg"))
    photos = sorted({n.rsplit("_", 1)[0] for n in names})
    rng = random.Random(seed)
    rng.shuffle(photos)
    n_val = max(1, int(round(val_fraction * len(photos))))
    val_photos = set(photos[:n_val])
    train = [n for n in names if n.rsplit("_", 1)[0] not in val_photos]
    val = [n for n in names if n.rsplit("_", 1)[0] in val_photos]
    return train, val, sorted(val_photos)


def read_labels(path, w, h):
    boxes = []
    if os.path.exists(path):
        for line in open(path):
            p = line.split()
            if len(p) != 5:
                continue
            cx, cy, bw, bh = (float(v) for v in p[1:])
            boxes.append([(cx - bw / 2) * w, (cy - bh / 2) * h, (cx + bw / 2) * w, (cy + bh / 2) * h])
    return np.array(boxes, np.float32).reshape(-1, 4)


def letterbox(img, size):
    h, w = img.shape[:2]
    s = size / max(h, w)
    nw, nh = int(round(w * s)), int(round(h * s))
    out = np.full((size, size, 3), 114, np.uint8)
    px, py = (size - nw) // 2, (size - nh) // 2
    out[py:py + nh, px:px + nw] = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA)
    return out, s, px, py


def load_set(data, names):
    imgs, boxes = [], []
    for n in names:
        img = cv2.imread(os.path.join(data, "images", n + ".jpg"))
        b = read_labels(os.path.join(data, "labels", n + ".txt"), img.shape[1], img.shape[0])
        lb, s, px, py = letterbox(img, INPUT)
        imgs.append(lb)
        boxes.append(b * s + np.array([px, py, px, py], np.float32))
    return imgs, boxes


def augment(img, boxes, rng, domain=False):
    """Scale jitter, translation, flips and HSV jitter; boxes clipped, tiny remnants dropped.
    With domain=True (aimed at other orchards, cameras and growth stages) also: a wider scale
    range with aspect jitter (other lenses and distances), white balance, blur and sensor noise."""
    if domain:
        s = math.exp(rng.uniform(math.log(0.55), math.log(1.5)))
        a = math.exp(rng.uniform(-0.15, 0.15))   # aspect: sx / sy
        sx, sy = s * math.sqrt(a), s / math.sqrt(a)
    else:
        sx = sy = rng.uniform(0.75, 1.3)
    tx, ty = rng.uniform(-0.15, 0.15) * INPUT, rng.uniform(-0.15, 0.15) * INPUT
    c = INPUT / 2
    m = np.array([[sx, 0, c - sx * c + tx], [0, sy, c - sy * c + ty]], np.float32)
    out = cv2.warpAffine(img, m, (INPUT, INPUT), borderValue=(114, 114, 114))
    b = boxes.copy()
    if len(b):
        b[:, [0, 2]] = b[:, [0, 2]] * sx + m[0, 2]
        b[:, [1, 3]] = b[:, [1, 3]] * sy + m[1, 2]
    if rng.random() < 0.5:
        out = out[:, ::-1]
        if len(b):
            b[:, [0, 2]] = INPUT - b[:, [2, 0]]
    if rng.random() < 0.2:
        out = out[::-1]
        if len(b):
            b[:, [1, 3]] = INPUT - b[:, [3, 1]]
    hsv = cv2.cvtColor(np.ascontiguousarray(out), cv2.COLOR_BGR2HSV).astype(np.float32)
    hue = 10 if domain else 6
    hsv[..., 0] = (hsv[..., 0] + rng.uniform(-hue, hue)) % 180
    hsv[..., 1] *= rng.uniform(0.5, 1.5) if domain else rng.uniform(0.6, 1.4)
    hsv[..., 2] *= rng.uniform(0.5, 1.5) if domain else rng.uniform(0.6, 1.4)
    out = cv2.cvtColor(np.clip(hsv, 0, 255).astype(np.uint8), cv2.COLOR_HSV2BGR)
    if domain:
        f = out.astype(np.float32)
        if rng.random() < 0.5:   # white balance: per-channel gains of another camera / light
            f *= np.array([rng.uniform(0.8, 1.2) for _ in range(3)], np.float32)
        if rng.random() < 0.3:   # defocus / motion blur
            k = rng.choice([3, 5])
            f = cv2.GaussianBlur(f, (k, k), 0)
        if rng.random() < 0.3:   # sensor noise
            f += np.random.default_rng(rng.randrange(1 << 30)).normal(0, rng.uniform(2, 8), f.shape).astype(np.float32)
        out = np.clip(f, 0, 255).astype(np.uint8)
    if len(b):
        area0 = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
        b = np.clip(b, 0, INPUT)
        area1 = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
        b = b[(area1 > 0.35 * area0) & (b[:, 2] - b[:, 0] > 3) & (b[:, 3] - b[:, 1] > 3)]
    return out, b


def mosaic(imgs, boxes, idx):
    """Four training images at half scale in the quadrants of one (boxes moved with them)."""
    half = INPUT // 2
    out = np.full((INPUT, INPUT, 3), 114, np.uint8)
    bs = []
    for q, i in enumerate(idx):
        ox, oy = (q % 2) * half, (q // 2) * half
        out[oy:oy + half, ox:ox + half] = cv2.resize(imgs[i], (half, half), interpolation=cv2.INTER_AREA)
        if len(boxes[i]):
            bs.append(boxes[i] * (half / INPUT) + np.array([ox, oy, ox, oy], np.float32))
    return out, (np.concatenate(bs) if bs else np.zeros((0, 4), np.float32))


def targets(boxes):
    """Per cell: assigned box (x0 y0 x1 y1) or none. A cell is positive when its centre lies in
    the central 60 % of a box, or it holds the box centre; ties go to the smallest box."""
    tgt = np.zeros((GRID * GRID, 4), np.float32)
    pos = np.zeros(GRID * GRID, bool)
    best = np.full(GRID * GRID, np.inf)
    g = (np.arange(GRID) + 0.5) * STRIDE
    for x0, y0, x1, y1 in boxes:
        w, h = x1 - x0, y1 - y0
        cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
        inx = np.abs(g - cx) <= max(0.3 * w, STRIDE * 0.5)
        iny = np.abs(g - cy) <= max(0.3 * h, STRIDE * 0.5)
        inx &= (g > x0) & (g < x1)
        iny &= (g > y0) & (g < y1)
        cells = (np.where(iny)[0][:, None] * GRID + np.where(inx)[0][None, :]).ravel()
        ci = min(int(cy // STRIDE), GRID - 1) * GRID + min(int(cx // STRIDE), GRID - 1)
        cells = np.unique(np.append(cells, ci))
        area = w * h
        sel = cells[area < best[cells]]
        best[sel] = area
        tgt[sel] = [x0, y0, x1, y1]
        pos[sel] = True
    return tgt, pos


def decode(box_raw):
    """ltrb raw (B,4,G,G) -> boxes (B,G*G,4) x0 y0 x1 y1 in input pixels."""
    d = F.softplus(box_raw) * STRIDE
    g = (torch.arange(GRID, dtype=torch.float32) + 0.5) * STRIDE
    gy, gx = torch.meshgrid(g, g, indexing="ij")
    x0 = gx - d[:, 0]
    y0 = gy - d[:, 1]
    x1 = gx + d[:, 2]
    y1 = gy + d[:, 3]
    return torch.stack([x0, y0, x1, y1], -1).reshape(d.shape[0], -1, 4)


def giou(a, b):
    ix0, iy0 = torch.max(a[:, 0], b[:, 0]), torch.max(a[:, 1], b[:, 1])
    ix1, iy1 = torch.min(a[:, 2], b[:, 2]), torch.min(a[:, 3], b[:, 3])
    inter = (ix1 - ix0).clamp(0) * (iy1 - iy0).clamp(0)
    aa = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    ab = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = aa + ab - inter + 1e-9
    iou = inter / union
    cx0, cy0 = torch.min(a[:, 0], b[:, 0]), torch.min(a[:, 1], b[:, 1])
    cx1, cy1 = torch.max(a[:, 2], b[:, 2]), torch.max(a[:, 3], b[:, 3])
    hull = (cx1 - cx0) * (cy1 - cy0) + 1e-9
    return iou - (hull - union) / hull, iou


def nms(boxes, scores, thr=0.5):
    order = np.argsort(-scores)
    keep = []
    while len(order):
        i = order[0]
        keep.append(i)
        if len(order) == 1:
            break
        r = order[1:]
        ix0 = np.maximum(boxes[i, 0], boxes[r, 0]); iy0 = np.maximum(boxes[i, 1], boxes[r, 1])
        ix1 = np.minimum(boxes[i, 2], boxes[r, 2]); iy1 = np.minimum(boxes[i, 3], boxes[r, 3])
        inter = np.clip(ix1 - ix0, 0, None) * np.clip(iy1 - iy0, 0, None)
        a = (boxes[i, 2] - boxes[i, 0]) * (boxes[i, 3] - boxes[i, 1])
        b = (boxes[r, 2] - boxes[r, 0]) * (boxes[r, 3] - boxes[r, 1])
        order = r[inter / (a + b - inter + 1e-9) < thr]
    return keep


def iou_matrix(a, b):
    ix0 = np.maximum(a[:, None, 0], b[None, :, 0]); iy0 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix1 = np.minimum(a[:, None, 2], b[None, :, 2]); iy1 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix1 - ix0, 0, None) * np.clip(iy1 - iy0, 0, None)
    aa = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1]); ab = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / (aa[:, None] + ab[None, :] - inter + 1e-9)


def evaluate(net, imgs, gts, conf=0.001):
    """AP50 (all-point interpolation), and P/R/F1 at the best-F1 score threshold."""
    net.eval()
    records, n_gt = [], 0
    with torch.no_grad():
        for i in range(0, len(imgs), 16):
            x = to_tensor(imgs[i:i + 16])
            box_raw, logit = net(x)
            boxes = decode(box_raw).numpy()
            scores = torch.sigmoid(logit).reshape(len(x), -1).numpy()
            for k in range(len(x)):
                gt = gts[i + k]
                n_gt += len(gt)
                m = scores[k] > conf
                b, s = boxes[k][m], scores[k][m]
                keep = nms(b, s, 0.5)[:300]
                b, s = b[keep], s[keep]
                matched = np.zeros(len(gt), bool)
                if len(gt) and len(b):
                    ious = iou_matrix(b, gt)
                for j in np.argsort(-s):
                    tp = False
                    if len(gt):
                        cand = np.where((ious[j] >= 0.5) & ~matched)[0]
                        if len(cand):
                            matched[cand[np.argmax(ious[j][cand])]] = True
                            tp = True
                    records.append((s[j], tp))
    net.train()
    if not records or n_gt == 0:
        return dict(ap50=0.0, precision=0.0, recall=0.0, f1=0.0, threshold=0.5)
    records.sort(key=lambda r: -r[0])
    tp = np.cumsum([r[1] for r in records])
    fp = np.cumsum([not r[1] for r in records])
    recall = tp / n_gt
    precision = tp / np.maximum(tp + fp, 1)
    mrec = np.concatenate([[0], recall, [1]])
    mpre = np.concatenate([[1], precision, [0]])
    for i in range(len(mpre) - 2, -1, -1):
        mpre[i] = max(mpre[i], mpre[i + 1])
    idx = np.where(mrec[1:] != mrec[:-1])[0]
    ap = float(np.sum((mrec[idx + 1] - mrec[idx]) * mpre[idx + 1]))
    f1 = 2 * precision * recall / np.maximum(precision + recall, 1e-9)
    b = int(np.argmax(f1))
    return dict(ap50=ap, precision=float(precision[b]), recall=float(recall[b]), f1=float(f1[b]),
                threshold=float(records[b][0]))


def to_tensor(imgs):
    x = np.stack(imgs).astype(np.float32) / 255.0
    return torch.from_numpy(x[..., ::-1].copy()).permute(0, 3, 1, 2).contiguous()  # BGR -> RGB, NCHW


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--data", nargs="+", default=["../shared/data/applebbch81"],
                    help="one or more YOLO data sets (images/, labels/); each is split by photo on its own")
    ap.add_argument("--out", default="data/models")
    ap.add_argument("--minutes", type=float, default=75.0, help="training time budget")
    ap.add_argument("--epochs", type=int, default=30, help="planned epochs (cosine schedule)")
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--lr", type=float, default=0.004)
    ap.add_argument("--val-fraction", type=float, default=0.15)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--limit", type=int, default=0, help="use only this many crops per split (smoke test)")
    ap.add_argument("--input", type=int, default=416, help="training input side (multiple of 32)")
    ap.add_argument("--init", default="", help="start from this exported applenet ONNX (fine-tuning) instead of from scratch")
    ap.add_argument("--warmup-epochs", type=float, default=1.0)
    ap.add_argument("--domain-augment", action="store_true",
                    help="augmentation aimed at other orchards and cameras (wider scale + aspect, white balance, blur, noise)")
    ap.add_argument("--head-stride", type=int, default=16, choices=(8, 16),
                    help="stride of the one detection head: 16 (stages 1-3) or 8 (a second top-down fusion, "
                         "for apples under 32 px; --init from a stride-16 export takes the shared layers)")
    ap.add_argument("--mosaic", type=float, default=0.0,
                    help="probability that a training image is a 2x2 mosaic of four crops at half scale "
                         "(more, smaller apples per image and unseen neighbours at the seams)")
    ap.add_argument("--export-size", type=int, default=384,
                    help="input side of the exported ONNX (the net is fully convolutional; 384 keeps the 416 "
                         "validation AP50 at 0.7x the compute)")
    args = ap.parse_args()
    global INPUT, GRID, STRIDE
    STRIDE = args.head_stride
    INPUT, GRID = args.input, args.input // STRIDE
    torch.set_num_threads(args.threads)
    torch.manual_seed(args.seed)
    rng = random.Random(args.seed)
    os.makedirs(args.out, exist_ok=True)

    tr_imgs, tr_boxes, val_sets, val_photos, val_by_set = [], [], {}, [], {}
    n_train = n_val = 0
    for data in args.data:
        key = os.path.basename(os.path.normpath(data))
        train_names, val_names, photos = load_split(data, args.val_fraction, args.seed)
        if args.limit:
            train_names, val_names = train_names[:args.limit], val_names[:args.limit]
        print(f"{key}: train {len(train_names)} crops, val {len(val_names)} crops from {len(photos)} photos", flush=True)
        ti, tb = load_set(data, train_names)
        tr_imgs += ti; tr_boxes += tb
        val_sets[key] = load_set(data, val_names)
        val_photos += photos; val_by_set[key] = photos
        n_train += len(train_names); n_val += len(val_names)
    va_imgs = [im for ims, _ in val_sets.values() for im in ims]

    def evaluate_all(net):
        """Per data set, and their mean AP50 (which picks the best epoch: no set dominates by size)."""
        per = {k: evaluate(net, ims, bxs) for k, (ims, bxs) in val_sets.items()}
        m = dict(per[next(iter(per))]) if len(per) == 1 else dict(ap50=float(np.mean([v["ap50"] for v in per.values()])))
        if len(per) > 1:
            m["sets"] = per
        return m

    net = AppleNet(STRIDE)
    if args.init:
        init_from_onnx(net, args.init, tr_imgs)
        m0 = evaluate_all(net)
        print(json.dumps(dict(m0, epoch=0)), flush=True)
    opt = torch.optim.AdamW(net.parameters(), lr=args.lr, weight_decay=5e-4)
    steps_per_epoch = math.ceil(len(tr_imgs) / args.batch)
    total = steps_per_epoch * args.epochs
    warm = max(1, int(args.warmup_epochs * steps_per_epoch))
    start = time.time()

    # Cosine over whichever budget runs out first, steps or minutes, so a slower machine still
    # anneals to the end instead of being cut off at a high learning rate.
    def progress(step):
        return min(1.0, max(step / total, (time.time() - start) / 60 / args.minutes))

    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: min(1.0, (s + 1) / warm) * (0.02 + 0.98 * 0.5 * (1 + math.cos(math.pi * progress(s)))))
    step = 0
    best = dict(ap50=-1)
    history = []
    if args.init:
        best = dict(m0, epoch=0)
        torch.save(net.state_dict(), os.path.join(args.out, "applenet_best.pt"))
    for epoch in range(args.epochs):
        order = list(range(len(tr_imgs)))
        rng.shuffle(order)
        t0, loss_sum = time.time(), 0.0
        for bi in range(steps_per_epoch):
            idx = order[bi * args.batch:(bi + 1) * args.batch]
            ims, tg, ps = [], [], []
            for i in idx:
                src, sb = tr_imgs[i], tr_boxes[i]
                if args.mosaic > 0 and rng.random() < args.mosaic:
                    src, sb = mosaic(tr_imgs, tr_boxes, [i] + [rng.randrange(len(tr_imgs)) for _ in range(3)])
                im, b = augment(src, sb, rng, args.domain_augment)
                t, p = targets(b)
                ims.append(im); tg.append(t); ps.append(p)
            x = to_tensor(ims)
            tgt = torch.from_numpy(np.stack(tg)).reshape(-1, 4)
            pos = torch.from_numpy(np.stack(ps)).reshape(-1)
            box_raw, logit = net(x)
            pred = decode(box_raw).reshape(-1, 4)
            logit = logit.reshape(-1)
            score_t = torch.zeros_like(logit)
            n_pos = max(int(pos.sum()), 1)
            if pos.any():
                g, iou = giou(pred[pos], tgt[pos])
                box_loss = (1 - g).sum() / n_pos
                score_t[pos] = iou.detach().clamp(0.05)
            else:
                box_loss = pred.sum() * 0
            # IoU-aware score with a focal weight on the negatives (quality focal loss, gamma 2).
            p = torch.sigmoid(logit)
            w = (p - score_t).abs().pow(2.0)
            cls_loss = (F.binary_cross_entropy_with_logits(logit, score_t, reduction="none") * w).sum() / n_pos
            loss = cls_loss + 2.0 * box_loss
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 10.0)
            opt.step()
            sched.step()
            step += 1
            loss_sum += float(loss)
        m = evaluate_all(net)
        m.update(epoch=epoch + 1, loss=loss_sum / steps_per_epoch, epoch_s=time.time() - t0)
        history.append(m)
        print(json.dumps(m), flush=True)
        if m["ap50"] > best["ap50"]:
            best = dict(m)
            torch.save(net.state_dict(), os.path.join(args.out, "applenet_best.pt"))
        if progress(step) >= 1.0:
            print(f"schedule finished after epoch {epoch + 1}", flush=True)
            break

    net.load_state_dict(torch.load(os.path.join(args.out, "applenet_best.pt")))
    net.eval()
    onnx_path = os.path.join(args.out, "applenet.onnx")
    size = args.export_size
    raw = RawHead(net).eval()  # eval() on the wrapper: export restores the wrapper's mode afterwards
    export_raw(raw, onnx_path)
    diff = check_opencv(raw, onnx_path, [(size, size), (448, 448), (640, 640), (size, 640)])
    print(f"exported {onnx_path} (fcos layout, any input size): OpenCV/torch max difference {diff:.2e}", flush=True)
    meta = dict(input_size=size, train_input_size=INPUT, stride=STRIDE, layout="fcos", classes=["apple"], input="RGB, 0..1, letterbox 114",
                val_photos=val_photos, val_photos_by_set=val_by_set, n_train=n_train, n_val=n_val, best=best,
                history=history, args=vars(args), opencv_torch_max_diff=diff,
                train_minutes=(time.time() - start) / 60)
    prev_path = os.path.join(os.path.dirname(args.init), "applenet.train.json") if args.init else ""
    if prev_path and os.path.exists(prev_path):  # fine-tuning: keep the record of the stage before
        prev = json.load(open(prev_path))
        meta["previous_stage"] = {k: prev[k] for k in ("args", "best", "history", "train_minutes", "train_input_size") if k in prev}
    json.dump(meta, open(os.path.join(args.out, "applenet.train.json"), "w"), indent=1)
    os.remove(os.path.join(args.out, "applenet_best.pt"))


if __name__ == "__main__":
    main()
