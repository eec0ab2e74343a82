#!/usr/bin/python3
"""accuracy_protocol.py: the development protocol of the accuracy issue, one table.

Builds, from a whole TUM RGB-D sequence (fr1_xyz, 798 frames), the development
variants of its frames 0..LAST (default 499): the whole range, three
200-frame windows, every 2nd / 3rd / 4th frame, and a copy with gait-like
motion blur on 40 % of the colour frames. Runs `slam_server --dataset` (the
shipped configuration unless --config) and `slam_eval` on each, and prints
ATE RMSE, rotational and translational RPE per frame, frames without a pose,
keyframes and the frame rate, beside the Open3D dense-odometry anchor
(--anchor, cached in the work folder) and the Endres et al. estimate of
../shared/data/reference_trajectories where it covers the frames.

Frames after LAST are never read (the held-out frames of the protocol):
the variants hold only the lines and files of frames 0..LAST, and LAST above
499 is refused unless --acceptance says that this is the acceptance run.

  /usr/bin/python3 tests/benchmarks/accuracy_protocol.py --sequence DIR \\
      [--build build] [--work build/accuracy_protocol] [--config FILE] \\
      [--variants all|NAME,...] [--anchor] [--last N] [--json OUT.json]

Needs Debian's python3-numpy and python3-opencv (the blurred copy) and, with
--anchor, python3-open3d and python3-scipy; run with /usr/bin/python3.
"""
import argparse
import json
import os
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.abspath(os.path.join(HERE, "..", ".."))
SHARED = os.path.abspath(os.path.join(REPO, "..", "shared"))
HELD_OUT_FIRST = 500
BLUR_PERIOD = 15          # frames per step of the gait at 30 Hz (2 steps/s)
BLUR_SHARE = 0.4          # share of each step's frames that are blurred
BLUR_LENGTH_PX = (6, 16)  # blur length range, mostly along the image's vertical (trunk bounce)


def read_list(path):
    with open(path) as f:
        return [line.rstrip("\n") for line in f if line.strip() and not line.startswith("#")]


def stamp(line):
    return float(line.split()[0])


def variant_specs(last):
    n = last + 1
    specs = {
        "0-%d" % last: dict(first=0, last=last, stride=1, blur=False),
        "0-199": dict(first=0, last=199, stride=1, blur=False),
        "150-349": dict(first=150, last=349, stride=1, blur=False),
        "300-499": dict(first=300, last=499, stride=1, blur=False),
        "stride2": dict(first=0, last=last, stride=2, blur=False),
        "stride3": dict(first=0, last=last, stride=3, blur=False),
        "stride4": dict(first=0, last=last, stride=4, blur=False),
        "blur40": dict(first=0, last=last, stride=1, blur=True),
    }
    return {k: v for k, v in specs.items() if v["last"] < n}


