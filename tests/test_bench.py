"""The benchmark suite's timing: interleaved rounds recorded as pyperf runs, side-by-side ratios."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

pyperf = pytest.importorskip("pyperf")

from advtest.commands.bench import load_suite  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


class Busy:
    """Busy-waits ``chunk_s`` and reports ``per_s`` steps per second of it (CPU and wall)."""

    def __init__(self, per_s: float, calls: list[str], name: str) -> None:
        self.per_s, self.calls, self.name = per_s, calls, name

    def run(self, chunk_s: float) -> tuple[int, float]:
        self.calls.append(self.name)
        start = time.perf_counter()
        while time.perf_counter() - start < chunk_s:
            pass
        elapsed = time.perf_counter() - start
        return round(self.per_s * elapsed), elapsed


@pytest.fixture(scope="module")
def suite():
    return load_suite(ROOT)


def test_interleaved_rounds_become_pyperf_runs_in_alternating_order(suite):
    calls: list[str] = []
    runners = {"a": Busy(1000.0, calls, "a"), "b": Busy(3000.0, calls, "b")}
    timed = suite.interleave(runners, rounds=4, chunk_s=0.03, warmup_s=0.01)
    # warm-up a, b; then rounds a b, b a, a b, b a
    assert calls == ["a", "b", "a", "b", "b", "a", "a", "b", "b", "a"]
    wall = timed["a"].wall
    assert isinstance(wall, pyperf.Benchmark) and wall.get_name() == "a"
    assert timed["a"].cpu.get_name() == "a.cpu"
    runs = wall.get_runs()
    assert [r.get_metadata()["round"] for r in runs] == [0, 1, 2, 3]
    assert runs[0].warmups and not runs[1].warmups
    # one value per round: seconds per step; loops = the chunk's steps
    assert all(len(r.values) == 1 for r in runs)
    # at least 30 ms of busy-waiting at 1000 steps/s (more when the machine preempts the loop)
    assert runs[0].get_metadata()["loops"] >= 29
    assert runs[1].values[0] == pytest.approx(1e-3, rel=0.05)  # seconds per step
    assert timed["a"].rate() == pytest.approx(1000.0, rel=0.05)
    assert timed["b"].rate() == pytest.approx(3000.0, rel=0.05)
    figure = suite._figure("b", timed["b"], ratio_to=timed["a"], ratio_name="a")
    assert figure.ratio == pytest.approx(3.0, rel=0.25)  # CPU-time ratio (load-sensitive)
    assert figure.ratio_wall == pytest.approx(3.0, rel=0.05)
    lo, hi = figure.spread
    assert lo <= figure.rate <= hi


def test_median_ratio_pairs_rounds(suite):
    # the side-by-side method: ratios within a round, then the median (not a ratio of medians)
    assert suite._median_ratio([10.0, 1.0, 4.0], [5.0, 1.0, 1.0]) == 2.0


def test_table_shape_and_pyperf_file_for_compare_to(suite, tmp_path):
    calls: list[str] = []
    timings = []
    figures = []
    for name, rate in (("one", 2000.0), ("two", 1000.0)):
        timed = suite.interleave({"x": Busy(rate, calls, "x")}, rounds=3, chunk_s=0.02,
                                 warmup_s=0.01)
        timings.extend([timed["x"].wall, timed["x"].cpu])
        figures.append(suite._figure("x", timed["x"]))
        suite.pyperf.BenchmarkSuite(timings[-2:]).dump(str(tmp_path / f"{name}.json"))
    result = {"machine": suite.machine(), "rounds": 3, "chunk_s": 0.02, "wall_s": 1.0,
              "figures": {f"x{i}": {**vars(f), "name": f"x{i}"} for i, f in enumerate(figures)}}
    table = suite.format_table(result).splitlines()
    assert table[0].split()[:3] == ["figure", "wall", "rate"]
    assert [line.split()[0] for line in table[1:3]] == ["x0", "x1"]
    assert table[3].startswith("machine:")
    out = subprocess.run([sys.executable, "-m", "pyperf", "compare_to", "--quiet",
                          str(tmp_path / "one.json"), str(tmp_path / "two.json")],
                         capture_output=True, text=True, check=True).stdout
    assert "x:" in out and "slower" in out, out


def test_attack_figure_runs_the_attack_recipe_beside_the_shipped_config(suite):
    # One round: advtest attack's recipe (its own env processes) and the shipped zero-sum
    # config in one process, each learning two rollouts; the figures name both settings.
    out: list = []
    recipe, shipped = suite.bench_attack(1, out)
    assert (recipe.name, shipped.name) == ("attack_recipe", "attack_train")
    assert recipe.ratio_to == "attack_train" and recipe.rate > 0 and shipped.cpu_rate > 0
    assert "512 matches x n_steps 8 over 2 process(es), torch threads 1" in recipe.note
    assert "32 matches x n_steps 128 over 1 process(es), torch threads 1" in shipped.note
    assert [b.get_name() for b in out] == ["attack_recipe", "attack_train", "attack_train.cpu"]


def test_learn_runner_uses_its_threads_and_restores_the_callers(suite):
    import torch

    seen = []

    class Model:
        def learn(self, total_timesteps, reset_num_timesteps):
            seen.append((total_timesteps, torch.get_num_threads()))

    before = torch.get_num_threads()
    torch.set_num_threads(3)
    try:
        steps, _ = suite.LearnRunner(Model(), 100, threads=2, rollouts=2).run(0.0)
        assert steps == 200 and seen == [(200, 2)] and torch.get_num_threads() == 3
    finally:
        torch.set_num_threads(before)


def test_ppo_split_reads_a_config_and_splits_the_time(capsys):
    # benchmarks/ppo_split.py on a tiny setting: the named config, its torch threads, and the
    # rollout time split into waiting for the env and the rest.
    import _benchmarks
    import torch

    ppo_split = _benchmarks.load("ppo_split")
    before = torch.get_num_threads()
    try:
        ppo_split.main(["0", "config=attack_zero_sum", "n_envs=4", "n_steps=16",
                        "batch_size=32", "n_epochs=1", "rollouts=1", "torch_threads=2"])
    finally:
        torch.set_num_threads(before)
    out = capsys.readouterr().out
    assert out.startswith("attack_zero_sum, processes 0, 4 matches x 16 steps, torch threads 2:")
    assert "waiting for the env" in out and "ms per step of all matches" in out


def test_physics_replay_repeats_the_recorded_episodes(suite):
    # The world's inputs noted during play_lockstep, replayed on fresh worlds, give the same
    # episodes: same number of steps and the same final poses as the matches that were played.
    from advtest.agents.policies import load_policy
    from advtest.envs.scenarios import layout_factory
    from advtest.harness.lockstep import play_lockstep
    from advtest.sim.world import World
    from advtest.spaces import action_space, adversary_observation_space, victim_observation_space

    victim = load_policy("victim_rl", victim_observation_space(), action_space()).predictor
    adversary = load_policy("zero-sum", adversary_observation_space(), action_space()).predictor
    factory, _ = layout_factory("adjacent_exit")
    layouts = [factory(seed) for seed in range(3)]
    recorded = suite.record_world_inputs(layouts, victim, adversary, batch=2)
    played = {f.key: f.match for f in play_lockstep(enumerate(layouts), victim, adversary,
                                                    batch=2)}
    assert World.step.__name__ == "step"  # the wrapper is gone
    assert [layout for layout, _ in recorded] == layouts  # one entry per episode, in order
    for k, (layout, inputs) in enumerate(recorded):
        world = World(layout)
        for victim_action, adversary_actions in inputs:
            world.step(victim_action, adversary_actions)
        match = played[k]
        assert len(inputs) == match.steps
        assert world.victim.centre_xy() == match.world.victim.centre_xy()
        assert [a.centre_xy() for a in world.adversaries] == \
            [a.centre_xy() for a in match.world.adversaries]
    runner = suite.PhysicsReplayRunner(recorded)
    steps, elapsed = runner.run(0.05)
    assert steps >= sum(len(inputs) for _, inputs in recorded[:1]) and elapsed >= 0.05
