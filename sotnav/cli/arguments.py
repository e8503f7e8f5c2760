"""Argument checks shared by the ``sotnav`` subcommands.

Type functions (``non_negative_int``, ``positive_int``) raise ``argparse.ArgumentTypeError``:
argparse prints the usage line and the message and exits with code 2. Run-time checks
(``check_frame_slice``, ``check_output_file``, ``check_output_dir``) raise :class:`CliError`,
which :func:`sotnav.cli.main` reports as one line with exit code 2; they run before any long
computation, so a bad output path does not cost a full run.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


class CliError(ValueError):
    """A command-line argument is invalid; the message names the option and how to fix it."""


def check_frame_slice(text: str, option: str = "--frames") -> str:
    """Check the syntax ``START:STOP[:STEP]`` of ``--frames`` (integers or empty, STEP != 0).

    Raises:
        CliError: Naming the option, the text and an example.
    """
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise CliError(
            f"{option} {text!r}: expected a Python slice START:STOP[:STEP] such as 0:51:2 (or "
            "':' for every frame)"
        )
    try:
        values = [int(p) if p.strip() else None for p in parts]
    except ValueError:
        raise CliError(
            f"{option} {text!r}: slice fields must be integers (or empty), e.g. 0:51:2"
        ) from None
    if len(values) == 3 and values[2] == 0:
        raise CliError(f"{option} {text!r}: the slice step must not be 0, e.g. 0:51:2")
    return text


def non_negative_int(text: str) -> int:
    """An integer >= 0 (seeds)."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """An integer >= 1 (seed counts)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def check_output_file(path: Path, option: str) -> Path:
    """Check that ``path`` can be written as a file: its folder exists, it is not a folder.

    Raises:
        CliError: Naming ``option`` and the problem.
    """
    path = Path(path)
    if path.is_dir():
        raise CliError(f"{option} {path} is a directory; pass a file path")
    if not path.parent.is_dir():
        raise CliError(f"{option} {path}: output folder {path.parent} does not exist; create it")
    if not os.access(path.parent, os.W_OK):
        raise CliError(f"{option} {path}: output folder {path.parent} is not writable")
    return path


def check_output_dir(path: Path, option: str) -> Path:
    """Create the output folder ``path`` if needed (before any long computation).

    Raises:
        CliError: If it is a file or cannot be created.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise CliError(f"{option} {path} is an existing file; pass a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise CliError(
            f"{option} {path}: cannot create the folder ({error.strerror or error}); pass a "
            "writable folder"
        ) from None
    if not os.access(path, os.W_OK):
        raise CliError(f"{option} {path} is not writable; pass a writable folder")
    return path


def describe_error(error: BaseException) -> str:
    """The one-line message of a user error (an ``OSError`` without its ``[Errno N]`` prefix)."""
    if isinstance(error, OSError) and error.strerror and len(error.args) >= 2:
        names = [str(n) for n in (error.filename, error.filename2) if n is not None]
        return error.strerror + (f": {' -> '.join(names)}" if names else "")
    text = str(error).strip()
    return text or type(error).__name__
