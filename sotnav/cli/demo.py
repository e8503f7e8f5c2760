"""``sotnav demo``: the paper's experiment end to end (map, walk with vision, ball on the shelf)."""

from __future__ import annotations

import argparse
from pathlib import Path

from sotnav.cli.flag_checks import check_demo_flags, imaging_effects
from sotnav.cli.logs import show_progress


def register(subparsers: argparse._SubParsersAction) -> None:
    from robots import known_robots

    parser = subparsers.add_parser(
        "demo",
        help="the paper's experiment: map the room, walk to the shelf with vision, drop the ball",
        description="Build (or read from the cache) the prior map of the room, walk the robot to "
        "the shelf with ~1 cm/step drift in open loop, closed loop with the head-camera localizer "
        "and closed loop with a motion capture, place the hand over the shelf and release the "
        "ball. Writes metrics.json, localization.png, errors.png, playback.html (the room, the "
        "walk and the ball's fall) and the manifest run.json (keys: docs/outputs.md); OUT is "
        "replaced as a whole once every seed is done (its seeds/ records are kept): it must be "
        "new, empty or an earlier sotnav output folder.",
    )
    parser.add_argument("--out", type=Path, default=Path("out/demo"), help="output directory")
    parser.add_argument(
        "--robot",
        choices=known_robots(),
        default="hrp2",
        help="the robot (default hrp2; talos localizes with its RGB-D head sensor emulated as a "
        "0.075 m stereo pair, see robots/talos.py)",
    )
    parser.add_argument(
        "--world",
        default="paper_room",
        metavar="NAME|FILE",
        help="the room: a shipped world name or a world .json file (default paper_room); it "
        "needs a start, a goal and a target named shelf_top",
    )
    parser.add_argument("--seed", type=int, default=0, help="first drift seed (default 0)")
    parser.add_argument("--seeds", type=int, default=1, help="number of seeds (default 1)")
    parser.add_argument(
        "--quick", action="store_true", help="short version: 0.35 m walk, small map (for tests)"
    )
    parser.add_argument("--no-playback", action="store_true", help="do not write playback.html")
    parser.add_argument(
        "--resume",
        action="store_true",
        help="skip the seeds already recorded in OUT/seeds with the same parameters (after an "
        "interrupted multi-seed run)",
    )
    parser.add_argument(
        "--map-builder",
        choices=("known_poses", "slam"),
        default="known_poses",
        help="how the mapping run builds the map: known_poses (its keyframes at the drift-free "
        "mapping walk's camera poses; the default) or slam (the paper's stereo SLAM, registered "
        "onto the walk by a similarity)",
    )
    _add_plant_flags(parser)
    parser.set_defaults(run=run)


def _add_plant_flags(parser: argparse.ArgumentParser) -> None:
    """The flags of the plant, the cameras' imaging, the executor and the transport."""
    parser.add_argument(
        "--sim",
        choices=("kinematic", "mujoco"),
        default="kinematic",
        help="the plant: kinematic (the IK followed exactly, ~1 cm/step drift model; the "
        "default) or mujoco (physics: HRP-2's ankle flexibility, its stabilizer, contact "
        "forces, the ball dropped in physics)",
    )
    parser.add_argument(
        "--imaging-off",
        type=imaging_effects,
        default=(),
        metavar="EFFECTS",
        help="switch off realistic-imaging effects of the head cameras: 'all' (the renderer's "
        "ideal images, the exact calibration) or a comma-separated list of noise, "
        "auto_exposure, lighting, lens, calibration, motion_blur (default: all on)",
    )
    parser.add_argument(
        "--reference-executor",
        action="store_true",
        help="open-loop and mocap runs on the reference-level executor (faster multi-seed runs; "
        "the vision run always uses the full IK)",
    )
    parser.add_argument(
        "--transport",
        choices=("inprocess", "zenoh"),
        default="inprocess",
        help="zenoh: the vision run's localizer runs as its own process over eclipse-zenoh "
        "(`sotnav node localizer`, spawned on loopback; see --zenoh-listen)",
    )
    parser.add_argument(
        "--zenoh-listen",
        default=None,
        metavar="ENDPOINT",
        help="with --transport zenoh: where the controller listens (default: a free port on "
        "127.0.0.1)",
    )
    parser.add_argument(
        "--no-spawn-localizer",
        action="store_true",
        help="with --transport zenoh: do not start the localizer; one connects to --zenoh-listen "
        "(with more than one seed, start it with --keep-serving)",
    )


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from sotnav.experiments.demo import run_demo
    from sotnav.experiments.map_builders import MAP_BUILDERS
    from sotnav.experiments.paper import DemoParameters

    if args.seeds < 1:
        raise ValueError(f"--seeds must be >= 1, got {args.seeds}")
    if args.seed < 0:
        raise ValueError(f"--seed must be >= 0, got {args.seed}")
    check_demo_flags(args)
    params = DemoParameters.quick() if args.quick else DemoParameters()
    params = replace(params, robot=args.robot, world=args.world)
    builder = MAP_BUILDERS[args.map_builder]()
    params = replace(params, mapping=replace(params.mapping, builder=builder))
    if args.reference_executor:
        params = replace(params, full_ik=False)
    if args.sim == "mujoco":
        from sotnav.experiments.physics_walk import PhysicsSetup

        params = replace(params, physics=PhysicsSetup.for_robot(args.robot))
    if args.imaging_off:
        params = replace(params, imaging=params.imaging.without(*args.imaging_off))
    seeds = list(range(args.seed, args.seed + args.seeds))
    if args.transport == "zenoh":
        from sotnav.transport.experiment import run_zenoh_demo

        output = run_zenoh_demo(
            params,
            args.out,
            seeds,
            args.zenoh_listen,
            spawn_localizer=not args.no_spawn_localizer,
            playback=not args.no_playback,
            show_progress=show_progress(args),
        )
    else:
        output = run_demo(
            params,
            args.out,
            seeds,
            show_progress=show_progress(args),
            playback=not args.no_playback,
            resume=args.resume,
        )
    print(output.table)
    for path in output.files:
        print(f"wrote {path}")
    return 0
