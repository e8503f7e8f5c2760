"""``sotnav map``: build a prior map from a KITTI-layout stereo sequence (SLAM or known poses)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


def parse_scale(text: str) -> float:
    """Parse an image scale factor in (0, 1]."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"--scale must be a number in (0, 1], got {text!r}")
    return value


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "map",
        help="build a prior map from a KITTI stereo sequence",
        description="Build a localization map from the rectified stereo pairs of a KITTI "
        "odometry folder (calib.txt, image_l/ or image_0/, image_r/ or image_1/). Without "
        "--use-poses the poses come from stereo SLAM (visual odometry, keyframes, local bundle "
        "adjustment) and the world frame is the first selected frame's camera frame.",
    )
    parser.add_argument("--kitti", type=Path, required=True, help="KITTI sequence folder")
    parser.add_argument(
        "--frames", default=":", help="frames as a Python slice START:STOP[:STEP] (default all)"
    )
    parser.add_argument(
        "--use-poses", action="store_true", help="use poses.txt instead of SLAM for the poses"
    )
    parser.add_argument(
        "--scale", type=parse_scale, default=1.0, help="image scale factor in (0, 1] (default 1)"
    )
    parser.add_argument("-o", "--output", type=Path, required=True, help="map file to write")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from localization.kitti import KittiSequence, parse_frame_slice
    from localization.map_io import save_map
    from localization.mapping import build_map_from_poses
    from localization.presets import kitti_params, kitti_slam_params
    from localization.slam import build_map_by_slam

    sequence = KittiSequence.open(args.kitti)
    frames = parse_frame_slice(args.frames, sequence.frame_ids)
    stereo = sequence.stereo.scaled(args.scale) if args.scale != 1.0 else sequence.stereo
    if not args.output.parent.is_dir():
        raise FileNotFoundError(f"output folder {args.output.parent} does not exist")
    start = time.perf_counter()
    with tqdm(total=len(frames), desc="map", unit="frame", file=sys.stderr) as bar:
        if args.use_poses:
            mapping, _ = kitti_params(args.scale)
            posed = ((i, *sequence.resized_pair(i, stereo), sequence.pose(i)) for i in frames)
            prior_map = build_map_from_poses(posed, stereo, mapping, lambda _: bar.update())
        else:
            pairs = ((i, *sequence.resized_pair(i, stereo)) for i in frames)
            slam = build_map_by_slam(
                pairs, stereo, kitti_slam_params(args.scale), progress=lambda _: bar.update()
            )
            prior_map = slam.prior_map
    elapsed = time.perf_counter() - start
    save_map(prior_map, args.output)
    print(
        f"wrote {args.output}: {prior_map.num_keyframes} keyframes, {prior_map.num_points} "
        f"points, {stereo.width}x{stereo.height} px, built in {elapsed:.1f} s"
    )
    if not args.use_poses and sequence.poses is not None:
        truth = sequence.poses[slam.frame_ids]
        aligned = truth[0] @ slam.poses  # SLAM world = first frame's camera
        error = np.linalg.norm(aligned[:, :3, 3] - truth[:, :3, 3], axis=1)
        print(
            f"SLAM trajectory vs poses.txt (first pose aligned): median {np.median(error):.3f} m, "
            f"max {error.max():.3f} m over {len(error)} frames"
        )
    return 0
