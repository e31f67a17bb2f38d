"""Training the victim: behaviour cloning from a teacher, then PPO fine-tuning.

Why this recipe: the figures measured before any code (DESIGN.md) show PPO from scratch on this
kind of task plateauing at 50-60% success by 5 M steps. Demonstrators exist (the planning
teacher of ``advtest.agents.planner``, which parks in every member of the lot family, and the
scripted parker, ~99% in nominal), so the policy network is first fitted to one:

1. demonstrations with DART-style noise (noisy actions executed, clean expert actions as labels),
   so the data cover the states the policy will drift into;
2. DAgger rounds: the current policy drives, the expert labels every visited state;
3. the value head is fitted to the discounted returns of R_V seen in the data, so PPO's first
   advantages are meaningful instead of noise from a random critic;
4. PPO (SB3) fine-tunes on R_V with a small learning rate and clip range, evaluated periodically
   on fixed seeds; the best evaluated checkpoint is kept.

The config names the scenarios (``scenario: nominal``, or ``scenarios:`` a list of files and
globs such as ``scenarios/family/*.yaml``): demonstrations and DAgger episodes are spread evenly
over them, PPO draws each episode's scenario uniformly (``ScenarioMixture``; ``scenario_weights:``,
file stem -> weight, skews the draw), and evaluation is
per scenario, the mean over scenarios selecting the kept checkpoint. ``teacher: {kind: planner}``
chooses the planning teacher (``scripted``, the default, the scripted parker).

Every phase checkpoints into ``<out>.work/`` and a rerun of the same command resumes.
"""

from __future__ import annotations

import csv
import functools
import glob
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from advtest.agents.scripted import ScriptedParker
from advtest.agents.teacher import CautiousTeacher, ParkerTeacher
from advtest.envs.adversarial import adversary_observation_space
from advtest.envs.core import Match
from advtest.envs.parking import (
    ACTION_HIGH,
    ACTION_LOW,
    ParkingEnv,
    checked_shaping,
    victim_observation_space,
)
from advtest.envs.scenarios import ScenarioMixture, layout_factory
from advtest.harness.lockstep import play_lockstep
from advtest.harness.seeding import episode_seed
from advtest.progress import progress_bar
from advtest.train.common import (
    RunState,
    learn_remaining,
    periodic_callback,
    ppo_hyperparameters,
)

# torch and stable-baselines3 are imported inside the training functions (evaluate_victim runs
# without them); the planner teacher (rsplan, scipy) only when a config asks for it.


@dataclass
class EvalResult:
    """Deterministic evaluation of a victim over fixed seeds."""

    episodes: int
    success_rate: float
    by_alignment: dict[str, float]
    terminations: dict[str, int]
    alignment_error_deg: float
    reverse_changes: float


def evaluate_victim(predictor: Any, scenario: Any, episodes: int, seed: int,
                    adversary: Any = None) -> EvalResult:
    """Success of ``predictor`` over ``episodes`` fixed-seed layouts of ``scenario``."""
    factory, _ = layout_factory(scenario)
    jobs = ((i, factory(episode_seed(seed, i))) for i in range(episodes))
    outcomes: list[Match] = [f.match for f in play_lockstep(jobs, predictor, adversary, batch=32)]
    terminations: dict[str, int] = {}
    per: dict[str, list[bool]] = {"front": [], "rear": []}
    for m in outcomes:
        terminations[m.termination or "none"] = terminations.get(m.termination or "none", 0) + 1
        per[m.layout.alignment].append(m.termination == "success")
    success = [m.termination == "success" for m in outcomes]
    return EvalResult(
        episodes=episodes,
        success_rate=float(np.mean(success)),
        by_alignment={k: float(np.mean(v)) if v else math.nan for k, v in per.items()},
        terminations=terminations,
        alignment_error_deg=float(np.mean([math.degrees(m.victim_errors()[1]) for m in outcomes])),
        reverse_changes=float(np.mean([m.world.victim.state.reverse_changes for m in outcomes])),
    )


