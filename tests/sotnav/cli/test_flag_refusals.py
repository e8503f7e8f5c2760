"""Every flag of `sotnav walk`, `sotnav demo` and `sotnav node` works or is refused.

Table-driven: each entry is a command line whose flag cannot apply (or whose value is out of
range), the exit code must be 2 and the last stderr line must name the flag and what it needs.
Every case fails before any long computation (no planning, no map, no zenoh session).
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import dataclass

import pytest

from sotnav.cli import main


@dataclass(frozen=True)
class FlagCase:
    """A refused command line: arguments (``{tmp}``, ``{dead_pid}``, ``{foreign}`` filled in)
    and the substrings of the message."""

    name: str
    argv: str
    message: tuple[str, ...]


def _c(name: str, argv: str, *message: str) -> FlagCase:
    return FlagCase(name, argv, message)


FLAG_CASES: tuple[FlagCase, ...] = (
    # walk: the drift flags need --drift
    _c("walk-seed-without-drift", "walk --seed 3", "--seed needs --drift"),
    _c("walk-seeds-without-drift", "walk --seeds 3", "--seeds needs --drift"),
    _c("walk-seed-0-without-drift", "walk --seed 0", "--seed needs --drift"),
    _c("walk-seeds-0-without-drift", "walk --seeds 0", "--seeds needs --drift"),
    _c("walk-ik-without-drift", "walk --ik", "--ik needs --drift"),
    _c("walk-sensor-without-drift", "walk --sensor none", "--sensor needs --drift"),
    _c("walk-com-mode-without-drift", "walk --com-mode lipm", "--com-mode needs --drift"),
    _c("walk-seed-and-seeds", "walk --drift --seed 1 --seeds 3", "--seeds", "--seed", "exclude"),
    _c("walk-sensor-in-a-sweep", "walk --drift --sensor none", "--sensor needs --seed"),
    _c(
        "walk-drift-backend-without-ik",
        "walk --drift --seed 0 --backend quadprog",
        "--backend",
        "needs --ik",
    ),
    _c("walk-max-steps-zero", "walk --max-steps 0", "--max-steps", ">= 1"),
    _c(
        "walk-goal-beyond-max-steps",
        "walk --goal 100,0,0 --out {tmp}/w",
        "100.0 m away",
        "more than --max-steps 200",
        "--max-steps 1388",
    ),
    _c(
        "walk-plan-beyond-max-steps",
        "walk --max-steps 30 --out {tmp}/w",
        "the plan to the goal is 2.0 m long: 32 steps",
        "--max-steps 30",
    ),
    _c(
        "walk-drift-goal-beyond-max-steps",
        "walk --drift --seed 0 --goal 30,0,0 --max-steps 50 --out {tmp}/d",
        "more than --max-steps 50",
    ),
    _c("walk-out-foreign-folder", "walk --out {foreign}", "sotnav did not write", "thesis.tex"),
    _c(
        "walk-goal-too-close-to-an-obstacle",
        "walk --goal 0.4,0,0 --out {tmp}/w",
        "obstacle 'box_right'",
        "x 0.55..0.85 m",
        "in orange",
    ),
    _c("walk-goal-yaw-in-degrees", "walk --goal 1,1,90", "YAW 90", "radians", "1.5708"),
    _c("walk-world-with-drift", "walk --drift --world paper_room", "--world needs no --drift"),
    _c("walk-world-in-physics", "walk --sim mujoco --world paper_room", "--world", "kinematic"),
    _c("walk-unknown-world", "walk --world atlantis --out {tmp}/w", "atlantis", "paper_room"),
    _c("walk-quiet-and-verbose", "walk --quiet --verbose", "--verbose", "not allowed with"),
    _c(
        "demo-robot-with-zenoh",
        "demo --quick --transport zenoh --robot talos",
        "--robot talos needs --transport inprocess",
    ),
    _c(
        "demo-world-with-zenoh",
        "demo --quick --transport zenoh --world {tmp}/room.json",
        "--world",
        "needs --transport inprocess",
    ),
    _c("map-output-npz", "map --kitti {tmp} -o {tmp}/kitti_map.npz", "not an npz", "load_map"),
    # demo: the zenoh flags need --transport zenoh
    _c(
        "demo-zenoh-listen-inprocess",
        "demo --quick --zenoh-listen tcp/127.0.0.1:7447",
        "--zenoh-listen needs --transport zenoh",
    ),
    _c(
        "demo-no-spawn-inprocess",
        "demo --quick --no-spawn-localizer",
        "--no-spawn-localizer needs --transport zenoh",
    ),
    _c(
        "demo-zenoh-listen-invalid",
        "demo --quick --transport zenoh --zenoh-listen nowhere",
        "--zenoh-listen",
        "invalid zenoh endpoint",
    ),
    _c("demo-out-foreign-folder", "demo --quick --out {foreign}", "sotnav did not write"),
    # demo: realistic imaging
    _c("demo-imaging-off-unknown", "demo --quick --imaging-off fog", "--imaging-off", "fog"),
    _c("demo-imaging-off-empty", "demo --quick --imaging-off ,", "--imaging-off", "'all'"),
    _c(
        "demo-imaging-off-zenoh",
        "demo --quick --transport zenoh --imaging-off noise",
        "--imaging-off",
        "--transport inprocess",
    ),
    # demo: map builder
    _c(
        "demo-map-builder-zenoh",
        "demo --quick --transport zenoh --map-builder slam",
        "--map-builder slam",
        "--transport inprocess",
    ),
    _c("demo-map-builder-unknown", "demo --quick --map-builder lidar", "--map-builder", "lidar"),
    # node controller
    _c("controller-wait-negative", "node controller --wait-localizer-s -1", "--wait-localizer-s"),
    _c("controller-wait-nan", "node controller --wait-localizer-s nan", "--wait-localizer-s"),
    _c("controller-wait-inf", "node controller --wait-localizer-s inf", "finite"),
    _c("controller-silence-zero", "node controller --silence-timeout-s 0", "--silence-timeout-s"),
    _c("controller-distance-negative", "node controller --distance-m -1", "--distance-m"),
    _c("controller-distance-too-far", "node controller --distance-m 5000", "--distance-m", "200"),
    _c("controller-distance-of-hours", "node controller --distance-m 999", "--distance-m", "steps"),
    _c(
        "controller-quick-and-distance",
        "node controller --quick --distance-m 1",
        "--distance-m",
        "--quick",
    ),
    # node localizer
    _c("localizer-runtime-negative", "node localizer --max-runtime-s -1", "--max-runtime-s"),
    _c("localizer-runtime-nan", "node localizer --max-runtime-s nan", "finite"),
    _c("localizer-rate-inf", "node localizer --rate-hz inf", "--rate-hz", "finite"),
    _c("localizer-seed-negative", "node localizer --sensor mocap --seed -2", "--seed", ">= 0"),
    _c(
        "localizer-quick-with-mocap",
        "node localizer --sensor mocap --quick",
        "--quick needs --sensor vision",
    ),
    _c("localizer-parent-pid-zero", "node localizer --parent-pid 0", "--parent-pid"),
    _c(
        "localizer-parent-pid-gone",
        "node localizer --parent-pid {dead_pid}",
        "--parent-pid",
        "no running process",
    ),
)


@pytest.fixture(scope="module")
def places(tmp_path_factory) -> dict[str, str]:
    tmp = tmp_path_factory.mktemp("flags")
    foreign = tmp / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("the user's own file")
    process = subprocess.Popen([sys.executable, "-c", "pass"])
    process.wait()
    return {"tmp": str(tmp), "foreign": str(foreign), "dead_pid": str(process.pid)}


def test_case_names_are_unique() -> None:
    assert len({case.name for case in FLAG_CASES}) == len(FLAG_CASES)


@pytest.mark.parametrize("case", FLAG_CASES, ids=[case.name for case in FLAG_CASES])
def test_a_flag_that_cannot_apply_is_refused(case, places, capsys) -> None:
    argv = [part.format(**places) for part in case.argv.split()]
    try:
        code = main(argv)
    except SystemExit as exit_info:  # argparse: usage line, then the message
        code = exit_info.code
    assert code == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    last = err.strip().splitlines()[-1]
    assert last.startswith("sotnav") and "error:" in last, err
    missing = [part for part in case.message if part not in last]
    assert not missing, f"{last!r} lacks {missing}"
