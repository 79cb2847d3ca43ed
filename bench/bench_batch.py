#!/usr/bin/env python3
"""Batch analysis throughput and memory (issue 11), on the `pomona` program itself.

  bench/bench_batch.py [--pomona build/apps/pomona] [--frames 20] [--repeats 3] [--memory 100,1000]

Makes --frames synthetic frames (`pomona synth --seed 1..N`), then runs
`pomona analyze DIR --quiet --out ... --csv ... --report ...` pinned to one core with
--jobs 1 and on both cores with --jobs 2, alternating, --repeats times each. It reports the
median wall time of the whole process and the batch's own time (the summary line's "in X s":
detectors made and every input analysed, without the process start-up), and their 1-core /
2-core ratios, for N frames and for 5N (the frames repeated through symbolic links, so each is
read and analysed again). Then the peak RSS (os.wait4's ru_maxrss) of --jobs 2 runs over 100
and 1,000 inputs (links to the same frames), writing the JSON, CSV and report.
"""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time


def run(cmd, cpus=None):
    """Runs cmd; returns (wall seconds, batch seconds from the summary line, peak RSS in MiB)."""
    if cpus is not None:
        cmd = ["taskset", "-c", cpus] + cmd
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    out = proc.stdout.read().decode()
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.monotonic() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode not in (0, 1):
        sys.exit("bench_batch: %s failed:\n%s" % (" ".join(cmd), out))
    m = re.search(r"failed in ([0-9.]+) s", out)
    if not m:
        sys.exit("bench_batch: no summary line in:\n" + out)
    return wall, float(m.group(1)), usage.ru_maxrss / 1024.0


def linked(src_frames, n, root):
    """A directory of n inputs: links to src_frames, round robin."""
    d = os.path.join(root, "links%d" % n)
    os.makedirs(d, exist_ok=True)
    for i in range(n):
        os.symlink(src_frames[i % len(src_frames)], os.path.join(d, "f%05d" % i))
    return d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--pomona", default="build/apps/pomona")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--memory", default="100,1000")
    a = ap.parse_args()
    root = tempfile.mkdtemp(prefix="pomona_bench_batch_")
    frames = []
    for i in range(1, a.frames + 1):
        f = os.path.join(root, "frames", "f%03d" % i)
        subprocess.run([a.pomona, "synth", "--seed", str(i), "--out", f], check=True, stdout=subprocess.DEVNULL)
        frames.append(f)
    outs = lambda tag: ["--out", os.path.join(root, tag + ".json"), "--csv", os.path.join(root, tag + ".csv"),
                        "--report", os.path.join(root, tag + ".html")]
    print("| inputs | 1 core, --jobs 1: wall / batch s | 2 cores, --jobs 2: wall / batch s | ratio wall | ratio batch |")
    print("| --- | --- | --- | --- | --- |")
    for n in (a.frames, 5 * a.frames):
        d = os.path.join(root, "frames") if n == a.frames else linked(frames, n, root)
        one, two = [], []
        for _ in range(a.repeats):
            one.append(run([a.pomona, "analyze", d, "--quiet", "--jobs", "1"] + outs("one"), cpus="0"))
            two.append(run([a.pomona, "analyze", d, "--quiet", "--jobs", "2"] + outs("two")))
        if open(os.path.join(root, "one.json")).read() != open(os.path.join(root, "two.json")).read():
            sys.exit("bench_batch: 1 and 2 jobs gave different results")
        w1, b1 = statistics.median(r[0] for r in one), statistics.median(r[1] for r in one)
        w2, b2 = statistics.median(r[0] for r in two), statistics.median(r[1] for r in two)
        print("| %d | %.2f / %.2f | %.2f / %.2f | %.2fx | %.2fx |" % (n, w1, b1, w2, b2, w1 / w2, b1 / b2))
    print()
    print("| inputs (--jobs 2) | peak RSS, MiB | wall s |")
    print("| --- | --- | --- |")
    for n in [int(x) for x in a.memory.split(",") if x]:
        d = linked(frames, n, root) if n != 5 * a.frames else os.path.join(root, "links%d" % n)
        wall, _, rss = run([a.pomona, "analyze", d, "--quiet", "--jobs", "2"] + outs("mem"))
        print("| %d | %.1f | %.1f |" % (n, rss, wall))
    print("\n(scratch: %s)" % root)


if __name__ == "__main__":
    main()