def blur_kernel(length, angle_deg):
    import numpy as np
    import cv2
    size = int(length) | 1
    kernel = np.zeros((size, size), np.float32)
    kernel[size // 2, :] = 1.0
    rot = cv2.getRotationMatrix2D((size / 2 - 0.5, size / 2 - 0.5), angle_deg, 1.0)
    kernel = cv2.warpAffine(kernel, rot, (size, size))
    return kernel / max(kernel.sum(), 1e-6)


def make_variant(sequence, out, spec):
    """A TUM folder of the selected frames: rgb/depth lists, symlinked images, ground truth."""
    if os.path.exists(os.path.join(out, "rgb.txt")):
        return
    rgb = read_list(os.path.join(sequence, "rgb.txt"))
    depth = read_list(os.path.join(sequence, "depth.txt"))
    gt = read_list(os.path.join(sequence, "groundtruth.txt"))
    chosen = rgb[spec["first"]:spec["last"] + 1:spec["stride"]]
    lo, hi = stamp(chosen[0]), stamp(chosen[-1])
    # The depth frames a colour frame can pair with (within 20 ms), ground truth over the frames.
    depth_kept = [d for d in depth if lo - 0.02 <= stamp(d) <= hi + 0.02]
    gt_kept = [g for g in gt if lo - 0.05 <= stamp(g) <= hi + 0.05]
    for sub in ("rgb", "depth"):
        os.makedirs(os.path.join(out, sub), exist_ok=True)
    rng = __import__("random").Random(11)
    for index, line in enumerate(chosen):
        name = line.split()[1]
        src, dst = os.path.join(sequence, name), os.path.join(out, name)
        blurred = spec["blur"] and (index % BLUR_PERIOD) < BLUR_SHARE * BLUR_PERIOD
        if blurred:
            import cv2
            image = cv2.imread(src, cv2.IMREAD_UNCHANGED)
            kernel = blur_kernel(rng.uniform(*BLUR_LENGTH_PX), 90 + rng.uniform(-30, 30))
            cv2.imwrite(dst, cv2.filter2D(image, -1, kernel, borderType=cv2.BORDER_REFLECT))
        elif not os.path.exists(dst):
            os.symlink(src, dst)
    for line in depth_kept:
        name = line.split()[1]
        dst = os.path.join(out, name)
        if not os.path.exists(dst):
            os.symlink(os.path.join(sequence, name), dst)
    header = "# %s: frames %d..%d every %d of %s%s\n" % (
        os.path.basename(out), spec["first"], spec["last"], spec["stride"], sequence,
        ", gait-like blur on %d %% of the colour frames" % (BLUR_SHARE * 100) if spec["blur"] else "")
    for fname, lines in (("depth.txt", depth_kept), ("groundtruth.txt", gt_kept), ("rgb.txt", chosen)):
        with open(os.path.join(out, fname), "w") as f:
            f.write(header + "# timestamp ...\n# \n" + "\n".join(lines) + "\n")


def evaluate(build, gt, estimate, json_out):
    subprocess.run([os.path.join(build, "bin", "slam_eval"), "-g", gt, "-e", estimate,
                    "--json", json_out], check=True, stdout=subprocess.DEVNULL)
    with open(json_out) as f:
        return json.load(f)


def run_slam(build, folder, run_dir, config):
    os.makedirs(run_dir, exist_ok=True)
    trajectory = os.path.join(run_dir, "trajectory.txt")
    command = [os.path.join(build, "bin", "slam_server"), "--dataset", folder,
               "--trajectory", trajectory, "--log-level", "warn"]
    if config:
        command += ["--config", config]
    started = time.monotonic()
    result = subprocess.run(command, capture_output=True, text=True)
    seconds = time.monotonic() - started
    with open(os.path.join(run_dir, "slam_server.log"), "w") as f:
        f.write(result.stdout + result.stderr)
    if result.returncode != 0:
        sys.exit("accuracy_protocol: slam_server failed on %s (see %s/slam_server.log)" % (folder, run_dir))
    return trajectory, seconds, result.stdout + result.stderr


def summary_counter(log, key):
    """A 'key N' or 'key: N' figure from slam_server's end-of-run summary, or None."""
    import re
    match = re.search(r"\b%s[:=]?\s+(\d+)" % re.escape(key), log)
    return int(match.group(1)) if match else None


def row_of(e):
    ate = e["ate"]["rmse_m"] * 1000
    rpe = e["rpe_per_frame"]
    return ate, rpe["rot_rmse_deg"], rpe["trans_rmse_m"] * 1000


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--sequence", required=True, help="the whole TUM sequence folder (fr1_xyz)")
    parser.add_argument("--build", default=os.path.join(REPO, "build"))
    parser.add_argument("--work", default=None, help="variants and runs (default BUILD/accuracy_protocol)")
    parser.add_argument("--config", default=None, help="slam_server YAML (default: the shipped one)")
    parser.add_argument("--variants", default="all", help="comma-separated names, or all")
    parser.add_argument("--anchor", action="store_true", help="also the Open3D anchor (slow: ~3 frames/s)")
    parser.add_argument("--last", type=int, default=HELD_OUT_FIRST - 1, help="last frame used (default 499)")
    parser.add_argument("--acceptance", action="store_true", help="allow frames after 499 (acceptance only)")
    parser.add_argument("--json", default=None, help="also write the table as JSON")
    args = parser.parse_args()

    if args.last >= HELD_OUT_FIRST and not args.acceptance:
        sys.exit("accuracy_protocol: frames %d.. are held out; --last %d needs --acceptance" %
                 (HELD_OUT_FIRST, args.last))
    for name in ("rgb.txt", "depth.txt", "groundtruth.txt"):
        if not os.path.exists(os.path.join(args.sequence, name)):
            sys.exit("accuracy_protocol: %s has no %s (a TUM RGB-D folder is needed)" % (args.sequence, name))
    if len(read_list(os.path.join(args.sequence, "rgb.txt"))) <= args.last:
        sys.exit("accuracy_protocol: %s has fewer than %d frames" % (args.sequence, args.last + 1))
    for tool in ("slam_server", "slam_eval"):
        if not os.access(os.path.join(args.build, "bin", tool), os.X_OK):
            sys.exit("accuracy_protocol: %s/bin/%s missing (build first)" % (args.build, tool))
    work = args.work or os.path.join(args.build, "accuracy_protocol")
    specs = variant_specs(args.last)
    names = list(specs) if args.variants == "all" else args.variants.split(",")
    unknown = [n for n in names if n not in specs]
    if unknown:
        sys.exit("accuracy_protocol: unknown variant(s) %s; known: %s" % (unknown, ", ".join(specs)))
    endres = os.path.join(SHARED, "data", "reference_trajectories", "freiburg1_xyz-rgbdslam.txt")
    sequence = os.path.abspath(args.sequence)
    base = os.path.basename(sequence.rstrip("/"))

    rows = []
    for name in names:
        folder = os.path.join(work, "data", "%s_%s" % (base, name))
        print("accuracy_protocol: %s: preparing %s" % (name, folder), file=sys.stderr, flush=True)
        make_variant(sequence, folder, specs[name])
        frames = len(read_list(os.path.join(folder, "rgb.txt")))
        run_dir = os.path.join(work, "runs", name)
        print("accuracy_protocol: %s: slam_server on %d frames" % (name, frames), file=sys.stderr, flush=True)
        trajectory, seconds, log = run_slam(args.build, folder, run_dir, args.config)
        gt = os.path.join(folder, "groundtruth.txt")
        e = evaluate(args.build, gt, trajectory, os.path.join(run_dir, "eval.json"))
        poses = len(read_list(trajectory))
        row = dict(variant=name, frames=frames, poses=poses, seconds=round(seconds, 1))
        row["ate_mm"], row["rpe_rot_deg"], row["rpe_trans_mm"] = row_of(e)
        row["keyframes"] = summary_counter(log, "keyframes")
        if os.path.exists(endres) and specs[name]["stride"] == 1:
            row["endres"] = row_of(evaluate(args.build, gt, endres, os.path.join(run_dir, "endres.json")))
        if args.anchor:
            anchor = os.path.join(work, "anchor", name + ".txt")
            if not os.path.exists(anchor):
                os.makedirs(os.path.dirname(anchor), exist_ok=True)
                print("accuracy_protocol: %s: Open3D anchor" % name, file=sys.stderr, flush=True)
                subprocess.run(["/usr/bin/python3", os.path.join(SHARED, "tools", "open3d_odometry.py"),
                                folder, anchor + ".part"], check=True)
                os.replace(anchor + ".part", anchor)
            row["open3d"] = row_of(evaluate(args.build, gt, anchor, os.path.join(run_dir, "open3d.json")))
        rows.append(row)
        print("accuracy_protocol: %s: ATE %.2f mm, rot. RPE %.3f deg, trans. RPE %.2f mm, %d/%d poses" %
              (name, row["ate_mm"], row["rpe_rot_deg"], row["rpe_trans_mm"], poses, frames),
              file=sys.stderr, flush=True)

    def triple(v):
        return "%.1f mm / %.3f° / %.2f mm" % v if v else "—"
    print("| variant | frames | poses | ATE RMSE | rot. RPE / frame | trans. RPE / frame | frames/s "
          "| Endres (ATE / rot / trans) | Open3D (ATE / rot / trans) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print("| %s | %d | %d | %.2f mm | %.3f° | %.2f mm | %.0f | %s | %s |" % (
            r["variant"], r["frames"], r["poses"], r["ate_mm"], r["rpe_rot_deg"], r["rpe_trans_mm"],
            r["frames"] / max(r["seconds"], 1e-3), triple(r.get("endres")), triple(r.get("open3d"))))
    blurred = next((r for r in rows if r["variant"] == "blur40"), None)
    whole = next((r for r in rows if r["variant"] == "0-%d" % args.last), None)
    if blurred and whole:
        print("\nblur40 / unblurred ATE: %.3f" % (blurred["ate_mm"] / whole["ate_mm"]))
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    lost = [r["variant"] for r in rows if r["poses"] != r["frames"]]
    if lost:
        print("accuracy_protocol: frames without a pose in: %s" % ", ".join(lost), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
