"""Run ``sotnav`` in a process whose output phase waits for a signal (SIGINT tests).

Usage::

    python output_phase_hook.py MODULE:FUNCTION MARKER [--fake-demo] -- SOTNAV ARGS...

``MODULE.FUNCTION`` (e.g. ``sotnav.experiments.walk:write_html``) is wrapped: the first call
creates the file MARKER, then sleeps (at most 120 s) before the real call, so the test can
deliver a real SIGINT between two writes of the output set. ``-`` as MODULE:FUNCTION installs
no hook. ``--fake-demo`` replaces the demo's map, experiment, metrics and figures by fast fakes
(the orchestration of ``run_demo`` stays real), as
tests/sotnav/experiments/test_nothing_lost.py does.
"""

from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path


def _install_hook(target: str, marker: Path) -> None:
    module_name, name = target.split(":")
    module = importlib.import_module(module_name)
    original = getattr(module, name)

    def waiting(*args, **kwargs):
        marker.write_text("output phase\n")
        time.sleep(120.0)  # a SIGINT raises KeyboardInterrupt here
        return original(*args, **kwargs)

    setattr(module, name, waiting)


class FakeExperiment:
    """Stands in for PaperExperiment: ``run_seed`` returns the seed."""

    def __init__(self, world, room_map, params) -> None:
        self.walk = None

    def run_seed(self, seed, progress=None):
        return seed


def _fake_metrics(outcome, walk, latency_budget_s):
    return {
        "seed": outcome,
        "final_error_m": 0.001 * (outcome + 1),
        "open_loop_final_error_m": 0.3,
        "mocap_closed_loop_final_error_m": 0.005,
        "localization_mean_error_m": 0.02,
        "ball_on_shelf": True,
        "open_loop_ball_on_shelf": False,
        "mocap_ball_on_shelf": True,
    }


def _fake_figures(experiment, outcome, folder, playback):
    from sotnav.core.fileio import write_bytes_atomically

    names = ["localization.png", "errors.png"] + (["playback.html"] if playback else [])
    for name in names:
        write_bytes_atomically(folder / name, f"{name} of seed {outcome}".encode())
    return names


def _install_fake_demo() -> None:
    import sotnav.experiments.demo as demo
    from sotnav.experiments.mapping_run import MapError, RoomMap

    error = MapError(0.01, 0.02, 0.01, 0.01, 0.02, 40, 2, 2, 1.0, None, "known_poses")
    room_map = RoomMap(None, error, True, Path("fake.map"))
    demo.load_or_build_room_map = lambda *a, **k: room_map
    demo.PaperExperiment = FakeExperiment
    demo.seed_metrics = _fake_metrics
    demo._write_figures = _fake_figures


def main(argv: list[str]) -> int:
    split = argv.index("--")
    options, sotnav_args = argv[:split], argv[split + 1 :]
    target, marker = options[0], Path(options[1])
    if "--fake-demo" in options[2:]:
        _install_fake_demo()
    if target != "-":
        _install_hook(target, marker)
    from sotnav.cli import main as sotnav_main

    return sotnav_main(sotnav_args)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
