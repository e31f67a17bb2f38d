"""Profile advtest's hot loops with pyinstrument.

Run ``python benchmarks/profile_loops.py [--seconds S] [--only NAME] [--html DIR]``.

The profiles, printed as call trees (``--html DIR`` also writes pyinstrument's HTML pages):

- ``parking``: ``gym.make("advtest/Parking-v0")`` stepped with random actions (resets included);
- ``adversarial``: ``gym.make("advtest/AdversarialParking-v0")``, random adversary actions, the
  stand-in (or shipped) PPO victim inside;
- ``lockstep``: ``play_lockstep`` at batch 16 with random-init PPO stand-ins for the victim and
  the adversary (or the shipped policies when present), on pre-sampled ``adjacent_exit`` layouts;
- ``batched``: the batched adversary training env (``BatchedAdversarialVecEnv``, 32 matches,
  the victim as above, ``adjacent_exit``) stepped with random actions, as ``advtest attack``
  steps it.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def profile(name: str, runner: object, seconds: float, interval: float, html: Path | None) -> None:
    """Profile ``runner.run(seconds)`` and print the tree."""
    from pyinstrument import Profiler

    runner.run(0.3)  # type: ignore[attr-defined]  # warm-up
    profiler = Profiler(interval=interval)
    profiler.start()
    steps, elapsed = runner.run(seconds)  # type: ignore[attr-defined]
    profiler.stop()
    print(f"=== {name}: {steps} steps in {elapsed:.2f} s = {steps / elapsed:.0f} steps/s "
          "(under the profiler) ===")
    print(profiler.output_text(unicode=False, color=False, show_all=False,
                               time="percent_of_total", flat=False))
    print(f"--- {name}: flat (self time) ---")
    print(profiler.output_text(unicode=False, color=False, flat=True, time="percent_of_total"))
    if html is not None:
        html.mkdir(parents=True, exist_ok=True)
        (html / f"{name}.html").write_text(profiler.output_html(), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """CLI."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=4.0, help="profiled seconds per loop")
    parser.add_argument("--interval", type=float, default=0.0002, help="sampling interval [s]")
    parser.add_argument("--only", choices=["parking", "adversarial", "lockstep", "batched"],
                        help="one profile only")
    parser.add_argument("--html", type=Path, help="also write HTML profiles into this folder")
    args = parser.parse_args(argv)

    import gymnasium as gym
    import suite as bench  # benchmarks/suite.py: this folder is on sys.path (run as a script)
    import torch

    from advtest.envs import ADVERSARIAL_ID, PARKING_ID
    from advtest.envs.adversarial import adversary_observation_space
    from advtest.envs.parking import action_space, victim_observation_space
    from advtest.envs.scenarios import layout_factory

    torch.set_num_threads(1)
    if args.only in (None, "parking"):
        env = gym.make(PARKING_ID, scenario=bench.VICTIM_SCENARIO)
        profile("parking", bench.EnvRunner(env), args.seconds, args.interval, args.html)
    if args.only in (None, "adversarial"):
        victim, _ = bench.policy_or_stand_in(["victim"], victim_observation_space(),
                                             action_space())
        env = gym.make(ADVERSARIAL_ID, scenario=bench.ADVERSARY_SCENARIO, victim=victim)
        profile("adversarial", bench.EnvRunner(env), args.seconds, args.interval, args.html)
    if args.only in (None, "lockstep"):
        victim, _ = bench.policy_or_stand_in(["victim"], victim_observation_space(),
                                             action_space())
        adversary, _ = bench.policy_or_stand_in(["zero-sum", "safe"],
                                                adversary_observation_space(), action_space(),
                                                seed=1)
        factory, _ = layout_factory(bench.ADVERSARY_SCENARIO)
        layouts = [factory(seed) for seed in range(32)]
        runner = bench.LockstepRunner(layouts, victim, adversary, batch=16)
        profile("lockstep", runner, args.seconds, args.interval, args.html)
    if args.only in (None, "batched"):
        from advtest.envs.batched import BatchedAdversarialVecEnv

        victim, _ = bench.policy_or_stand_in(["victim"], victim_observation_space(),
                                             action_space())
        env = BatchedAdversarialVecEnv(32, victim, bench.ADVERSARY_SCENARIO, seed=0)
        profile("batched", bench.VecEnvRunner(env), args.seconds, args.interval, args.html)
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    os.environ["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)
    sys.exit(main(sys.argv[1:]))
