"""The raw-state observation mode for planners that use privileged state."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from advtest.envs.state_obs import MAX_OTHERS, STATE_SIZE, state_observation
from advtest.harness.lockstep import play_lockstep
from advtest.harness.seeding import episode_seed
from advtest.scenario import load_scenario, sample_layout
from advtest.spaces import action_space, from_controls, victim_observation_space

ROOT = Path(__file__).resolve().parents[1]
ADJACENT = load_scenario(ROOT / "scenarios" / "adjacent_exit.yaml")


class StateBraker:
    """Brakes; remembers the observations it was given."""

    observation_mode = "state"

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        self.seen.append(np.asarray(obs))
        return np.tile(from_controls(0.0, 1.0, 0.0, False), (len(obs), 1)), None


def test_state_frame_describes_target_and_cars_in_the_ego_frame():
    from advtest.envs.core import Match

    layout = sample_layout(ADJACENT, 4)
    match = Match(layout)
    frame = state_observation(match)
    assert frame.shape == (STATE_SIZE,)
    ego = match.world.victim
    ex, ey = ego.centre_xy()
    t = layout.target_pose
    distance = math.hypot(t.x_m - ex, t.y_m - ey)
    assert math.hypot(frame[3], frame[4]) == pytest.approx(distance, abs=1e-4)
    # The adversary is listed first, then the parked car; the rest is zeros.
    assert frame[6] == 1.0 and frame[11] == 1.0 and frame[16] == 0.0
    ax, ay = match.world.adversaries[0].centre_xy()
    assert math.hypot(frame[7], frame[8]) == pytest.approx(math.hypot(ax - ex, ay - ey), abs=1e-4)
    assert MAX_OTHERS * 5 + 10 == STATE_SIZE
    xmin, _, xmax, _ = layout.lot.bounds_m
    assert frame[-4] + frame[-3] == pytest.approx(xmax - xmin, abs=1e-3)


def test_a_state_mode_victim_gets_state_frames_in_the_runner_loop():
    victim = StateBraker()
    jobs = ((i, sample_layout(ADJACENT, episode_seed(0, i))) for i in range(3))
    for finished in play_lockstep(jobs, victim, None):
        assert finished.match.termination == "timeout"
    assert victim.seen and all(o.shape[1:] == (STATE_SIZE,) for o in victim.seen)


def test_import_path_victim_in_state_mode_loads(tmp_path, monkeypatch):
    from advtest.agents.policies import load_policy

    (tmp_path / "stateplanner.py").write_text(
        "import numpy as np\n"
        "class Planner:\n"
        "    observation_mode = 'state'\n"
        "    def predict(self, obs, state=None, episode_start=None, deterministic=True):\n"
        "        obs = np.asarray(obs)\n"
        "        return np.zeros((len(obs), 4), np.float32), None\n"
        "def make():\n"
        "    return Planner()\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    loaded = load_policy("stateplanner:make", victim_observation_space(), action_space())
    assert loaded.predictor.observation_mode == "state"
    sys.modules.pop("stateplanner", None)
