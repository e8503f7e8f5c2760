"""Nothing lost: every writer is atomic, interrupted ``sotnav demo`` / ``sotnav map`` keep outputs.

A crash in the middle of a write is simulated by making ``os.fsync`` (called after the data is
written, before the rename) or the write callback raise; the earlier file must be intact and no
temporary file may be left. The demo is interrupted by a fake experiment whose ``run_seed``
raises at a chosen seed (the real pipeline is covered by the other tests of
tests/sotnav/experiments); ``sotnav map`` by a map builder that raises after a few frames.
"""

from __future__ import annotations

import json
import os
import re
from dataclasses import replace
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
from bad_input_helpers import hrp2, small_map
from data_paths import kitti_subset

import sotnav.experiments.demo as demo_module
from localization import map_io
from localization.map_io import load_map, map_to_bytes, save_map
from sotnav.cli import main
from sotnav.cli.localize import write_text_atomic
from sotnav.core.fileio import write_atomically
from sotnav.experiments.demo import read_record, record_path, run_demo
from sotnav.experiments.errors import DemoStateError
from sotnav.experiments.mapping_run import MapError, RoomMap, load_or_build_room_map
from sotnav.experiments.paper import DemoParameters
from sotnav.experiments.report import write_metrics
from sotnav.playback import Recording, load_run, save_run
from sotnav.world import load_world
from walking.footstep_plan import FootstepPlan
from walking.parameters import WalkingParameters
from walking.pattern.generator import generate_walk
from walking.timing import LoopTiming

REPO = Path(__file__).resolve().parents[3]
OLD = b"the earlier, complete content\n"


class Crash(RuntimeError):
    """The simulated crash."""


def _crash(*_args, **_kwargs):
    raise Crash("simulated crash before the rename")


def _only(folder: Path, *names: str) -> None:
    """``folder`` holds exactly ``names`` (no temporary file left)."""
    assert sorted(p.name for p in folder.iterdir()) == sorted(names)


def _short_walk():
    poses = np.array([[0, 0.095, 0], [0, -0.095, 0], [0.2, 0.095, 0], [0.2, -0.095, 0]])
    plan = FootstepPlan.from_poses(["left", "right", "left", "right"], poses)
    return generate_walk(plan, WalkingParameters())


def _recording() -> Recording:
    robot = hrp2()
    qs = np.tile(robot.half_sitting(), (2, 1))
    return Recording(robot.model, robot.visual_model, [0.0, 0.1], qs, robot_name="hrp2")


#: name -> (file name, writer(path)). Each must replace the file atomically.
WRITERS = {
    "write_atomically": ("out.bin", lambda p: write_atomically(p, lambda s: s.write(b"new"))),
    "save_map": ("room.map", lambda p: save_map(small_map(), p)),
    "trajectory": ("trajectory.npz", lambda p: _short_walk().save(p)),
    "metrics": ("metrics.json", lambda p: write_metrics({"final_error_m": 0.01}, p)),
    "localize_poses": ("poses.txt", lambda p: write_text_atomic(p, "1 0 0 0\n")),
}


@pytest.mark.parametrize("name", list(WRITERS))
@pytest.mark.parametrize("where", ["fsync", "replace"])
def test_crash_mid_write_keeps_the_earlier_file(name, where, tmp_path, monkeypatch) -> None:
    file_name, writer = WRITERS[name]
    target = tmp_path / file_name
    target.write_bytes(OLD)
    monkeypatch.setattr(os, where, _crash)
    with pytest.raises(Crash):
        writer(target)
    monkeypatch.undo()
    assert target.read_bytes() == OLD
    _only(tmp_path, file_name)
    writer(target)  # without the crash the new content replaces it
    assert target.read_bytes() != OLD
    _only(tmp_path, file_name)


def test_interrupt_inside_the_write_callback_keeps_the_earlier_file(tmp_path) -> None:
    target = tmp_path / "out.bin"
    target.write_bytes(OLD)

    def half_then_interrupt(stream):
        stream.write(b"half of the new")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomically(target, half_then_interrupt)
    assert target.read_bytes() == OLD
    _only(tmp_path, "out.bin")


