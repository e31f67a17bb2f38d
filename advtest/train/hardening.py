"""Hardening the victim: PPO fine-tuning against a mix of frozen adversaries and nominal lots.

``HardeningEnv`` is the victim's env (``ParkingEnv`` observations, actions and R_V) where each
episode draws one condition of the mix: a scenario and a frozen adversary policy acting inside
(``none`` for the nominal scenario). Fine-tuning starts from the given victim, evaluates on fixed
seeds in every condition, and keeps the checkpoint with the best success against the
adversaries among those that keep nominal success >= the floor (default 0.95).

``advtest harden --rounds K`` repeats: train a fresh zero-sum adversary against the current
victim, fine-tune the victim against it (and nominal), and record per round the victim's success
against that fresh adversary and in nominal.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from advtest.agents.policies import load_policy, shipped_policy_path
from advtest.agents.scripted import episode_drivers
from advtest.envs.adversarial import adversary_observation_space
from advtest.envs.core import Match
from advtest.envs.parking import (
    ACTION_HIGH,
    ACTION_LOW,
    ParkingEnv,
    action_space,
    victim_observation_space,
)
from advtest.envs.scenarios import ScenarioMixture, layout_factory
from advtest.harness.seeding import episode_seed
from advtest.paths import scenario_files
from advtest.progress import progress_bar
from advtest.train.adversary import evaluate_pair, train_adversary
from advtest.train.common import (
    RunState,
    learn_remaining,
    periodic_callback,
    ppo_hyperparameters,
)
from advtest.train.victim import (
    Condition,
    Dataset,
    behaviour_clone,
    collect,
    config_keep,
    config_weights,
    evaluate_victim,
    teacher_factory,
)

# torch and stable-baselines3 are imported inside the training functions; advtest.metrics (scipy)
# only when the hardening report is written.

DEFAULT_CONFIG = Path("configs/hardening.yaml")
ROUNDS_CONFIG = Path("configs/hardening_rounds.yaml")
NOMINAL_FLOOR = 0.95


def _load_adversary(kind: str | Path | None) -> Any:
    """The predictor of an adversary kind or zip, or None for ``none``/None."""
    if kind in (None, "none"):
        return None
    if kind in ("random", "scripted-exit"):
        # Stateful per-episode streams (collect starts one per episode and adversary).
        return episode_drivers(kind)
    return load_policy(str(kind), adversary_observation_space(), action_space()).predictor


class HardeningEnv(ParkingEnv):
    """The victim learns; each episode draws (scenario, frozen adversary) from a mix.

    Args:
        mix: ``[(scenario, adversary kind or path or None, weight), ...]``.
    """

    def __init__(self, mix: list[tuple[Any, str | None, float]]) -> None:
        super().__init__(mix[0][0])
        self._mix = []
        for scenario, adversary, weight in mix:
            factory, _ = layout_factory(scenario)
            self._mix.append((factory, _load_adversary(adversary), float(weight)))
        weights = np.array([w for *_, w in self._mix])
        self._p = weights / weights.sum()
        self._a_space = adversary_observation_space()
        self._adversary: Any = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):  # type: ignore[override]
        """Start an episode in a condition drawn from the mix."""
        super(ParkingEnv, self).reset(seed=seed)
        index = int(self.np_random.choice(len(self._mix), p=self._p))
        factory, self._adversary, _ = self._mix[index]
        layout_seed = int(self.np_random.integers(0, 2**31 - 1))
        self.match = Match(factory(layout_seed))
        self._episodes = getattr(self, "_episodes", 0) + 1
        if hasattr(self._adversary, "start_episode"):
            self._adversary.start_episode(self._episodes, layout_seed)
        return self._observation(), self.match.info()

    def step(self, action: np.ndarray):  # type: ignore[override]
        """The victim's action; the frozen adversary acts on its own observation."""
        assert self.match is not None
        action = np.clip(np.asarray(action, dtype=np.float32), ACTION_LOW, ACTION_HIGH)
        adversary_actions = []
        n = len(self.match.world.adversaries)
        if self._adversary is not None and n:
            obs = np.clip(np.stack([self.match.adversary_observation(j) for j in range(n)]),
                          self._a_space.low, self._a_space.high)
            if hasattr(self._adversary, "predict_for"):
                a = self._adversary.predict_for([(self._episodes, j) for j in range(n)], obs,
                                                self.match.layout.episode.dt_s)
            else:
                a, _ = self._adversary.predict(obs, deterministic=True)
            adversary_actions = list(np.clip(np.asarray(a, np.float32).reshape(n, -1),
                                             ACTION_LOW, ACTION_HIGH))
        outcome = self.match.step(action, adversary_actions)
        return (self._observation(), outcome.victim_reward, outcome.terminated,
                outcome.truncated, self.match.info())