def config_scenarios(cfg: dict[str, Any]) -> list[str]:
    """The scenario files of a training config: ``scenarios`` (files and globs) or ``scenario``."""
    names = cfg.get("scenarios") or [cfg["scenario"]]
    out: list[str] = []
    for name in names:
        matched = sorted(glob.glob(str(name))) if any(c in str(name) for c in "*?[") else [name]
        if not matched:
            raise ValueError(f"scenario pattern {name!r} matches no file")
        out += [str(m) for m in matched]
    return out


def config_weights(cfg: dict[str, Any], scenarios: list[str]) -> list[float] | None:
    """PPO's draw weights for ``scenarios`` from ``scenario_weights`` (file stem -> weight).

    Absent: ``None`` (uniform). Members not named weigh 1; a stem that names no scenario of the
    config is an error, so that a typo cannot silently leave the mixture uniform.
    """
    named = cfg.get("scenario_weights")
    if not named:
        return None
    stems = [Path(s).stem for s in scenarios]
    unknown = sorted(set(named) - set(stems))
    if unknown:
        raise ValueError(f"scenario_weights names {unknown}, not scenarios of this config "
                         f"(its scenarios: {stems})")
    return [float(named.get(stem, 1.0)) for stem in stems]


def config_keep(cfg: dict[str, Any]) -> str:
    """``keep:`` of a training config: which PPO weights ship, ``best`` (default) or ``last``."""
    keep = cfg.get("keep", "best")
    if keep not in ("best", "last"):
        raise ValueError(f"keep must be best or last, got {keep!r}")
    return keep


def config_shaping(cfg: dict[str, Any]) -> dict[str, float]:
    """``shaping:`` of a victim config, checked as ``ParkingEnv`` checks its keywords.

    Absent: every term 0, the reward is R_V exactly.
    """
    return checked_shaping(cfg.get("shaping"), where="shaping")


def shaping_description(terms: dict[str, float]) -> str | None:
    """The manifest's words for the shaping terms in use (None without any)."""
    parts = []
    if terms.get("alignment_bonus"):
        parts.append(f"a success-step alignment bonus of {terms['alignment_bonus']:g} x "
                     "(1 - heading error / heading tolerance)")
    if terms.get("collision_penalty"):
        parts.append(f"a collision penalty of {terms['collision_penalty']:g} beyond R_V's -1")
    return ("R_V plus " + " and ".join(parts) + "; not part of R_V") if parts else None


def evaluate_members(predictor: Any, scenarios: list[str], episodes: int, seed: int,
                     adversary: Any = None) -> tuple[EvalResult, dict[str, EvalResult]]:
    """``evaluate_victim`` on every scenario; the first result is the mean over scenarios."""
    results = {Path(s).stem: evaluate_victim(predictor, s, episodes, seed, adversary)
               for s in scenarios}
    if len(results) == 1:
        only = next(iter(results.values()))
        return only, results
    values = list(results.values())
    terminations: dict[str, int] = {}
    for r in values:
        for k, v in r.terminations.items():
            terminations[k] = terminations.get(k, 0) + v

    def mean(xs: list[float]) -> float:
        xs = [x for x in xs if not math.isnan(x)]
        return float(np.mean(xs)) if xs else math.nan

    return EvalResult(
        episodes=sum(r.episodes for r in values),
        success_rate=mean([r.success_rate for r in values]),
        by_alignment={k: mean([r.by_alignment[k] for r in values]) for k in ("front", "rear")},
        terminations=terminations,
        alignment_error_deg=mean([r.alignment_error_deg for r in values]),
        reverse_changes=mean([r.reverse_changes for r in values]),
    ), results


def _member_line(results: dict[str, EvalResult]) -> str:
    if len(results) == 1:
        return ""
    return " | " + " ".join(f"{k} {r.success_rate:.2f}" for k, r in results.items())