def test_written_files_get_the_usual_permissions(tmp_path) -> None:
    mask = os.umask(0o022)
    try:
        path = write_atomically(tmp_path / "a.txt", lambda s: s.write(b"x"))
        save_map(small_map(), tmp_path / "b.map")
    finally:
        os.umask(mask)
    assert path.stat().st_mode & 0o777 == 0o644
    assert (tmp_path / "b.map").stat().st_mode & 0o777 == 0o644


def test_run_directory_survives_a_crash_while_saving_a_new_run(tmp_path, monkeypatch) -> None:
    run = tmp_path / "run"
    save_run(run, _recording())
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    monkeypatch.setattr(os, "fsync", _crash)
    with pytest.raises(Crash):
        save_run(run, _recording())
    monkeypatch.undo()
    assert {p.name: p.read_bytes() for p in run.iterdir()} == before
    assert load_run(run).n_samples == 2


#: Raw writes allowed only inside the atomic writers themselves.
_RAW_WRITE = re.compile(
    r"\.write_text\(|\.write_bytes\(|savefig\(path|open\([^)]*[\"']w|savetxt\((?!stream)"
)
_ATOMIC_IMPLEMENTATIONS = {"sot/fileio.py", "robots/hrp2/generate.py"}
#: The writers audited: maps, trajectories, run outputs and transport statistics.
_AUDITED = ("sot", "sotnav/cli", "sotnav/playback", "sotnav/experiments", "sotnav/world",
            "sotnav/transport", "walking", "localization", "robots")  # fmt: skip
_NOT_AUDITED: set[str] = set()


def test_no_writer_bypasses_the_atomic_write() -> None:
    offenders = []
    for package in _AUDITED:
        for path in sorted((REPO / package).rglob("*.py")):
            relative = path.relative_to(REPO).as_posix()
            if relative in _ATOMIC_IMPLEMENTATIONS | _NOT_AUDITED:
                continue
            for number, line in enumerate(path.read_text().splitlines(), start=1):
                if _RAW_WRITE.search(line) and not line.lstrip().startswith("#"):
                    offenders.append(f"{relative}:{number}: {line.strip()}")
    text = (REPO / "localization" / "map_io.py").read_text()
    assert "write_atomically(" in text  # the map writer goes through sotnav.core.fileio
    assert not offenders, "non-atomic writes:\n" + "\n".join(offenders)


# --------------------------------------------------------------------------------------------
# the map cache of the demo


def _map_error() -> MapError:
    return MapError(
        0.01, 0.02, 0.01, 0.01, 0.02, small_map().num_points, 2, 2, 1.0, None, "known_poses"
    )


