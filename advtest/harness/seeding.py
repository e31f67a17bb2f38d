"""Per-episode seeds: a pure function of the run seed and the episode index."""

from __future__ import annotations

import numpy as np


def episode_seed(run_seed: int, episode: int) -> int:
    """The seed of episode ``episode`` of a run seeded ``run_seed`` (independent of workers)."""
    return int(np.random.SeedSequence([int(run_seed), int(episode)]).generate_state(1)[0] >> 1)
