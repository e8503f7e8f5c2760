"""Write ``docs/results.md`` from the benchmarks' own output (what ``make bench`` runs last).

Every benchmark prints its figures; its last lines are ``name=value`` figures, each a ratio
against a peer measured in the same run or an absolute figure with its unit in the name.
``make bench`` saves each benchmark's output in ``out/bench/logs/<name>.log``; this script reads
them and writes one page: when and where it was measured, a table of every ``name=value``
figure, and each benchmark's whole output. The README's results table is filled from the same
figures between the markers ``<!-- results:begin -->`` and ``<!-- results:end -->``.

Run: ``python bench/_results.py [LOG_DIR] [--out docs/results.md] [--readme README.md]``.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import re
import sys
from pathlib import Path

FIGURE = re.compile(r"^([a-z][a-z0-9_]*)=(\S+)$")
BEGIN, END = "<!-- results:begin -->", "<!-- results:end -->"

#: README rows: (label, the paper's figure, figure names joined by " / ", format).
README_ROWS: tuple[tuple[str, str, tuple[str, ...], str], ...] = (
    (
        "final error, closed loop with vision (mean / max / seeds within 1 cm)",
        "±2 cm",
        ("demo_final_error_mean_m", "demo_final_error_max_m", "demo_final_error_within_1cm"),
        "cm",
    ),
    (
        "the same in physics (MuJoCo), and the walks that fell",
        "",
        (
            "demo_mujoco_final_error_mean_m",
            "demo_mujoco_final_error_max_m",
            "demo_mujoco_final_error_within_1cm",
            "demo_mujoco_falls",
        ),
        "cm",
    ),
    (
        "final error, open loop (mean)",
        "> 1 m over 2.5 m",
        ("demo_open_loop_final_error_mean_m",),
        "cm",
    ),
    (
        "ball on the shelf: vision / open loop / motion capture",
        "yes",
        ("demo_ball_on_shelf_vision", "demo_ball_on_shelf_open_loop", "demo_ball_on_shelf_mocap"),
        "",
    ),
    (
        "localization error, every frame incl. untrusted (mean / max)",
        "0.2 m mean",
        ("demo_localization_mean_error_m", "demo_localization_max_error_m"),
        "cm",
    ),
    ("localization rate (CPU time, one core)", "16 Hz", ("demo_localization_rate_hz",), "Hz"),
    (
        "IK tick time over pink's, same run (median / p99 ratio; HRP-2)",
        "",
        ("ik_tick_ratio_vs_pink", "ik_tick_p99_ratio_vs_pink"),
        "ratio",
    ),
    ("walking stack tick p99", "", ("walking_tick_p99_us",), "us"),
    (
        "KITTI robustness cases: trusted frames off by > max(10 cm, 3σ) (sotnav / ORB)",
        "",
        ("confident_failures", "orb_confident_failures"),
        "",
    ),
    (
        "localizer rate against OpenCV ORB (KITTI, 320 px)",
        "",
        ("loc_rate_ratio_vs_opencv_orb",),
        "ratio",
    ),
    ("runs surviving every injected fault", "", ("faults_survived",), ""),
)


def read_logs(folder: Path) -> dict[str, tuple[str, dict[str, str]]]:
    """``benchmark -> (output, figures)`` of every ``*.log`` in ``folder``, sorted by name."""
    logs = {}
    for path in sorted(folder.glob("*.log")):
        text = path.read_text(encoding="utf-8", errors="replace")
        figures = {}
        for line in text.splitlines():
            match = FIGURE.match(line.strip())
            if match:
                figures[match.group(1)] = match.group(2)
        logs[path.stem] = (text, figures)
    return logs


def machine() -> str:
    """One line on where the figures were measured."""
    import numpy

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores, {platform.system()} {platform.release()}, "
        f"Python {platform.python_version()}, numpy {numpy.__version__}"
    )


def benchmarks() -> list[str]:
    """Names of the benchmarks ``make bench`` runs (``bench/[!_]*.py``)."""
    return sorted(path.stem for path in Path(__file__).parent.glob("[!_]*.py"))


def page(logs: dict[str, tuple[str, dict[str, str]]], when: str) -> str:
    """The Markdown of ``docs/results.md``."""
    lines = [
        "# Measured results",
        "",
        f"Written by `make bench` on {when}, on {machine()}. Every figure below is printed by",
        "the benchmark named beside it; ratios compare with a peer measured in the same run.",
        "The machine is shared, so timings move from one run to the next: rerun `make bench` to",
        "measure on yours.",
    ]
    missing = [name for name in benchmarks() if name not in logs]
    if missing:
        lines += [
            "",
            "Not in this run (no output log): "
            + ", ".join(f"`bench/{name}.py`" for name in missing)
            + ".",
        ]
    lines += ["", "| benchmark | figure | value |", "|---|---|---|"]
    for name, (_, figures) in logs.items():
        for key, value in figures.items():
            lines.append(f"| `bench/{name}.py` | `{key}` | {value} |")
    for name, (text, _) in logs.items():
        if text.strip():  # a helper module of the benchmarks (bench/_kitti_cases.py) prints nothing
            lines += ["", f"## `bench/{name}.py`", "", "```text", text.rstrip(), "```"]
    return "\n".join(lines) + "\n"


def _format(value: str, kind: str) -> str:
    try:
        number = float(value)
    except ValueError:
        return value
    if kind == "cm":
        return f"{number * 100:.2f} cm"
    if kind == "Hz":
        return f"{number:.0f} Hz"
    if kind == "us":
        return f"{number:.0f} µs"
    return f"{number:.2f}" if kind == "ratio" else value


def readme_table(logs: dict[str, tuple[str, dict[str, str]]]) -> str:
    """The README's paper-vs-sotnav table (rows whose figures are absent are left out)."""
    figures: dict[str, str] = {}
    for _, found in logs.values():
        figures.update(found)
    rows = ["| | paper | sotnav |", "|---|---|---|"]
    for label, paper, keys, kind in README_ROWS:
        if all(key in figures for key in keys):
            value = " / ".join(_format(figures[key], kind) for key in keys)
            rows.append(f"| {label} | {paper or '–'} | {value} |")
    return "\n".join(rows)


def update_readme(readme: Path, table: str) -> bool:
    """Replace the text between the README's result markers; False if it has none."""
    text = readme.read_text(encoding="utf-8")
    if BEGIN not in text or END not in text:
        return False
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    readme.write_text(f"{head}{BEGIN}\n{table}\n{END}{tail}", encoding="utf-8")
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("logs", type=Path, nargs="?", default=Path("out/bench/logs"))
    parser.add_argument("--out", type=Path, default=Path("docs/results.md"))
    parser.add_argument("--readme", type=Path, default=Path("README.md"))
    args = parser.parse_args(argv)
    logs = read_logs(args.logs)
    if not logs:
        print(f"no benchmark logs in {args.logs}; run `make bench`", file=sys.stderr)
        return 2
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(page(logs, when), encoding="utf-8")
    print(f"wrote {args.out} ({sum(len(f) for _, f in logs.values())} figures)")
    if update_readme(args.readme, readme_table(logs)):
        print(f"updated the results table of {args.readme}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
