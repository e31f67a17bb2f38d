"""Signal stress: SIGINT or SIGTERM at random moments of a 1-worker ``advtest run``.

A signal's exception is raised wherever the main thread is; inside a pymunk contact callback
cffi used to drop it, and the run went on (``docs/threat_model.md``). This script starts
``advtest run`` on a 3 s copy of ``adjacent_exit`` (scripted victim against ``random``, which
collides often, so contact callbacks run often), waits for the first records, waits a random
0-0.5 s more, sends the signal, and reports the exit codes and the time from the signal to the
process's exit.

    python benchmarks/signal_stress.py [--trials 40] [--signal SIGINT|SIGTERM] [--seed 0]

A healthy build exits 130 (SIGINT) or 143 (SIGTERM) in every trial within a few tens of
milliseconds; a lost signal shows as exit 0 (the run finished) or as a delay of a second or more.
"""

from __future__ import annotations

import argparse
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))


def main(argv: list[str] | None = None) -> int:
    """CLI."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=40)
    parser.add_argument("--signal", choices=("SIGINT", "SIGTERM"), default="SIGTERM")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random delays")
    args = parser.parse_args(argv)
    from test_reliability import _short_scenario  # the tests' 3 s copy of adjacent_exit

    signum = getattr(signal, args.signal)
    rng = random.Random(args.seed)
    codes: Counter[int] = Counter()
    delays = []
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        scenario = _short_scenario(root, name="signal_stress")
        for trial in range(args.trials):
            out = root / "run"
            shutil.rmtree(out, ignore_errors=True)
            proc = subprocess.Popen(
                [sys.executable, "-m", "advtest.cli", "run", str(scenario), "--victim",
                 "scripted", "--adversary", "random", "--episodes", "2000", "--seed", "4",
                 "--workers", "1", "--out", str(out), "--no-progress"],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                # As in a terminal (a background job has SIGINT ignored, and children inherit it).
                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
            records = out / "episodes.jsonl"
            while proc.poll() is None and not (records.exists() and records.stat().st_size):
                time.sleep(0.01)
            time.sleep(rng.uniform(0.0, 0.5))
            sent = time.monotonic()
            proc.send_signal(signum)
            _, stderr = proc.communicate(timeout=120)
            delays.append(time.monotonic() - sent)
            codes[proc.returncode] += 1
            if "Traceback" in stderr or "Exception ignored" in stderr:
                print(f"trial {trial}: {stderr.strip().splitlines()[-1]}", file=sys.stderr)
    delays.sort()
    late = sum(d > 0.5 for d in delays)
    print(f"{args.signal}, {args.trials} trials: exit codes {dict(sorted(codes.items()))}; "
          f"signal to exit median {delays[len(delays) // 2] * 1000:.0f} ms, max "
          f"{delays[-1] * 1000:.0f} ms, over 0.5 s in {late}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
