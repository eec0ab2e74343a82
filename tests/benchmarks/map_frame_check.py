#!/usr/bin/env python3
"""How well a trajectory's map frame is gravity-aligned.

Usage: map_frame_check.py GROUNDTRUTH.txt TRAJECTORY.txt [--height H]

The ground truth's world must have z up against gravity (TUM's motion
capture frame; the synthetic scenes' world). The trajectory holds the camera
in the map frame (slam_server's output). Prints:
  - up (alignment): the angle between the map's z and the ground truth's z
    through the rigid alignment of the evaluation (Horn / Umeyama on the
    associated positions, no scale), as slam_eval aligns for the ATE;
  - up (rotations): the same angle from the mean of R_gt R_est^T over the
    frames (independent of the positions);
  - the camera's mean height in the map frame (straight from the file), and
    with --height its difference from H.
"""
import argparse
import sys

import numpy as np


def load(path):
    rows = [l.split() for l in open(path) if l.strip() and not l.startswith("#")]
    return np.array([[float(x) for x in r] for r in rows])


def quat_to_matrix(q):
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def angle_deg(a, b):
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("groundtruth")
    parser.add_argument("trajectory")
    parser.add_argument("--height", type=float, help="the camera's expected height in the map (m)")
    parser.add_argument("--max-dt", type=float, default=0.02, help="association window (s)")
    args = parser.parse_args()
    gt, est = load(args.groundtruth), load(args.trajectory)
    if len(gt) == 0 or len(est) == 0:
        sys.exit("map_frame_check: empty trajectory")
    pairs = []
    for row in est:
        i = np.argmin(np.abs(gt[:, 0] - row[0]))
        if abs(gt[i, 0] - row[0]) <= args.max_dt:
            pairs.append((gt[i], row))
    if len(pairs) < 3:
        sys.exit("map_frame_check: fewer than 3 poses associate with the ground truth")
    P = np.array([e[1:4] for _, e in pairs])
    Q = np.array([g[1:4] for g, _ in pairs])
    # Rigid alignment est -> gt (Umeyama without scale).
    mp, mq = P.mean(0), Q.mean(0)
    U, _, Vt = np.linalg.svd((Q - mq).T @ (P - mp))
    D = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
    R_align = U @ D @ Vt
    up_alignment = angle_deg(R_align @ [0, 0, 1.0], [0, 0, 1.0])
    M = sum(quat_to_matrix(g[4:8]) @ quat_to_matrix(e[4:8]).T for g, e in pairs)
    U, _, Vt = np.linalg.svd(M)
    R_rot = U @ np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))]) @ Vt
    up_rotations = angle_deg(R_rot @ [0, 0, 1.0], [0, 0, 1.0])
    height = float(np.mean(est[:, 3]))
    print("poses %d, associated %d" % (len(est), len(pairs)))
    print("up (alignment): %.3f deg" % up_alignment)
    print("up (rotations): %.3f deg" % up_rotations)
    line = "camera height in the map: mean %.4f m (min %.4f, max %.4f)" % (height, est[:, 3].min(), est[:, 3].max())
    if args.height is not None:
        line += ", %+.1f mm from %.3f m" % ((height - args.height) * 1e3, args.height)
    print(line)


if __name__ == "__main__":
    main()