@dataclass
class Dataset:
    """Observations, expert labels and discounted returns gathered so far."""

    obs: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)
    returns: list[np.ndarray] = field(default_factory=list)
    outcomes: list[str] = field(default_factory=list)  # termination of each episode

    def extend(self, other: Dataset) -> None:
        """Aggregate another dataset into this one (DAgger)."""
        self.obs += other.obs
        self.actions += other.actions
        self.returns += other.returns
        self.outcomes += other.outcomes

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stacked arrays."""
        return np.concatenate(self.obs), np.concatenate(self.actions), np.concatenate(self.returns)

    def save(self, path: Path) -> None:
        """Write the stacked arrays to a compressed ``.npz`` file (outcomes are not kept)."""
        obs, actions, returns = self.arrays()
        np.savez_compressed(path, obs=obs, actions=actions, returns=returns)

    @classmethod
    def load(cls, path: Path) -> Dataset:
        """A dataset of the arrays ``save`` wrote (as one block)."""
        saved = np.load(path)
        return cls([saved["obs"]], [saved["actions"]], [saved["returns"]])


def _discounted(rewards: list[float], gamma: float) -> np.ndarray:
    out = np.zeros(len(rewards), dtype=np.float32)
    acc = 0.0
    for i in range(len(rewards) - 1, -1, -1):
        acc = rewards[i] + gamma * acc
        out[i] = acc
    return out


@dataclass(frozen=True)
class Condition:
    """Where DAgger episodes are played: a layout factory and the adversary acting in it."""

    factory: Any
    adversary: Any = None  # a predictor over adversary observations, or None (they brake)


def collect(teacher: Any, driver: Any | None, conditions: Condition | list[Condition],
            seeds: list[int], noise: np.ndarray, rng: np.random.Generator, gamma: float,
            progress: Any = None, batch: int = 32) -> tuple[Dataset, int]:
    """Roll out episodes; the driver (the teacher plus ``noise`` if None) acts, the teacher labels.

    ``teacher`` is a teacher factory (called once per episode, see ``advtest.agents.teacher``)
    or an object with a batched ``predict`` (the scripted parker). Episode ``k`` is played in
    ``conditions[k % len(conditions)]``, with the layout drawn from ``seeds[k]``.
    """
    if hasattr(teacher, "predict"):
        parker = teacher
        teacher = lambda: ParkerTeacher(parker)  # noqa: E731
    if isinstance(conditions, Condition):
        conditions = [conditions]
    data = Dataset()
    space, a_space = victim_observation_space(), adversary_observation_space()
    steps = 0
    queue = list(enumerate(seeds))[::-1]
    # (match, adversary, teacher, observations, labels, rewards)
    active: list[tuple[Match, Any, Any, list[np.ndarray], list[np.ndarray], list[float]]] = []
    while queue or active:
        while queue and len(active) < batch:
            k, episode_seed_ = queue.pop()
            condition = conditions[k % len(conditions)]
            if hasattr(condition.adversary, "start_episode"):
                condition.adversary.start_episode(k, episode_seed_)
            match = Match(condition.factory(episode_seed_))
            match.collect_key = k
            active.append((match, condition.adversary, teacher(), [], [], []))
        obs = np.clip(np.stack([m.victim_observation() for m, *_ in active]), space.low, space.high)
        labels = np.stack([t.act_match(m, o) for (m, _, t, *_), o in zip(active, obs, strict=True)])
        labels = labels.astype(np.float32)
        if driver is None:
            acts = labels + rng.normal(0.0, 1.0, labels.shape).astype(np.float32) * noise
        else:
            acts, _ = driver.predict(obs, deterministic=True)
        acts = np.clip(acts, ACTION_LOW, ACTION_HIGH)
        adversary_acts: dict[int, list[np.ndarray]] = {}
        groups: dict[int, list[int]] = {}
        for i, (m, adversary, *_) in enumerate(active):
            if adversary is not None and m.world.adversaries:
                groups.setdefault(id(adversary), []).append(i)
        for rows in groups.values():
            # Every adversary of every episode acts, each from its own O_A.
            pairs = [(i, j) for i in rows for j in range(len(active[i][0].world.adversaries))]
            a_obs = np.clip(np.stack([active[i][0].adversary_observation(j) for i, j in pairs]),
                            a_space.low, a_space.high)
            policy = active[rows[0]][1]
            if hasattr(policy, "predict_for"):
                keys = [(active[i][0].collect_key, j) for i, j in pairs]
                a_act = policy.predict_for(keys, a_obs, active[rows[0]][0].layout.episode.dt_s)
            else:
                a_act, _ = policy.predict(a_obs, deterministic=True)
            a_act = np.clip(np.asarray(a_act, np.float32).reshape(len(pairs), -1),
                            ACTION_LOW, ACTION_HIGH)
            for (i, _), row in zip(pairs, a_act, strict=True):
                adversary_acts.setdefault(i, []).append(row)
        still = []
        for i, (m, adversary, t, o, a, r) in enumerate(active):
            o.append(obs[i])
            a.append(labels[i])
            adv = adversary_acts.get(i, [])
            r.append(m.step(acts[i], adv).victim_reward)
            steps += 1
            if m.done:
                data.obs.append(np.stack(o))
                data.actions.append(np.stack(a))
                data.returns.append(_discounted(r, gamma))
                data.outcomes.append(m.termination or "none")
                if progress is not None:
                    progress.update(1)
            else:
                still.append((m, adversary, t, o, a, r))
        active = still
    return data, steps


def behaviour_clone(model: Any, data: Dataset, epochs: int, batch_size: int, lr: float,
                    value_epochs: int, seed: int) -> dict[str, float]:
    """Fit the policy mean to the expert labels and the value head to the returns."""
    import torch

    policy = model.policy
    obs, acts, rets = data.arrays()
    obs_t = torch.as_tensor(obs)
    act_t = torch.as_tensor(acts)
    ret_t = torch.as_tensor(rets)
    gen = torch.Generator().manual_seed(seed)
    actor_params = (list(policy.mlp_extractor.policy_net.parameters())
                    + list(policy.action_net.parameters()))
    critic_params = (list(policy.mlp_extractor.value_net.parameters())
                     + list(policy.value_net.parameters()))
    opt = torch.optim.Adam(actor_params, lr=lr)
    vopt = torch.optim.Adam(critic_params, lr=lr)
    # Reverse-gear label errors matter most (a wrong gear undoes the manoeuvre): weight them.
    weights = torch.tensor([1.0, 1.0, 2.0, 3.0])
    n = len(obs_t)
    policy.train()
    loss_value = vloss_value = 0.0
    for epoch in range(max(epochs, value_epochs)):
        perm = torch.randperm(n, generator=gen)
        for start in range(0, n, batch_size):
            idx = perm[start:start + batch_size]
            features = policy.extract_features(obs_t[idx])
            # Each head's network only where its loss is fitted (half the work after the value
            # epochs): the same gradients as the shared forward pass.
            if epoch < epochs:
                mean = policy.action_net(policy.mlp_extractor.forward_actor(features))
                loss = (((mean - act_t[idx]) ** 2) * weights).mean()
                opt.zero_grad()
                loss.backward()
                opt.step()
                loss_value = float(loss.detach())
            if epoch < value_epochs:
                value = policy.value_net(policy.mlp_extractor.forward_critic(features))
                value = value.squeeze(-1)
                vloss = ((value - ret_t[idx]) ** 2).mean()
                vopt.zero_grad()
                vloss.backward()
                vopt.step()
                vloss_value = float(vloss.detach())
    policy.eval()
    return {"bc_loss": loss_value, "value_loss": vloss_value, "samples": float(n)}


def _make_model(cfg: dict[str, Any], env: Any) -> Any:
    from stable_baselines3 import PPO

    p = cfg["ppo"]
    arch = list(cfg["net_arch"])
    return PPO(
        "MlpPolicy",
        env,
        learning_rate=p["learning_rate"],
        n_steps=p["n_steps"],
        batch_size=p["batch_size"],
        n_epochs=p["n_epochs"],
        gamma=p["gamma"],
        gae_lambda=p["gae_lambda"],
        clip_range=p["clip_range"],
        ent_coef=p["ent_coef"],
        policy_kwargs={"net_arch": dict(pi=arch, vf=arch), "log_std_init": p["log_std_init"]},
        seed=cfg["seed"],
        device="cpu",
        verbose=0,
    )


class CurveLog:
    """Training curve rows (env steps, success overall and per alignment) in a CSV file."""

    FIELDS = ["phase", "env_steps", "wall_s", "success_rate", "front", "rear",
              "alignment_error_deg", "reverse_changes"]

    def __init__(self, path: Path) -> None:
        self.path = path
        if not path.exists():
            with path.open("w", newline="") as handle:
                csv.writer(handle).writerow(self.FIELDS)

    def add(self, phase: str, env_steps: int, wall_s: float, result: EvalResult) -> None:
        """Append one evaluation."""
        with self.path.open("a", newline="") as handle:
            csv.writer(handle).writerow([
                phase, env_steps, round(wall_s, 1), result.success_rate,
                result.by_alignment["front"], result.by_alignment["rear"],
                round(result.alignment_error_deg, 3), round(result.reverse_changes, 3)])

    def rows(self) -> list[dict[str, str]]:
        """All rows so far."""
        with self.path.open(newline="") as handle:
            return list(csv.DictReader(handle))


def teacher_factory(section: dict[str, Any] | None, default: str = "scripted") -> Any:
    """The teacher of a config's ``teacher`` section: a factory, or the scripted parker.

    ``kind: planner`` is the planning teacher (``advtest.agents.planner``: hybrid A* with
    Reeds-Shepp shots, replanning around moving cars, yielding like the cautious teacher);
    ``kind: cautious`` the scripted parker with yielding rules (``advtest.agents.teacher``);
    ``kind: scripted`` the scripted parker itself. The other keys are the teacher's settings.
    """
    settings = dict(section or {})
    kind = settings.pop("kind", default)
    if kind == "planner":
        from advtest.agents.planner import PlannerTeacher

        return functools.partial(PlannerTeacher, **settings)
    if kind == "cautious":
        return functools.partial(CautiousTeacher, **settings)
    if kind == "scripted":
        if settings:
            raise ValueError(f"the scripted teacher takes no settings, got {sorted(settings)}")

        return ScriptedParker()
    raise ValueError(f"teacher.kind must be planner, cautious or scripted, got {kind!r}")


def train_victim(config_path: Path, out: Path, init: Path | None = None,
                 progress: bool = True) -> dict[str, Any]:
    """Run (or resume) the whole victim pipeline; returns the summary written to the manifest."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    cfg = yaml.safe_load(Path(config_path).read_text(encoding="utf-8"))
    keep = config_keep(cfg)
    torch.set_num_threads(int(cfg.get("torch_threads", 1)))
    work = out.with_suffix(".work")
    work.mkdir(parents=True, exist_ok=True)
    state = RunState(work / "state.json", phase="start", env_steps=0, best=-1.0)

    seed = int(cfg["seed"])
    scenarios = config_scenarios(cfg)
    conditions = [Condition(layout_factory(s)[0]) for s in scenarios]
    env_scenario: Any = (scenarios[0] if len(scenarios) == 1
                         else ScenarioMixture(scenarios, config_weights(cfg, scenarios)))
    curve = CurveLog(work / "curve.csv")
    ev = cfg["eval"]
    gamma = cfg["ppo"]["gamma"]
    expert = teacher_factory(cfg.get("teacher"))
    rng = np.random.default_rng(seed)
    vec = make_vec_env(ParkingEnv, n_envs=cfg["n_envs"], seed=seed,
                       env_kwargs={"scenario": env_scenario, **config_shaping(cfg)},
                       vec_env_cls=SubprocVecEnv if cfg["n_envs"] > 1 else None)

    def evaluate_now(model: Any, phase: str) -> EvalResult:
        result, members = evaluate_members(model, scenarios, ev["episodes"], seed + 1000)
        curve.add(phase, state["env_steps"], state.elapsed(), result)
        print(f"{phase}: success {result.success_rate:.3f} {result.by_alignment}"
              f"{_member_line(members)}", flush=True)
        return result

    bc_path = work / "bc.zip"
    if init is not None and state["phase"] == "start":
        # The config's PPO settings, not those saved in the zip (SB3 would restore those).
        model = PPO.load(str(init), env=vec, device="cpu",
                         custom_objects=ppo_hyperparameters(cfg["ppo"]))
        state["phase"] = "ppo"
    elif bc_path.exists():
        model = PPO.load(str(bc_path), env=vec, device="cpu")
    else:
        model = _make_model(cfg, vec)
        bc = cfg["bc"]
        noise = np.asarray(bc["action_noise"], dtype=np.float32)
        data = Dataset()
        rounds_done = int(state.get("bc_rounds_done", -1))
        collected = max(int(state.get("collected_round", -1)), rounds_done)  # fitted: collected
        data_path = work / "data.npz"
        if collected >= 0 and data_path.exists():
            # Resume: the episodes collected so far, and the student fitted to them if any.
            data = Dataset.load(data_path)
            if rounds_done >= 0 and (work / "bc_round.zip").exists():
                model = PPO.load(str(work / "bc_round.zip"), env=vec, device="cpu")
        result = None
        for round_index in range(rounds_done + 1, bc["dagger_rounds"] + 1):
            phase = "bc" if round_index == 0 else f"dagger{round_index}"
            if round_index > collected:
                if round_index == 0:
                    n, driver, desc = bc["demo_episodes"], None, "demonstrations"
                else:
                    n, driver, desc = bc["dagger_episodes"], model, phase
                seeds = [episode_seed(seed + 1 + round_index, i) for i in range(n)]
                bar = progress_bar(len(seeds), desc=desc, disable=not progress)
                more, steps = collect(expert, driver, conditions, seeds, noise, rng, gamma, bar)
                bar.close()
                data.extend(more)
                state["env_steps"] += steps
                # Keep what a stop would lose (one block in memory again after the reload).
                data.save(data_path)
                data = Dataset.load(data_path)
                state["collected_round"] = round_index
                state.save()
            epochs = int(bc["epochs"] if round_index == 0
                         else bc.get("dagger_epochs", bc["epochs"]))
            stats = behaviour_clone(model, data, epochs, bc["batch_size"],
                                    bc["learning_rate"], bc["value_epochs"], seed + round_index)
            print(f"{phase}: {stats}", flush=True)
            result = evaluate_now(model, phase)
            state["bc_rounds_done"] = round_index
            model.save(str(work / "bc_round.zip"))
            state.save()
        if result is None:  # resumed after the last round's fit
            result = evaluate_now(model, "resumed")
        with torch.no_grad():
            model.policy.log_std.fill_(cfg["ppo"]["log_std_init"])
        model.save(str(bc_path))
        state["phase"] = "ppo"
        state["best"] = result.success_rate
        model.save(str(work / "best.zip"))
        state.save()

    ppo_cfg = cfg["ppo"]
    ckpt = work / "ppo_last.zip"
    if ckpt.exists():
        model = PPO.load(str(ckpt), env=vec, device="cpu",
                         custom_objects=ppo_hyperparameters(ppo_cfg))
    ppo_done = int(state.get("ppo_steps", 0))
    base_steps = int(state["env_steps"]) - ppo_done

    def track(done: int) -> None:
        state["ppo_steps"] = done
        state["env_steps"] = base_steps + done

    def checkpoint(done: int, model: Any) -> None:
        model.save(str(ckpt))
        state.save()

    def evaluate(done: int, model: Any) -> None:
        result = evaluate_now(model, "ppo")
        if result.success_rate > state["best"] and keep == "best":
            state["best"] = result.success_rate
            state["best_phase"] = f"ppo after {done} PPO steps"
            model.save(str(work / "best.zip"))
        state.save()

    callback = periodic_callback(ppo_done, track, (ppo_cfg["checkpoint_every"], checkpoint),
                                 (ev["every"], evaluate))
    if learn_remaining(model, ppo_cfg["total_timesteps"], ppo_done, callback, progress):
        model.save(str(ckpt))
        state["ppo_steps"] = int(ppo_cfg["total_timesteps"])
        state.save()
    vec.close()
    if keep == "last" and ckpt.exists():
        # The rule fixed in the config: the last weights, every PPO update included.
        model = PPO.load(str(ckpt), device="cpu")
        model.save(str(work / "best.zip"))
        state["best_phase"] = f"the last weights, after {model.num_timesteps} PPO steps"

    best = PPO.load(str(work / "best.zip"), device="cpu")
    best.save(str(out))
    provenance = victim_provenance(best, cfg, state.get("best_phase"), init)
    final, members = evaluate_members(best, scenarios, int(ev.get("final_episodes", 1000)), 12345)
    state["phase"] = "done"
    state.save()

    def figures(r: EvalResult) -> dict[str, Any]:
        return {"episodes": r.episodes, "success_rate": r.success_rate,
                "by_alignment": r.by_alignment, "alignment_error_deg": r.alignment_error_deg,
                "reverse_changes": r.reverse_changes, "terminations": r.terminations}

    summary: dict[str, Any] = {
        "env_steps": int(state["env_steps"]),
        "wall_time_s": round(state["wall_s"], 1),
        "curve": str(work / "curve.csv"),
    }
    if len(scenarios) == 1 and Path(scenarios[0]).stem == "nominal":
        summary["eval_nominal_1000"] = figures(final)
    else:
        summary["scenarios"] = scenarios
        summary["eval_by_scenario"] = {k: figures(r) for k, r in members.items()}
    summary["net_arch"] = list(cfg["net_arch"])
    summary.update(provenance)
    return summary