def nominal_scenario(cfg: dict[str, Any]) -> Any:
    """The unattacked episodes' scenario: ``nominal_scenario`` (a file, stem or folder).

    With ``scenario_weights:`` (file stem -> weight, as in victim configs) the folder's members
    are drawn with those weights (members not named weigh 1) instead of uniformly; the weights
    need a folder, and a stem that names none of its members is an error.
    """
    scenario = cfg.get("nominal_scenario", "nominal")
    if not cfg.get("scenario_weights"):
        return scenario
    if not Path(scenario).is_dir():
        raise ValueError(f"scenario_weights needs nominal_scenario to be a folder of scenarios, "
                         f"got {scenario!r}")
    files = [str(f) for f in scenario_files(scenario)]
    return ScenarioMixture(files, config_weights(cfg, files))


def _mix_from(against: list[str], cfg: dict[str, Any]) -> list[tuple[Any, str | None, float]]:
    mix: list[tuple[Any, str | None, float]] = []
    for kind in against:
        if kind == "none":
            mix.append((nominal_scenario(cfg), None, float(cfg.get("nominal_weight", 1.0))))
        else:
            mix.append((cfg.get("adversarial_scenario", "adjacent_exit"), kind,
                        float(cfg.get("adversary_weight", 1.0))))
    return mix


def evaluate_mix(victim: Any, mix: list[tuple[Any, str | None, float]], episodes: int,
                 seed: int) -> dict[str, float]:
    """Victim success per condition of the mix (keys: adversary kind, ``none``)."""
    out = {}
    for scenario, adversary, _ in mix:
        result = evaluate_victim(victim, scenario, episodes, seed,
                                 adversary=_load_adversary(adversary))
        out[adversary or "none"] = result.success_rate
    return out


def _score(result: dict[str, float], floor: float) -> float:
    adversarial = [v for k, v in result.items() if k != "none"]
    nominal = result.get("none", 1.0)
    value = float(np.mean(adversarial)) if adversarial else nominal
    return value if nominal >= floor else value - 1.0 - (floor - nominal)


def _teacher(cfg: dict[str, Any]) -> Any:
    """The teacher factory of the config's ``teacher`` section (the cautious one by default)."""
    return teacher_factory(cfg.get("teacher"), default="cautious")


def _teacher_class(cfg: dict[str, Any]) -> str:
    """The dotted name of the config's teacher (for the manifest)."""
    made = _teacher(cfg)
    func = getattr(made, "func", made)
    cls = func if isinstance(func, type) else type(func)
    return f"{cls.__module__}.{cls.__qualname__}"


