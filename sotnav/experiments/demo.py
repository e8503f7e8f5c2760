"""``sotnav demo`` as a function: map (cached), seeds, metrics, figures, playback page."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sotnav.experiments.mapping_run import load_or_build_room_map
from sotnav.experiments.metrics import demo_metrics
from sotnav.experiments.paper import RUNS, DemoParameters, PaperExperiment, SeedOutcome
from sotnav.experiments.report import (
    comparison_table,
    plot_errors,
    plot_localization,
    write_metrics,
    write_playback,
)
from sotnav.world import load_world


@dataclass(frozen=True)
class DemoOutput:
    """What a demo run produced.

    Attributes:
        metrics: The content of ``metrics.json``.
        outcomes: The outcome of every seed.
        files: The files written.
        table: The paper-vs-sotnav comparison table.
    """

    metrics: dict[str, Any]
    outcomes: list[SeedOutcome]
    files: list[Path]
    table: str


def run_demo(
    params: DemoParameters,
    out_dir: Path,
    seeds: Sequence[int],
    cache_dir: Path | None = None,
    show_progress: bool = True,
    playback: bool = True,
) -> DemoOutput:
    """Run the experiment on ``seeds`` (the first one gives the headline figures and plots).

    Raises:
        ValueError: If ``seeds`` is empty.
    """
    from tqdm import tqdm

    if not seeds:
        raise ValueError("run_demo needs at least one seed (--seeds >= 1)")
    start = time.perf_counter()
    world = load_world(params.world)

    def say(text: str) -> None:
        print(text, file=sys.stderr)

    with tqdm(
        total=1, desc="mapping run", unit="frame", file=sys.stderr, disable=not show_progress
    ) as bar:

        def on_frame(done: int, total: int) -> None:
            bar.total = total
            bar.n = done
            bar.refresh()

        room_map = load_or_build_room_map(world, params.mapping_run, cache_dir, on_frame, say)
        if room_map.cached:
            bar.set_postfix_str(f"cached {room_map.path.name}")
    experiment = PaperExperiment(world, room_map, params)
    outcomes: list[SeedOutcome] = []
    with tqdm(
        total=len(seeds) * len(RUNS),
        desc="walks",
        unit="walk",
        file=sys.stderr,
        disable=not show_progress,
    ) as bar:
        for seed in seeds:

            def on_run(name: str, seed: int = seed) -> None:
                bar.set_postfix_str(f"seed {seed} {name}")
                bar.update(1)

            outcomes.append(experiment.run_seed(int(seed), on_run))
    metrics = demo_metrics(
        outcomes,
        experiment.walk,
        room_map.error,
        room_map.cached,
        params.latency_budget_s,
        time.perf_counter() - start,
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [
        plot_localization(outcomes[0], out_dir / "localization.png"),
        plot_errors(outcomes[0], out_dir / "errors.png"),
    ]
    if playback:
        files.append(write_playback(experiment, outcomes[0], out_dir / "playback.html"))
    metrics["wall_s"] = time.perf_counter() - start
    files.insert(0, write_metrics(metrics, out_dir / "metrics.json"))
    return DemoOutput(metrics, outcomes, files, comparison_table(metrics))
