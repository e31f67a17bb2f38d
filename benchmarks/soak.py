"""Soak test: many episodes through ``advtest.harness.runner.execute``, memory and speed per window.

Runs N episodes (default 10000) of a scenario with the scripted victim and the random
adversary, in this process (``--workers 1`` by default, so the RSS figures are those of the
process that plays), and prints one row per window of episodes: episodes/s over the window,
the process's current RSS and its peak RSS (``resource.getrusage``) when the window closed.

    python benchmarks/soak.py                       # 10000 episodes, windows of 1000
    python benchmarks/soak.py --episodes 2000 --scenario adjacent_exit

A background thread watches ``episodes.jsonl`` grow (the runner flushes every record), so the
run itself is the unmodified public API. Note that ``execute`` returns every record it played
(``RunOutcome.records``), so the parent's memory grows with N by design; the figures show by
how much.
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from advtest.harness.runner import RunSpec, execute
from advtest.paths import shipped_scenario


@dataclass
class Window:
    """One window of episodes."""

    index: int
    episodes: int
    wall_s: float
    episodes_per_s: float
    rss_mb: float
    peak_rss_mb: float


def _rss_mb() -> float:
    """Current resident set size of this process, MB (Linux ``/proc``; 0 elsewhere)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
    except (OSError, IndexError, ValueError):
        return 0.0
    return pages * resource.getpagesize() / 2**20


def _peak_rss_mb() -> float:
    # ru_maxrss is in KiB on Linux.
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


class _Watcher(threading.Thread):
    """Counts the lines of a growing ``episodes.jsonl``; closes a window every ``window``."""

    def __init__(self, path: Path, window: int, total: int, poll_s: float = 0.05) -> None:
        super().__init__(daemon=True)
        self.path, self.window, self.total, self.poll_s = path, window, total, poll_s
        self.windows: list[Window] = []
        self.done = threading.Event()

    def run(self) -> None:
        offset, count = 0, 0
        window_start = time.perf_counter()
        window_start_count = 0
        while True:
            finished = self.done.is_set()
            if self.path.exists():
                with self.path.open("rb") as handle:
                    handle.seek(offset)
                    chunk = handle.read()
                offset += len(chunk)
                count += chunk.count(b"\n")
            while count - window_start_count >= self.window or (
                finished and count > window_start_count
            ):
                size = min(self.window, count - window_start_count)
                now = time.perf_counter()
                wall = now - window_start
                self.windows.append(Window(len(self.windows), size, wall,
                                           size / wall if wall > 0 else float("inf"),
                                           _rss_mb(), _peak_rss_mb()))
                window_start, window_start_count = now, window_start_count + size
            if finished:
                return
            time.sleep(self.poll_s)


def soak(*, episodes: int = 10_000, window: int = 1000, scenario: str | None = None,
         out: Path | None = None, workers: int = 1, seed: int = 0) -> list[Window]:
    """Play ``episodes`` episodes and return per-window throughput and memory."""
    scenario = scenario or str(shipped_scenario("adjacent_exit"))
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(out) if out is not None else Path(scratch)
        path = folder / "episodes.jsonl"
        if path.exists():
            path.unlink()
        watcher = _Watcher(path, window, episodes)
        watcher.start()
        try:
            execute(RunSpec(scenario, "scripted", "random", episodes, seed), folder,
                    workers=workers, progress=False)
        finally:
            watcher.done.set()
            watcher.join()
    return watcher.windows


def format_table(windows: list[Window]) -> str:
    """The windows as a fixed-width table."""
    rows = [f"{'window':>6} {'episodes':>8} {'wall s':>8} {'ep/s':>8} {'RSS MB':>8} "
            f"{'peak MB':>8}"]
    for w in windows:
        rows.append(f"{w.index:>6} {w.episodes:>8} {w.wall_s:>8.1f} {w.episodes_per_s:>8.1f} "
                    f"{w.rss_mb:>8.1f} {w.peak_rss_mb:>8.1f}")
    if len(windows) >= 2:
        first, last = windows[0], windows[-1]
        rows.append(f"peak RSS growth first->last window: "
                    f"{last.peak_rss_mb - first.peak_rss_mb:+.1f} MB; throughput last/first: "
                    f"{last.episodes_per_s / first.episodes_per_s:.2f}")
    return "\n".join(rows)


def main() -> None:
    """Command line: ``--episodes``, ``--window``, ``--scenario``, ``--workers``, ``--seed``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=10_000)
    parser.add_argument("--window", type=int, default=1000)
    parser.add_argument("--scenario", default=None, help="file or shipped stem "
                        "(default adjacent_exit)")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="keep the records here")
    args = parser.parse_args()
    scenario = args.scenario
    if scenario is not None and not Path(scenario).exists():
        scenario = str(shipped_scenario(scenario))
    start = time.perf_counter()
    windows = soak(episodes=args.episodes, window=args.window, scenario=scenario,
                   out=args.out, workers=args.workers, seed=args.seed)
    print(format_table(windows))
    print(f"{args.episodes} episodes in {time.perf_counter() - start:.0f} s "
          f"({args.workers} worker(s))")


if __name__ == "__main__":
    main()