def harden_victim_dagger(init: Path, against: list[str], out: Path, cfg: dict[str, Any], *,
                         config: Path = DEFAULT_CONFIG, progress: bool = True) -> dict[str, Any]:
    """Hardening by DAgger from the cautious teacher (``method: dagger`` in the config).

    Round 0 lets the teacher drive (with DART-style action noise) in every condition of the
    mix (skipped with ``demo_episodes: 0``); each later round lets the current student drive
    and the teacher label every state it visits. After each round the student (initialised
    from ``init``) is fitted to all data so far and evaluated in every condition; the best
    scoring round is kept (nominal success must stay >= the floor). Each round's data and
    model are kept in ``<out>.work/`` and a rerun resumes.
    """
    import torch
    from stable_baselines3 import PPO

    torch.set_num_threads(int(cfg.get("torch_threads", 1)))
    d, ev = cfg["dagger"], cfg["eval"]
    floor = float(cfg.get("nominal_floor", NOMINAL_FLOOR))
    seed = int(cfg["seed"])
    mix = _mix_from(against, cfg)
    kinds = [a or "none" for _, a, _ in mix]
    conditions = []
    for scenario, adversary, weight in mix:
        factory, _ = layout_factory(scenario)
        conditions += [Condition(factory, _load_adversary(adversary))] * max(1, round(weight))
    teacher = _teacher(cfg)
    work = out.with_suffix(".work")
    work.mkdir(parents=True, exist_ok=True)
    state = RunState(work / "state.json", rounds_done=0, steps=0, best=None, best_round=None)
    curve = work / "curve.csv"
    if not curve.exists():
        curve.write_text("round,env_steps,wall_s,samples," + ",".join(kinds) + ",score\n")
    model = PPO.load(str(init), device="cpu")
    data = Dataset()
    for r in range(int(state["rounds_done"])):
        data.extend(Dataset.load(work / f"data{r}.npz"))
    if state["rounds_done"]:
        model = PPO.load(str(work / f"round{state['rounds_done'] - 1}.zip"), device="cpu")
    else:
        result = evaluate_mix(model, mix, ev["episodes"], seed + 1000)
        state["best"], state["best_result"], state["best_round"] = _score(result, floor), result, -1
        model.save(str(work / "best.zip"))
        with curve.open("a", newline="") as handle:
            csv.writer(handle).writerow(["init", 0, 0.0, 0, *[result[k] for k in kinds],
                                         round(state["best"], 4)])
        state.save()
    noise = np.asarray(d["action_noise"], dtype=np.float32)
    rng = np.random.default_rng(seed + int(state["rounds_done"]))
    for r in range(int(state["rounds_done"]), int(d["rounds"]) + 1):
        # Round 0 is teacher-driven unless demo_episodes is 0 (a student that already
        # yields, e.g. a hardened victim hardened further, drives from the start).
        demo = r == 0 and int(d["demo_episodes"]) > 0
        n = int(d["demo_episodes"] if demo else d["episodes"])
        seeds = [episode_seed(seed + 10 + r, i) for i in range(n)]
        bar = progress_bar(n, desc=f"dagger round {r}", disable=not progress)
        more, steps = collect(teacher, None if demo else model, conditions, seeds, noise, rng,
                              float(d.get("gamma", 0.99)), bar)
        bar.close()
        more.save(work / f"data{r}.npz")
        data.extend(more)
        state["steps"] += steps
        stats = behaviour_clone(model, data, int(d["epochs"]), int(d["batch_size"]),
                                float(d["learning_rate"]), int(d["value_epochs"]), seed + r)
        result = evaluate_mix(model, mix, ev["episodes"], seed + 1000)
        score = _score(result, floor)
        driven = {k: more.outcomes.count(k) for k in sorted(set(more.outcomes))}
        print(f"dagger round {r}: {int(stats['samples'])} samples, loss {stats['bc_loss']:.4f}, "
              f"episodes driven {driven}; eval {result} score {score:.3f}", flush=True)
        with curve.open("a", newline="") as handle:
            csv.writer(handle).writerow([r, state["steps"], round(state.elapsed(), 1),
                                         int(stats["samples"]), *[result[k] for k in kinds],
                                         round(score, 4)])
        model.save(str(work / f"round{r}.zip"))
        if score >= state["best"]:
            state["best"], state["best_result"], state["best_round"] = score, result, r
            model.save(str(work / "best.zip"))
        state["rounds_done"] = r + 1
        state.save()
    best = PPO.load(str(work / "best.zip"), device="cpu")
    best.save(str(out))
    final_episodes = int(ev.get("final_episodes", 500))
    final = evaluate_mix(best, mix, final_episodes, 777)
    return {
        "init": str(init),
        "against": against,
        "config": str(config),
        "method": "dagger",
        "teacher": {"class": _teacher_class(cfg), **cfg.get("teacher", {})},
        "env_steps": int(state["steps"]),
        "wall_time_s": round(state["wall_s"], 1),
        "best_round": state["best_round"],
        "curve": str(curve),
        f"eval_{final_episodes}": final,
    }


