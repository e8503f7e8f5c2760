"""The paper's experiment over many seeds in physics: ``bench/demo_seeds.py --sim mujoco``.

Run: ``.venv/bin/python bench/demo_seeds_mujoco.py [--seeds 20] [--out out/bench/demo_mujoco]``.
"""

from __future__ import annotations

import runpy
import sys
from pathlib import Path

if __name__ == "__main__":
    sys.argv[1:1] = ["--sim", "mujoco"]
    runpy.run_path(str(Path(__file__).with_name("demo_seeds.py")), run_name="__main__")
