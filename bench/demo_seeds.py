"""The paper's experiment over many seeds: ``sotnav demo --seeds K`` with its figures summarized.

Each seed walks the paper's 2 m three times with the same drift: open loop, closed loop with
the vision localizer, closed loop with the motion capture; each ends with the ball released
over the shelf. Prints the per-seed table, then ``name=value`` lines: final error with vision
(mean, max, seeds within 1 cm), open loop (mean), localization error (mean over the seeds over
every frame and over the trusted ones, max), confident failures, rate, and the number of seeds
whose ball rests on the shelf in each run. With ``--sim mujoco`` (the physics plant, as
``sotnav demo --sim mujoco``) the names start with ``demo_mujoco_`` and the falls, the measured
ZMP margin and the physics' real-time factor are added.

Run: ``.venv/bin/python bench/demo_seeds.py [--seeds 20] [--sim kinematic|mujoco] [--out DIR]``
(a folder holding seed records of the same parameters is resumed: ``sotnav demo`` runs of
seed ranges into separate folders can be merged by copying their ``seeds/`` records into one).
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

# Run as a script, this folder comes first on sys.path and bench/walking.py would shadow the
# ``walking`` package: put the repository root there instead.
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE]
sys.path.insert(0, str(_HERE.parent))

from sotnav.experiments.demo import record_path, run_demo  # noqa: E402
from sotnav.experiments.paper import DemoParameters  # noqa: E402

RUN_KEYS = ("final_error_m", "open_loop_final_error_m", "mocap_closed_loop_final_error_m")
BALL_KEYS = (
    ("ball_on_shelf", "vision"),
    ("open_loop_ball_on_shelf", "open_loop"),
    ("mocap_ball_on_shelf", "mocap"),
)


def parameters(sim: str) -> DemoParameters:
    """The demo's parameters on the plant ``sim`` (as ``sotnav demo --sim``)."""
    params = DemoParameters()
    if sim == "mujoco":
        from sotnav.experiments.physics_walk import PhysicsSetup

        params = replace(params, physics=PhysicsSetup.for_robot(params.robot))
    return params


def print_table(rows: list[dict]) -> None:
    print(
        f"{'seed':>4} {'vision [cm]':>11} {'open [cm]':>9} {'mocap [cm]':>10} "
        f"{'loc mean [cm]':>13} {'trusted':>7} {'ball v/o/m':>10}"
    )
    for row in rows:
        balls = "".join("y" if row[key] else "n" for key, _ in BALL_KEYS)
        errors = " ".join(
            f"{100 * row[key]:>{w}.2f}" for key, w in zip(RUN_KEYS, (11, 9, 10), strict=True)
        )
        share = row["localization_trusted_frames"] / max(row["localization_frames"], 1)
        print(
            f"{row['seed']:>4} {errors} {100 * row['localization_mean_error_m']:>13.2f} "
            f"{100 * share:>6.1f}% {balls:>10}"
        )


def print_figures(rows: list[dict], prefix: str) -> None:
    final = np.array([r["final_error_m"] for r in rows])
    opened = np.array([r["open_loop_final_error_m"] for r in rows])
    trusted = [r["localization_trusted_mean_error_m"] for r in rows]
    trusted = np.array([np.nan if t is None else t for t in trusted])
    located = np.mean([r["localization_mean_error_m"] for r in rows])
    failures = sum(r["localization_confident_failures"] for r in rows)
    figures = {
        "seeds": f"{len(rows)}",
        "final_error_mean_m": f"{final.mean():.6f}",
        "final_error_max_m": f"{final.max():.6f}",
        "final_error_within_1cm": f"{int((final <= 0.01).sum())}/{len(rows)}",
        "open_loop_final_error_mean_m": f"{opened.mean():.6f}",
        "localization_mean_error_m": f"{located:.6f}",
        "localization_trusted_mean_error_m": f"{np.nanmean(trusted):.6f}",
        "localization_max_error_m": f"{max(r['localization_max_error_m'] for r in rows):.6f}",
        "localization_confident_failures": f"{failures}",
        "localization_rate_hz": f"{np.median([r['localization_rate_hz'] for r in rows]):.1f}",
    }
    for key, label in BALL_KEYS:
        figures[f"ball_on_shelf_{label}"] = f"{sum(bool(r[key]) for r in rows)}/{len(rows)}"
    if rows and rows[0].get("sim") == "mujoco":
        falls = sum(bool(r[k]) for r in rows for k in ("fell", "open_loop_fell", "mocap_fell"))
        margins = [
            r[k]
            for r in rows
            for k in (
                "zmp_margin_measured_min_m",
                "open_loop_zmp_margin_measured_min_m",
                "mocap_zmp_margin_measured_min_m",
            )
            if r[k] is not None
        ]
        figures["falls"] = f"{falls}/{3 * len(rows)}"
        figures["zmp_margin_measured_min_m"] = f"{min(margins):.6f}"
        factors = [r["physics_real_time_factor"] for r in rows]
        figures["physics_real_time_factor_min"] = f"{min(factors):.1f}"
    for name, value in figures.items():
        print(f"{prefix}{name}={value}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=20)
    parser.add_argument("--sim", choices=("kinematic", "mujoco"), default="kinematic")
    parser.add_argument("--out", type=Path, default=None, help="default out/bench/demo[_mujoco]")
    args = parser.parse_args()
    suffix = "" if args.sim == "kinematic" else "_mujoco"
    out = args.out or Path(f"out/bench/demo{suffix}")
    seeds = list(range(args.seeds))
    run_demo(parameters(args.sim), out, seeds, resume=True, playback=False)
    rows = [json.loads(record_path(out, s).read_text())["metrics"] for s in seeds]
    print_table(rows)
    print_figures(rows, f"demo{suffix}_")


if __name__ == "__main__":
    main()
