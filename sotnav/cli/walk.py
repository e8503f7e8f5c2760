"""``sotnav walk``: plan, generate and walk to a goal with HRP-2, then write the outputs."""

from __future__ import annotations

import argparse
from pathlib import Path


def parse_pose(text: str) -> tuple[float, float, float]:
    """Parse ``X,Y,YAW`` ([m], [m], [rad])."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or not all(abs(v) < 1e6 for v in values):
        raise argparse.ArgumentTypeError(
            f"expected X,Y,YAW as three finite numbers ([m], [m], [rad]), got {text!r}"
        )
    return values  # type: ignore[return-value]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "walk",
        help="walk HRP-2 to a goal through the stack (kinematic simulation at 200 Hz)",
        description="Plan footsteps on the paper's floor, generate the ZMP preview-control "
        "pattern and walk it through the stack; write trajectory.npz and walk.html.",
    )
    parser.add_argument("--goal", type=parse_pose, default=None, help="goal X,Y,YAW [m,m,rad]")
    parser.add_argument("--out", type=Path, default=Path("out/walk"), help="output directory")
    parser.add_argument("--backend", default="auto", help="HQP backend (default: auto)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from sotnav.experiments.walk import run_walk, write_walk_outputs

    result = run_walk(args.goal, backend=args.backend)
    for path in write_walk_outputs(result, args.out):
        print(f"wrote {path}")
    for key, value in result.summary().items():
        print(f"{key:>32} = {value:.6g}")
    return 0