def harden_victim(init: Path, against: list[str], out: Path, *, config: Path = DEFAULT_CONFIG,
                  progress: bool = True) -> dict[str, Any]:
    """Fine-tune ``init`` against the mix; saves the best checkpoint to ``out``."""
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    torch.set_num_threads(1)
    cfg = yaml.safe_load(Path(config).read_text(encoding="utf-8"))
    # Which weights ship: the best-scoring evaluation (the start included), or the last.
    keep = config_keep(cfg)
    if cfg.get("method", "ppo") == "dagger":
        if keep != "best":
            raise ValueError("keep: last is for PPO hardening; DAgger keeps its best round")
        return harden_victim_dagger(init, against, out, cfg, config=config, progress=progress)
    p, ev = cfg["ppo"], cfg["eval"]
    floor = float(cfg.get("nominal_floor", NOMINAL_FLOOR))
    seed = int(cfg["seed"])
    mix = _mix_from(against, cfg)
    work = out.with_suffix(".work")
    work.mkdir(parents=True, exist_ok=True)
    state = RunState(work / "state.json", steps=0, best=None)
    curve = work / "curve.csv"
    kinds = [a or "none" for _, a, _ in mix]
    if not curve.exists():
        curve.write_text("env_steps,wall_s," + ",".join(kinds) + ",score\n")

    vec = make_vec_env(HardeningEnv, n_envs=cfg["n_envs"], seed=seed + state["steps"],
                       env_kwargs={"mix": mix},
                       vec_env_cls=SubprocVecEnv if cfg["n_envs"] > 1 else None)
    hyper = ppo_hyperparameters(p)
    ckpt = work / "last.zip"
    model = PPO.load(str(ckpt if ckpt.exists() else init), env=vec, device="cpu",
                     custom_objects=hyper)
    if not ckpt.exists():
        with torch.no_grad():
            model.policy.log_std.fill_(p["log_std_init"])
    if state["best"] is None:
        result = evaluate_mix(model, mix, ev["episodes"], seed + 1000)
        state["best"] = _score(result, floor)
        state["best_result"] = result
        model.save(str(work / "best.zip"))
        with curve.open("a", newline="") as handle:
            csv.writer(handle).writerow([0, 0.0, *[result[k] for k in kinds], state["best"]])
        state.save()
    done0 = int(state["steps"])

    def track(done: int) -> None:
        state["steps"] = done

    def evaluate(done: int, model: Any) -> None:
        result = evaluate_mix(model, mix, ev["episodes"], seed + 1000)
        score = _score(result, floor)
        with curve.open("a", newline="") as handle:
            csv.writer(handle).writerow([done, round(state.elapsed(), 1),
                                         *[result[k] for k in kinds], round(score, 4)])
        print(f"harden {done}: {result} score {score:.3f}", flush=True)
        if score >= state["best"]:
            state["best"], state["best_result"] = score, result
            model.save(str(work / "best.zip"))
        model.save(str(ckpt))
        state.save()

    callback = periodic_callback(done0, track, (ev["every"], evaluate))
    if learn_remaining(model, p["total_timesteps"], done0, callback, progress):
        state["steps"] = int(p["total_timesteps"])
        model.save(str(ckpt))
        state.save()
    vec.close()
    best = PPO.load(str(work / ("last.zip" if keep == "last" else "best.zip")), device="cpu")
    best.save(str(out))
    final_episodes = int(ev.get("final_episodes", 500))
    final = evaluate_mix(best, mix, final_episodes, 777)
    return {
        "init": str(init),
        "against": against,
        "config": str(config),
        "method": "ppo",
        "env_steps": int(state["steps"]),
        "wall_time_s": round(state["wall_s"], 1),
        "net_arch": cfg.get("net_arch", [256, 256]),
        "curve": str(curve),
        "kept": ("the last weights" if keep == "last"
                 else "the best-scoring evaluation (the starting weights included)"),
        f"eval_{final_episodes}": final,
    }


