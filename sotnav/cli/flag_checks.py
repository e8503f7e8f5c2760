"""Flags of ``sotnav demo`` and ``sotnav node``: finite positive numbers, flags that need others.

A flag that cannot apply is refused with one line naming it and what it needs, never ignored.
Type functions raise ``argparse.ArgumentTypeError`` (argparse prints the usage and exits with
code 2); the checks of flag combinations raise :class:`sotnav.cli.arguments.CliError`.
"""

from __future__ import annotations

import argparse
import math
import os

from sotnav.cli.arguments import CliError


def positive_seconds(text: str) -> float:
    """A finite duration > 0 [s] (timeouts, run times)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds > 0, got {text!r}")
    return value


def positive_number(text: str) -> float:
    """A finite number > 0 (rates [Hz], distances [m])."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
    return value


def imaging_effects(text: str) -> tuple[str, ...]:
    """``--imaging-off``: "all" or comma-separated names of imaging effects."""
    from sotnav.world.imaging import EFFECTS

    names = [name.strip() for name in text.split(",") if name.strip()]
    if names == ["all"]:
        return EFFECTS
    unknown = [name for name in names if name not in EFFECTS]
    if not names or unknown:
        raise argparse.ArgumentTypeError(
            f"expected 'all' or comma-separated imaging effects from {', '.join(EFFECTS)}; "
            f"got {text!r}"
        )
    return tuple(dict.fromkeys(names))


def running_pid(text: str) -> int:
    """The id of a running process (``--parent-pid``)."""
    try:
        pid = int(text)
    except ValueError:
        pid = 0
    if pid < 1:
        raise argparse.ArgumentTypeError(f"expected a process id >= 1, got {text!r}")
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        raise argparse.ArgumentTypeError(f"no running process has id {pid}") from None
    except PermissionError:
        pass  # it exists, owned by another user
    return pid


def refuse(flag: str, needs: str) -> None:
    """Raise the one-line error of a flag that cannot apply.

    Raises:
        CliError: ``"{flag} needs {needs}"``.
    """
    raise CliError(f"{flag} needs {needs}")


def check_controller_flags(args: argparse.Namespace) -> None:
    """``sotnav node controller``: refuse flags that exclude each other.

    Raises:
        CliError: Naming the flag.
    """
    if args.distance_m is not None and args.quick:
        raise CliError("--distance-m and --quick both set the length of the walk; pass one of them")
    if args.distance_m is not None:
        from sotnav.experiments.walk_limits import DEFAULT_MAX_STEPS
        from sotnav.simulation.scenarios import PAPER_STRIDE_M

        longest_m = DEFAULT_MAX_STEPS * PAPER_STRIDE_M
        if args.distance_m > longest_m:
            raise CliError(
                f"--distance-m {args.distance_m:g} needs more than {DEFAULT_MAX_STEPS} steps of "
                f"{PAPER_STRIDE_M} m: the longest walk of a controller node is {longest_m:g} m "
                "(the paper's walk is 2 m)"
            )


def check_localizer_flags(args: argparse.Namespace) -> None:
    """``sotnav node localizer``: refuse flags that do not apply to its sensor.

    Raises:
        CliError: Naming the flag and the sensor it needs.
    """
    if args.quick and args.sensor != "vision":
        refuse("--quick", "--sensor vision (it selects the quick demo's map; mocap uses none)")


def check_demo_flags(args: argparse.Namespace) -> None:
    """``sotnav demo``: refuse the zenoh flags without ``--transport zenoh``, the robots and
    worlds the localizer node does not know with it, and what physics cannot take.

    Raises:
        CliError: Naming the flag.
    """
    if args.sim == "mujoco":
        if args.reference_executor:
            refuse("--reference-executor", "--sim kinematic (the physics plant drives joints)")
        if args.transport != "inprocess":
            refuse("--sim mujoco", "--transport inprocess (the zenoh controller has no stabilizer)")
    if args.transport != "zenoh":
        if args.zenoh_listen is not None:
            refuse("--zenoh-listen", "--transport zenoh")
        if args.no_spawn_localizer:
            refuse("--no-spawn-localizer", "--transport zenoh")
        return
    if args.resume:
        raise CliError("--resume works with --transport inprocess only; drop one of them")
    robot, world = getattr(args, "robot", "hrp2"), getattr(args, "world", "paper_room")
    if robot != "hrp2":
        raise CliError(
            f"--robot {robot} needs --transport inprocess (the localizer node renders HRP-2's "
            "head cameras)"
        )
    if world != "paper_room":
        raise CliError(
            f"--world {world} needs --transport inprocess (the localizer node maps the paper_room)"
        )
    if getattr(args, "map_builder", "known_poses") != "known_poses":
        raise CliError(
            f"--map-builder {args.map_builder} works with --transport inprocess only (the "
            "localizer node builds the default map); drop one of them"
        )
    if args.imaging_off:
        raise CliError(
            "--imaging-off works with --transport inprocess only (the localizer node images the "
            "cameras with the default settings); drop one of them"
        )
    if args.zenoh_listen is not None:
        from sotnav.transport.errors import EndpointError
        from sotnav.transport.session import validate_endpoint

        try:
            validate_endpoint(args.zenoh_listen)
        except EndpointError as error:
            raise CliError(f"--zenoh-listen: {error}") from None