def test_interrupted_mapping_run_caches_nothing_then_rebuilds(tmp_path, monkeypatch) -> None:
    import sotnav.experiments.mapping_run as mapping_run

    world = load_world("paper_room")
    params = DemoParameters.quick().mapping_run

    def interrupted(*_args, **_kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(mapping_run, "build_room_map", interrupted)
    with pytest.raises(KeyboardInterrupt):
        load_or_build_room_map(world, params, tmp_path)
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(mapping_run, "build_room_map", lambda *a: (small_map(), _map_error()))
    first = load_or_build_room_map(world, params, tmp_path)
    assert not first.cached and load_map(first.path).num_points == small_map().num_points
    again = load_or_build_room_map(world, params, tmp_path)
    assert again.cached and again.error == _map_error()
    assert sorted(p.suffix for p in tmp_path.iterdir()) == [".json", ".map"]


# --------------------------------------------------------------------------------------------
# sotnav demo: per-seed records, interruption, resume


class FakeExperiment:
    """Stands in for PaperExperiment: ``run_seed`` returns a token or raises at ``fail_at``."""

    fail_at: ClassVar[int | None] = None
    failure: ClassVar[type[BaseException]] = KeyboardInterrupt
    calls: ClassVar[list[int]] = []

    def __init__(self, world, room_map, params) -> None:
        self.walk = None

    def run_seed(self, seed, progress=None):
        FakeExperiment.calls.append(seed)
        if seed == FakeExperiment.fail_at:
            raise FakeExperiment.failure()
        return seed


def _fake_metrics(outcome, walk, latency_budget_s):
    return {
        "seed": outcome,
        "final_error_m": 0.001 * (outcome + 1),
        "open_loop_final_error_m": 0.3,
        "mocap_closed_loop_final_error_m": 0.005,
        "localization_mean_error_m": 0.02,
        "localization_max_error_m": 0.04,
        "localization_rate_hz": 50.0,
        "localization_large_error_frames": 0,
        "ball_on_shelf": True,
        "open_loop_ball_on_shelf": False,
        "mocap_ball_on_shelf": True,
    }


def _fake_figures(experiment, outcome, folder, playback):
    names = ["localization.png", "errors.png"] + (["playback.html"] if playback else [])
    for name in names:
        write_atomically(folder / name, lambda s, n=name: s.write(f"{n} of {outcome}".encode()))
    return names


@pytest.fixture()
def fake_demo(monkeypatch):
    """run_demo with a fake map, experiment, metrics and figures (the orchestration is real)."""
    room_map = RoomMap(small_map(), _map_error(), True, Path("fake.map"))
    monkeypatch.setattr(demo_module, "load_or_build_room_map", lambda *a, **k: room_map)
    monkeypatch.setattr(demo_module, "PaperExperiment", FakeExperiment)
    monkeypatch.setattr(demo_module, "seed_metrics", _fake_metrics)
    monkeypatch.setattr(demo_module, "_write_figures", _fake_figures)
    FakeExperiment.fail_at, FakeExperiment.failure = None, KeyboardInterrupt
    FakeExperiment.calls = []
    return FakeExperiment


PARAMS = DemoParameters.quick()


def _temporaries(folder: Path) -> list[Path]:
    return [p for p in folder.rglob("*") if p.name.endswith(".tmp")]


def _previous_outputs(out: Path) -> dict[str, bytes]:
    run_demo(PARAMS, out, [7], show_progress=False)
    return {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}


def test_interrupted_demo_keeps_earlier_outputs_and_says_what_it_left(fake_demo, tmp_path):
    out = tmp_path / "demo"
    before = _previous_outputs(out)
    assert set(before) == {
        "metrics.json",
        "localization.png",
        "errors.png",
        "playback.html",
        "run.json",
    }
    fake_demo.fail_at = 2
    messages: list[str] = []
    with pytest.raises(KeyboardInterrupt):
        run_demo(PARAMS, out, [0, 1, 2, 3], show_progress=False, log=messages.append)
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
    assert _temporaries(out) == []
    assert read_record(record_path(out, 0), demo_module.run_key(PARAMS, load_world(PARAMS.world)))
    assert record_path(out, 1).is_file() and not record_path(out, 2).exists()
    (message,) = [m for m in messages if "interrupted" in m]
    assert "seeds [0, 1] are done" in message and "seeds [2, 3] are left" in message
    assert "--resume" in message and "unchanged" in message


def test_resume_skips_the_seeds_done_with_the_same_parameters(fake_demo, tmp_path):
    out = tmp_path / "demo"
    fake_demo.fail_at = 2
    with pytest.raises(KeyboardInterrupt):
        run_demo(PARAMS, out, [0, 1, 2, 3], show_progress=False, log=lambda _: None)
    fake_demo.fail_at, fake_demo.calls = None, []
    output = run_demo(PARAMS, out, [0, 1, 2, 3], show_progress=False, resume=True)
    assert fake_demo.calls == [2, 3] and output.resumed == [0, 1]
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["seeds"]["seeds"] == [0, 1, 2, 3]
    assert metrics["seeds"]["final_error_m"] == pytest.approx([0.001, 0.002, 0.003, 0.004])
    assert (out / "localization.png").read_bytes() == b"localization.png of 0"
    assert _temporaries(out) == []


def test_resume_reruns_seeds_made_with_other_parameters(fake_demo, tmp_path):
    out = tmp_path / "demo"
    run_demo(PARAMS, out, [0, 1], show_progress=False)
    fake_demo.calls = []
    other = replace(PARAMS, timing=LoopTiming(localizer_rate_hz=10.0))
    output = run_demo(other, out, [0, 1], show_progress=False, resume=True)
    assert fake_demo.calls == [0, 1] and output.resumed == []


def test_resume_reruns_the_first_seed_when_its_figures_are_gone(fake_demo, tmp_path):
    out = tmp_path / "demo"
    run_demo(PARAMS, out, [0, 1], show_progress=False, playback=False)
    fake_demo.calls = []
    run_demo(PARAMS, out, [0, 1], show_progress=False, playback=True, resume=True)
    assert fake_demo.calls == [0]  # playback.html was never staged for seed 0
    assert (out / "playback.html").read_bytes() == b"playback.html of 0"


def test_a_corrupt_record_stops_resume_but_not_a_fresh_run(fake_demo, tmp_path):
    out = tmp_path / "demo"
    run_demo(PARAMS, out, [0, 1], show_progress=False)
    record_path(out, 1).write_text("{ half a record")
    with pytest.raises(DemoStateError, match="delete it"):
        run_demo(PARAMS, out, [0, 1], show_progress=False, resume=True)
    fake_demo.calls = []
    run_demo(PARAMS, out, [0, 1], show_progress=False)
    assert fake_demo.calls == [0, 1]
    assert read_record(record_path(out, 1), demo_module.run_key(PARAMS, load_world(PARAMS.world)))


def test_a_failing_seed_is_reported_and_raised(fake_demo, tmp_path):
    fake_demo.fail_at, fake_demo.failure = 1, RuntimeError
    messages: list[str] = []
    with pytest.raises(RuntimeError):
        run_demo(PARAMS, tmp_path, [0, 1], show_progress=False, log=messages.append)
    assert any("stopped at seed 1" in m and "--resume" in m for m in messages)


def test_cli_demo_interrupted_exits_130_then_resumes(fake_demo, tmp_path, capsys):
    out = tmp_path / "demo"
    argv = ["demo", "--quick", "--seeds", "3", "--out", str(out), "--no-playback"]
    fake_demo.fail_at = 1
    assert main(argv) == 130
    err = capsys.readouterr().err
    assert "seeds [1, 2] are left" in err and "sotnav demo: interrupted" in err
    assert "Traceback" not in err
    fake_demo.fail_at, fake_demo.calls = None, []
    assert main([*argv, "--resume"]) == 0
    assert fake_demo.calls == [1, 2]
    captured = capsys.readouterr()
    assert "resumed seeds [0]" in captured.err
    assert f"wrote {out / 'metrics.json'}" in captured.out


# --------------------------------------------------------------------------------------------
# sotnav map keeps the previous map until the new one is complete


def _map_argv(output: Path) -> list[str]:
    kitti = str(kitti_subset())
    return ["map", "--kitti", kitti, "--frames", "0:6", "--use-poses", "--scale", "0.261", "-o",
            str(output)]  # fmt: skip


@pytest.mark.parametrize("failure", [KeyboardInterrupt, map_io.MapFormatError])
def test_interrupted_map_keeps_the_previous_map(failure, tmp_path, monkeypatch, capsys):
    import localization.mapping as mapping

    output = tmp_path / "room.map"
    previous = map_to_bytes(small_map())
    output.write_bytes(previous)
    frames_seen = []

    def builder(posed, stereo, params, progress):
        for frame in posed:
            frames_seen.append(frame[0])
            progress(frame[0])
            if len(frames_seen) == 2:
                raise failure("simulated failure after two frames")
        raise AssertionError("the builder should have stopped")

    monkeypatch.setattr(mapping, "build_map_from_poses", builder)
    code = main(_map_argv(output))
    assert code == (130 if failure is KeyboardInterrupt else 2)
    assert frames_seen == [0, 1]
    assert output.read_bytes() == previous
    _only(tmp_path, "room.map")
    err = capsys.readouterr().err
    assert "Traceback" not in err
    if failure is KeyboardInterrupt:
        assert "the previous map is kept" in err


def test_completed_map_replaces_the_previous_one(tmp_path, monkeypatch, capsys):
    import localization.mapping as mapping

    output = tmp_path / "room.map"
    output.write_bytes(b"an old map")
    monkeypatch.setattr(mapping, "build_map_from_poses", lambda *a: small_map())
    assert main(_map_argv(output)) == 0
    assert load_map(output).num_points == small_map().num_points
    _only(tmp_path, "room.map")
    assert f"wrote {output}" in capsys.readouterr().out
