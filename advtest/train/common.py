"""Shared training helpers (kept out of the hot path: imports SB3 lazily)."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from advtest.envs.spaces_only import dummy_env  # noqa: E402,F401 - re-exported for trainers
from advtest.progress import is_terminal, progress_bar

# stable-baselines3 is imported inside the callback factories: RunState and the config helpers
# stay importable without torch.

#: The PPO settings read from a config's ``ppo`` section (SB3 constructor / load overrides).
PPO_KEYS = ("learning_rate", "n_steps", "batch_size", "n_epochs", "gamma", "gae_lambda",
            "clip_range", "ent_coef", "use_sde", "sde_sample_freq")


def ppo_hyperparameters(ppo_section: dict[str, Any]) -> dict[str, Any]:
    """The SB3 PPO keyword arguments of a config's ``ppo`` section (KeyError names a gap).

    ``use_sde`` and ``sde_sample_freq`` (generalised state-dependent exploration: noise that
    stays consistent for ``sde_sample_freq`` steps) are optional.
    """
    optional = ("use_sde", "sde_sample_freq")
    return {key: ppo_section[key] for key in PPO_KEYS
            if key not in optional or key in ppo_section}


class RunState(dict):  # type: ignore[type-arg]
    """A training run's progress, persisted as ``state.json`` in its work folder.

    ``wall_s`` accumulates across resumed sessions: ``elapsed()`` is the run's wall time so far.
    """

    def __init__(self, path: Path, **defaults: Any) -> None:
        super().__init__(json.loads(path.read_text()) if path.exists() else
                         {"wall_s": 0.0, **defaults})
        self._path = path
        self._t0 = time.time() - float(self["wall_s"])

    def elapsed(self) -> float:
        """Wall seconds of the run, earlier sessions included."""
        return time.time() - self._t0

    def save(self) -> None:
        """Write the state (with the current wall time)."""
        self["wall_s"] = self.elapsed()
        self._path.write_text(json.dumps(self, indent=1))


def periodic_callback(done0: int, track: Callable[[int], None],
                      *events: tuple[int, Callable[[int, Any], None]]) -> Any:
    """An SB3 callback for a resumed run that had ``done0`` steps before this session.

    At every step it calls ``track(done)`` with the run's step count, and each event's
    ``action(done, model)`` whenever ``done`` passes the next multiple of its period, in the
    order given (so a checkpoint listed first is saved before an evaluation at the same step).
    """
    from stable_baselines3.common.callbacks import BaseCallback

    class Periodic(BaseCallback):
        def _on_training_start(self) -> None:
            self._start = self.model.num_timesteps
            self._next = [(done0 // every + 1) * every for every, _ in events]

        def _on_step(self) -> bool:
            done = done0 + self.model.num_timesteps - self._start
            track(done)
            for i, (every, action) in enumerate(events):
                if done >= self._next[i]:
                    self._next[i] += every
                    action(done, self.model)
            return True

    return Periodic()


def learn_remaining(model: Any, total_steps: int, done0: int, callback: Any,
                    progress: bool) -> bool:
    """Continue ``model.learn`` up to ``total_steps``; False if the run had already got there."""
    remaining = int(total_steps) - done0
    if remaining <= 0:
        return False

    callbacks = list(callback) if isinstance(callback, list | tuple) else [callback]
    tty = progress and is_terminal()
    if progress and not tty:
        # Not a terminal (CI, a log file): plain lines every 10% or 30 s, no carriage returns.
        from stable_baselines3.common.callbacks import BaseCallback

        # PPO collects whole rollouts: the last one runs past the budget, so count to where
        # learning will stop (not to 102% of the budget).
        rollout = int(getattr(model, "n_steps", 0) or 0) * int(getattr(model, "n_envs", 0) or 0)
        bar = progress_bar(-(-remaining // rollout) * rollout if rollout > 0 else remaining,
                           desc="training", unit="steps")

        class PlainLines(BaseCallback):
            def _on_step(self) -> bool:
                bar.update(self.training_env.num_envs)
                return True

            def _on_training_end(self) -> None:
                bar.close()

        callbacks.append(PlainLines())
    model.learn(remaining, callback=callbacks, progress_bar=tty, reset_num_timesteps=False)
    return True
