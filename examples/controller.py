#!/usr/bin/env python3
"""A robot controller's loop with Pomona from Python: one Pipeline, frames in, the next target out.

    PYTHONPATH=build/python examples/controller.py [--config FILE.yaml]
        [--hand-eye FILE --gripper-pose tx ty tz qx qy qz qw] FRAME_DIR...

Prints per frame the next target as "id x y z" in metres: the arm's base frame when a hand-eye
result is given, else the camera frame ("none" when nothing is reachable). The picked fruit is
marked so that the next frame offers the one after it (the same lines as examples/controller.cpp).
"""
import argparse
import sys

import pomona


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("frames", nargs="+", help="RGB-D frame directories (or organized PCDs)")
    ap.add_argument("--config", help="pipeline config YAML (pomona config --dump)")
    ap.add_argument("--hand-eye", help="hand-eye result YAML (pomona calibrate handeye)")
    ap.add_argument("--gripper-pose", nargs=7, type=float, metavar="V",
                    help="T_base_gripper at capture: tx ty tz qx qy qz qw (metres; quaternion x y z w)")
    a = ap.parse_args()
    try:
        config = pomona.PipelineConfig.load(a.config) if a.config else pomona.PipelineConfig()
        if a.hand_eye:
            config.hand_eye_file = a.hand_eye
        pipeline = pomona.Pipeline(config)
        pose = pomona.pose_from_xyz_quaternion(a.gripper_pose) if a.gripper_pose else None
        for path in a.frames:
            frame = pomona.read_frame(path)
            scene = pipeline.process(frame["color"], frame["depth"], frame["K"], pose=pose,
                                     depth_scale=frame["depth_scale"])
            if not scene["targets"]:
                print(f"{path}: none")
                continue
            nxt = scene["targets"][0]
            x, y, z = nxt["position_m"]
            print(f"{path}: {nxt['fruit_id']} {x:.4f} {y:.4f} {z:.4f}")
            pipeline.mark_picked(nxt["fruit_id"])
    except pomona.Error as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