def _training_settings(cfg: dict[str, Any]) -> dict[str, Any]:
    """The victim fine-tuning settings a hardening report states."""
    if cfg.get("method", "ppo") == "dagger":
        d = cfg["dagger"]
        return {"method": "DAgger from the cautious teacher", "rounds": d["rounds"],
                "episodes per round": d["episodes"], "epochs": d["epochs"],
                "learning rate": d["learning_rate"]}
    p = cfg["ppo"]
    return {"method": "PPO", "steps": p["total_timesteps"], "learning rate": p["learning_rate"],
            "clip": p["clip_range"], "log-std": p["log_std_init"]}


def _teacher_success(cfg: dict[str, Any], adversary: Any, episodes: int, seed: int) -> float:
    """Success of the DAgger teacher itself (driving, no noise) against ``adversary``.

    What the student imitates bounds what it can learn: this is that bound for a round.
    """
    factory, _ = layout_factory(cfg.get("adversarial_scenario", "adjacent_exit"))
    seeds = [episode_seed(seed, i) for i in range(episodes)]
    data, _ = collect(_teacher(cfg), None,
                      Condition(factory, adversary), seeds, np.zeros(4, np.float32),
                      np.random.default_rng(seed), 0.99)
    return data.outcomes.count("success") / episodes


def harden_rounds(rounds: int, victim: Path, out: Path, *, progress: bool = True,
                  config: Path = ROUNDS_CONFIG) -> Path:
    """Rounds of fresh adversary, then victim fine-tuning (resumable); return the report's path.

    Raises:
        ValueError: ``out`` holds rounds of another run (another config or starting victim).
    """
    cfg = yaml.safe_load(Path(config).read_text(encoding="utf-8"))
    out.mkdir(parents=True, exist_ok=True)
    rows_path = out / "rounds.json"
    rows: list[dict[str, Any]] = json.loads(rows_path.read_text()) if rows_path.exists() else []
    stale = sorted({str(row.get("config")) for row in rows} - {str(config)})
    if stale or (rows and rows[0]["victim_before"] != str(victim)):
        configs = ", ".join(stale) or rows[0]["config"]
        raise ValueError(
            f"{rows_path} holds rounds of another run (config {configs}, "
            f"victim {rows[0]['victim_before']}); resume with the same --config and --victim, or "
            "choose a fresh --out")
    current = victim
    for r in range(1, rounds + 1):
        round_dir = out / f"round{r}"
        round_dir.mkdir(exist_ok=True)
        done = [row for row in rows if row["round"] == r]
        if done:
            current = Path(done[0]["victim_after"])
            continue
        adversary = round_dir / "adversary.zip"
        trained = train_adversary("zero-sum", Path(cfg["adversary_config"]), adversary,
                                  init=None, victim=str(current), scenario="adjacent_exit",
                                  progress=progress, seed_offset=r - 1)

        def load_victim(path: Path) -> Any:
            return load_policy(str(path), victim_observation_space(), action_space()).predictor

        before_v = load_victim(current)
        fresh = _load_adversary(adversary)
        before = evaluate_pair(before_v, fresh, "adjacent_exit", cfg["eval"]["episodes"], 99)
        hardened = round_dir / "victim.zip"
        # The victim trains against every round's fresh adversary so far (a growing
        # population, so that it does not forget earlier attacks) and the nominal lot.
        population = [str(out / f"round{k}" / "adversary.zip") for k in range(1, r + 1)]
        # ``also_against``: kinds trained against in every round beside the population (e.g.
        # the shipped safe adversary, so that the victim keeps braking for it).
        also = [str(kind) for kind in cfg.get("also_against", [])]
        summary = harden_victim(current, [*population, *also, "none"], hardened, config=config,
                                progress=progress)
        after_v = load_victim(hardened)
        after = evaluate_pair(after_v, fresh, "adjacent_exit", cfg["eval"]["episodes"], 99)
        nominal = evaluate_victim(after_v, "nominal", cfg["eval"]["episodes"], 98)
        teacher_rate = _teacher_success(cfg, fresh, cfg["eval"]["episodes"], 99)
        shipped_safe = None
        if shipped_policy_path("safe").exists():
            shipped_safe = evaluate_pair(after_v, _load_adversary("safe"), "adjacent_exit",
                                         cfg["eval"]["episodes"], 97)["victim_success"]
        rows.append({
            "round": r, "victim_before": str(current), "adversary": str(adversary),
            "victim_after": str(hardened),
            "success_vs_fresh_adversary_before": before["victim_success"],
            "success_vs_fresh_adversary_after": after["victim_success"],
            "nominal_success_after": nominal.success_rate,
            "shipped_safe_success_after": shipped_safe,
            "teacher_success_vs_fresh_adversary": teacher_rate,
            "kept_dagger_round": summary.get("best_round"),
            "victim_kept": summary.get("kept"),
            "adversary_env_steps": trained["env_steps"],
            "adversary_wall_time_s": trained["wall_time_s"],
            "victim_env_steps": summary["env_steps"],
            "victim_wall_time_s": summary["wall_time_s"],
            "population": population,
            "also_against": also,
            "episodes": cfg["eval"]["episodes"],
            "config": str(config),
            "victim_training": _training_settings(cfg),
            "adversary_config": str(cfg["adversary_config"]),
        })
        rows_path.write_text(json.dumps(rows, indent=1))
        current = hardened
    _write_hardening_report(out, rows)
    return out / "report.md"