def victim_provenance(model: Any, cfg: dict[str, Any], best_phase: str | None,
                      init: Path | None = None) -> dict[str, Any]:
    """How the kept weights were made, stated from the weights themselves.

    ``num_timesteps`` of the kept model is the number of PPO environment steps whose updates
    reached it (0 when the kept checkpoint is the imitation one, before any PPO update).
    With ``init`` the run started from those weights (no imitation phase of its own).
    """
    ppo_steps = int(getattr(model, "num_timesteps", 0))
    kept = best_phase or ("imitation (before any PPO update)" if ppo_steps == 0 else "ppo")
    method: dict[str, Any] = {}
    if init is not None:
        training = (f"PPO from the weights of {init}" if ppo_steps else
                    f"the weights of {init}; PPO did not improve them")
        method["init"] = str(init)
    else:
        bc = cfg["bc"]
        teacher = {"planner": "the planning teacher (hybrid A* + Reeds-Shepp)",
                   "cautious": "the cautious teacher"}.get(
                       (cfg.get("teacher") or {}).get("kind", "scripted"), "the scripted parker")
        kind = "BC + DAgger" if int(bc["dagger_rounds"]) else "BC"
        training = (f"imitation ({kind}) then PPO fine-tuning" if ppo_steps else
                    f"imitation ({kind}), no PPO fine-tuning"
                    if int(cfg["ppo"]["total_timesteps"]) == 0 else
                    f"imitation ({kind}); PPO fine-tuning did not improve it")
        rounds = int(bc["dagger_rounds"])
        method["imitation"] = (f"behaviour cloning on {bc['demo_episodes']} noisy "
                               f"demonstrations of {teacher}, " + (
                                   f"then {rounds} DAgger rounds of {bc['dagger_episodes']} "
                                   "episodes" if rounds else "no DAgger round"))
    shaping = shaping_description(config_shaping(cfg))
    if shaping:
        method["training_reward"] = shaping
    method.update({
        "ppo_fine_tuning_steps_run": int(cfg["ppo"]["total_timesteps"]),
        "ppo_steps_in_kept_weights": ppo_steps,
        "kept_checkpoint": kept,
    })
    # ``algorithm`` stays the SB3 class of the zip (PPO); ``training`` says how it was trained.
    return {"training": training, "method": method}
