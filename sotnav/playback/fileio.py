"""Atomic file writes: write a temporary file in the target directory, then ``os.replace``.

The implementation is :func:`sot.fileio.write_atomically` (temporary file beside the
destination, fsync, rename; the temporary file is removed on any exception or interruption);
every writer of ``sotnav`` (maps, trajectories, run outputs) goes through it.
"""

from __future__ import annotations

from sot.fileio import write_atomically, write_bytes_atomically

__all__ = ["write_atomically", "write_bytes_atomically"]