def _budget(row: dict[str, Any], who: str) -> str:
    steps, wall = row.get(f"{who}_env_steps"), row.get(f"{who}_wall_time_s")
    return "—" if steps is None else f"{steps:,}, {wall:.0f} s"


def _write_hardening_report(out: Path, rows: list[dict[str, Any]]) -> None:
    from advtest.metrics import wilson_interval

    last = rows[-1] if rows else {}
    ppo = str(last.get("victim_training", {}).get("method", "")).startswith("PPO")
    also = ", ".join(f"`{k}`" for k in last.get("also_against") or [])
    against = "every round's fresh adversary so far" + (f", {also}" if also else "")
    keeping = (f"keeping {last.get('victim_kept') or 'the best-scoring evaluation'}" if ppo
               else "keeping the best DAgger round, or the round's starting victim when no "
                    "round beats it")
    lines = ["# Iterated hardening", "",
             "Each round trains a fresh zero-sum adversary against the current victim, then "
             f"fine-tunes the victim ({'PPO' if ppo else 'DAgger'}) against {against} and the "
             f"unattacked scenario (`advtest harden`), {keeping}. Success rates with Wilson 95% "
             "intervals, on fixed seeds.", "",
             "| round | vs fresh adversary, before | vs fresh adversary, after | nominal, after "
             "| vs shipped safe, after | teacher vs fresh adversary | victim kept "
             "| fresh adversary: env steps, wall | victim fine-tuning: env steps, wall |",
             "|---|---|---|---|---|---|---|---|---|"]

    def cell(rate: float, n: int) -> str:
        lo, hi = wilson_interval(round(rate * n), n)
        return f"{rate:.1%} [{lo:.1%}, {hi:.1%}]"

    if rows and "victim_training" in rows[-1]:
        settings = ", ".join(f"{k} {v}" for k, v in rows[-1]["victim_training"].items())
        lines[3:3] = ["", f"Settings: `{rows[-1]['config']}` (victim fine-tuning: {settings}); "
                          f"fresh adversaries: `{rows[-1]['adversary_config']}`.", ""]
    for row in rows:
        n = row["episodes"]
        safe = row.get("shipped_safe_success_after")
        kept = row.get("kept_dagger_round")
        teacher = row.get("teacher_success_vs_fresh_adversary")
        kept_text = (row.get("victim_kept") or "—" if kept is None
                     else "start (no round better)" if kept < 0 else f"DAgger round {kept}")
        lines.append(f"| {row['round']} | {cell(row['success_vs_fresh_adversary_before'], n)} | "
                     f"{cell(row['success_vs_fresh_adversary_after'], n)} | "
                     f"{cell(row['nominal_success_after'], n)} | "
                     f"{'—' if safe is None else cell(safe, n)} | "
                     f"{'—' if teacher is None else cell(teacher, n)} | {kept_text} | "
                     f"{_budget(row, 'adversary')} | {_budget(row, 'victim')} |")
    (out / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
