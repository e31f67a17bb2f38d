"""Playing fixed scenarios held in memory, each as the one-episode run of its written file.

``advtest falsify`` and ``advtest estimate`` turn parameter values into fixed scenarios (see
:mod:`advtest.scenario.free`) and play each as exactly the episode that
``advtest run FILE --episodes 1 --seed S`` plays once the scenario is written to ``FILE``.
"""

from __future__ import annotations

from collections.abc import Sequence

from advtest.harness.records import EpisodeRecord
from advtest.scenario.spec import ScenarioSpec


class FixedEpisodes:
    """One victim against one adversary kind, on fixed scenarios given one by one or in batches.

    Attributes:
        played: Episodes played so far.
    """

    def __init__(self, *, victim: str, adversary: str, label: str = "<memory>") -> None:
        from advtest.harness.runner import RunSpec, load_run_policies

        self.victim = victim
        self.adversary = adversary
        self.label = label
        self.policies = load_run_policies(RunSpec(label, victim, adversary, 1, 0))
        self.played = 0

    def play(self, fixed: ScenarioSpec, run_seed: int) -> EpisodeRecord:
        """Episode 0 of the one-episode run of ``fixed`` seeded ``run_seed``."""
        return self.play_many([(fixed, run_seed)])[0]

    def play_many(self, cases: Sequence[tuple[ScenarioSpec, int]]) -> list[EpisodeRecord]:
        """Episode 0 of each ``(fixed scenario, run seed)``, in lockstep batches, in order.

        A batch plays its episodes side by side with one policy call per step; the records are
        those of :meth:`play` up to the last bits of the policy's batched arithmetic.
        """
        from advtest.harness.runner import RunSpec, play_cases

        runs = [(RunSpec(self.label, self.victim, self.adversary, 1, run_seed), fixed, 0)
                for fixed, run_seed in cases]
        records = play_cases(runs, self.policies)
        self.played += len(records)
        return [EpisodeRecord.from_dict(data) for data in records]
