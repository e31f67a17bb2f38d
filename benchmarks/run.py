"""Run advtest's throughput benchmarks: ``python benchmarks/run.py [--quick] [--json PATH]``.

The suite is ``benchmarks/suite.py``; ``advtest bench`` runs the same from a checkout.

Works from a checkout without installing the package (the repository root is put on the path,
also for the PPO figure's SubprocVecEnv workers). See ``benchmarks/README.md``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    from suite import main  # benchmarks/suite.py, beside this script

    sys.exit(main(sys.argv[1:]))
