"""Training pipelines: shipped victim quality, tiny-budget smoke runs, resume, hardening env."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from advtest.agents.policies import load_policy, read_manifest, sha256_of, shipped_policy_path
from advtest.envs.parking import action_space, victim_observation_space

TINY_VICTIM = {
    "seed": 1, "scenario": "nominal", "n_envs": 1, "net_arch": [32, 32],
    "bc": {"demo_episodes": 6, "action_noise": [0.15, 0.15, 0.25, 0.0], "dagger_rounds": 1,
           "dagger_episodes": 4, "epochs": 2, "batch_size": 256, "learning_rate": 0.001,
           "value_epochs": 1},
    "ppo": {"total_timesteps": 512, "learning_rate": 5e-5, "n_steps": 256, "batch_size": 128,
            "n_epochs": 1, "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.1,
            "ent_coef": 0.0, "log_std_init": -1.6, "checkpoint_every": 256},
    "eval": {"episodes": 4, "every": 256, "final_episodes": 8},
}
TINY_ADVERSARY = {
    "seed": 1, "n_envs": 1, "net_arch": [16, 16],
    "ppo": {"total_timesteps": 512, "learning_rate": 3e-4, "n_steps": 256, "batch_size": 128,
            "n_epochs": 1, "gamma": 0.99, "gae_lambda": 0.95, "clip_range": 0.2,
            "ent_coef": 0.0, "log_std_init": -0.5, "checkpoint_every": 256},
    "eval": {"episodes": 4, "every": 256, "final_episodes": 8},
}


def _write(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.skipif(not shipped_policy_path("victim").exists(), reason="no shipped victim")
def test_shipped_victim_is_verified_and_parks() -> None:
    from advtest.train.victim import evaluate_victim

    entry = read_manifest()["victim.zip"]
    assert entry["sha256"] == sha256_of(shipped_policy_path("victim"))
    nominal = (entry["eval_by_scenario"]["nominal"] if "eval_by_scenario" in entry
               else entry["eval_nominal_1000"])
    assert nominal["success_rate"] >= 0.95
    victim = load_policy("victim", victim_observation_space(), action_space()).predictor
    result = evaluate_victim(victim, "nominal", 48, seed=2024)
    assert result.success_rate >= 0.9, result
    assert result.by_alignment["front"] >= 0.8 and result.by_alignment["rear"] >= 0.8


def test_victim_training_smoke_and_resume(tmp_path: Path, monkeypatch) -> None:
    from advtest.commands import train as commands

    monkeypatch.setattr("advtest.train.curves.DEFAULT_OUT", tmp_path / "curves")
    config = _write(tmp_path / "victim.yaml", TINY_VICTIM)
    out = tmp_path / "policies" / "victim.zip"
    assert commands.train_victim_command(config, out, progress=False) == 0
    entry = read_manifest(out.parent)["victim.zip"]
    assert entry["sha256"] == sha256_of(out)
    assert entry["env_steps"] > 512 and entry["role"] == "victim"
    # Not a shipped policy: its curve goes beside --out, nothing under reports/training.
    assert (out.parent / "victim_curve.svg").exists()
    assert entry["curve"] == str(out.parent / "victim_curve.csv")
    assert not (tmp_path / "curves").exists()
    # A rerun resumes a finished run: no training, the same weights.
    before = sha256_of(out.with_suffix(".work") / "best.zip")
    assert commands.train_victim_command(config, out, progress=False) == 0
    assert sha256_of(out.with_suffix(".work") / "best.zip") == before
    model = load_policy(str(out), victim_observation_space(), action_space())
    assert model.sha256 == sha256_of(out)

    # Fine-tuning from those weights (--init) runs with the new config's PPO settings, not the
    # ones saved in the zip, and states a shaping term in the manifest.
    from stable_baselines3 import PPO

    more = dict(TINY_VICTIM, shaping={"alignment_bonus": 0.5}, keep="last")
    more["ppo"] = dict(TINY_VICTIM["ppo"], learning_rate=2e-5, clip_range=0.3)
    tuned = tmp_path / "policies" / "tuned.zip"
    assert commands.train_victim_command(_write(tmp_path / "tuned.yaml", more), tuned,
                                         init=out, progress=False) == 0
    kept = PPO.load(str(tuned), device="cpu")
    assert kept.learning_rate == 2e-5 and kept.clip_range(1.0) == 0.3
    assert kept.num_timesteps == PPO.load(str(out), device="cpu").num_timesteps + 512
    method = read_manifest(tuned.parent)["tuned.zip"]["method"]
    assert "alignment bonus of 0.5" in method["training_reward"]


def test_adversary_training_smoke(tmp_path: Path, monkeypatch) -> None:
    from advtest.commands import train as commands
    from advtest.envs.adversarial import adversary_observation_space

    monkeypatch.setattr("advtest.train.curves.DEFAULT_OUT", tmp_path / "curves")
    config = _write(tmp_path / "adv.yaml", TINY_ADVERSARY)
    out = tmp_path / "adv.zip"
    assert commands.train_adversary_command("zero-sum", config, out, init=None,
                                            victim="scripted", scenario="adjacent_exit",
                                            progress=False) == 0
    entry = read_manifest(tmp_path)["adv.zip"]
    assert entry["reward"] == "zero-sum" and entry["env_steps"] == 512
    assert 0.0 <= entry["eval_500"]["victim_success"] <= 1.0
    load_policy(str(out), adversary_observation_space(), action_space())
    # The safe adversary continues from the zero-sum weights.
    safe = tmp_path / "safe.zip"
    assert commands.train_adversary_command("safe", config, safe, init=out, victim="scripted",
                                            scenario="adjacent_exit", progress=False) == 0
    assert read_manifest(tmp_path)["safe.zip"]["init"] == str(out)


def test_hardening_env_passes_the_checker() -> None:
    import warnings

    from gymnasium.utils.env_checker import check_env

    from advtest.train.hardening import HardeningEnv

    env = HardeningEnv([("nominal", None, 1.0), ("adjacent_exit", "random", 1.0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env, skip_render_check=True)
    seen = set()
    for seed in range(12):
        env.reset(seed=seed)
        seen.add(env.match.layout.scenario)
    assert seen == {"nominal", "adjacent_exit"}



def test_hardening_nominal_family_is_drawn_with_its_weights(tmp_path: Path) -> None:
    import shutil

    from advtest.envs.scenarios import ScenarioMixture
    from advtest.train.hardening import HardeningEnv, nominal_scenario

    for stem in ("nominal", "two_rows"):
        shutil.copy(f"scenarios/{stem}.yaml", tmp_path / f"{stem}.yaml")
    assert nominal_scenario({"nominal_scenario": str(tmp_path)}) == str(tmp_path)
    mixture = nominal_scenario({"nominal_scenario": str(tmp_path),
                                "scenario_weights": {"two_rows": 9}})
    assert isinstance(mixture, ScenarioMixture)
    env = HardeningEnv([(mixture, None, 1.0)])
    drawn = []
    for seed in range(200):
        env.reset(seed=seed)
        drawn.append(env.match.layout.scenario)
    # 9 to 1: about 180 of 200 two_rows (binomial sd ~4.2).
    assert 160 <= drawn.count("two_rows") <= 197
    with pytest.raises(ValueError, match="names \\['typo'\\]"):
        nominal_scenario({"nominal_scenario": str(tmp_path), "scenario_weights": {"typo": 3}})
    with pytest.raises(ValueError, match="needs nominal_scenario to be a folder"):
        nominal_scenario({"nominal_scenario": "nominal", "scenario_weights": {"nominal": 3}})


TINY_HARDENING = {
    "method": "dagger", "seed": 3, "nominal_weight": 1, "adversary_weight": 1,
    "nominal_floor": 0.0,
    "teacher": {"creep_m_s": 0.5, "band_m": 10.5},
    "dagger": {"demo_episodes": 4, "action_noise": [0.1, 0.1, 0.2, 0.0], "rounds": 1,
               "episodes": 4, "epochs": 1, "batch_size": 256, "learning_rate": 1e-4,
               "value_epochs": 1},
    "eval": {"episodes": 2, "final_episodes": 4},
}


@pytest.mark.skipif(not shipped_policy_path("victim").exists(), reason="no shipped victim")
def test_dagger_hardening_smoke_and_resume(tmp_path: Path, monkeypatch) -> None:
    from advtest.commands import train as commands

    monkeypatch.setattr("advtest.train.curves.DEFAULT_OUT", tmp_path / "curves")
    config = _write(tmp_path / "hardening.yaml", TINY_HARDENING)
    out = tmp_path / "hardened.zip"
    init = shipped_policy_path("victim")
    assert commands.harden_victim_command(init, "random,none", out, config=config,
                                          progress=False) == 0
    entry = read_manifest(tmp_path)["hardened.zip"]
    assert entry["sha256"] == sha256_of(out) and entry["method"] == "dagger"
    assert entry["against"] == ["random", "none"] and entry["env_steps"] > 0
    assert set(entry["eval_4"]) == {"random", "none"}
    rows = (out.parent / "hardened_curve.csv").read_text().splitlines()
    assert rows[0].startswith("round,")
    assert [r.split(",")[0] for r in rows[1:]] == ["init", "0", "1"]
    work = out.with_suffix(".work")
    assert (work / "data0.npz").exists() and (work / "data1.npz").exists()
    # A rerun resumes the finished run: no new round, the same kept weights.
    before = sha256_of(work / "best.zip")
    assert commands.harden_victim_command(init, "random,none", out, config=config,
                                          progress=False) == 0
    assert sha256_of(work / "best.zip") == before
    assert len((work / "curve.csv").read_text().splitlines()) == len(rows)
    assert (out.parent / "hardened_curve.svg").exists() and not (tmp_path / "curves").exists()


@pytest.mark.skipif(not shipped_policy_path("victim_hardened").exists(),
                    reason="no shipped hardened victim")
def test_shipped_hardened_victim_meets_its_bars() -> None:
    from advtest.envs.adversarial import adversary_observation_space
    from advtest.train.victim import evaluate_victim

    entry = read_manifest()["victim_hardened.zip"]
    assert entry["sha256"] == sha256_of(shipped_policy_path("victim_hardened"))
    assert entry["eval_500"]["safe"] >= 0.8 and entry["eval_500"]["none"] >= 0.95
    victim = load_policy("victim_hardened", victim_observation_space(), action_space()).predictor
    safe = load_policy("safe", adversary_observation_space(), action_space()).predictor
    # Fresh seeds, few episodes: well below the bar only if the shipped file is not the one
    # the manifest describes (or the simulator changed under it).
    against_safe = evaluate_victim(victim, "adjacent_exit", 40, seed=4242, adversary=safe)
    assert against_safe.success_rate >= 0.65, against_safe
    assert evaluate_victim(victim, "nominal", 40, seed=4243).success_rate >= 0.85
    # The lots an earlier hardened victim forgot (7.0% east_start, 10.5% south_standard over
    # 200 episodes): the shipped one parks in them.
    for member in ("east_start", "south_standard"):
        rate = evaluate_victim(victim, f"scenarios/family/{member}.yaml", 40,
                               seed=4244).success_rate
        assert rate >= 0.85, (member, rate)


@pytest.mark.skipif(not shipped_policy_path("victim").exists(), reason="no shipped victim")
def test_harden_rounds_smoke_writes_rounds_and_report(tmp_path: Path, monkeypatch) -> None:
    import json

    from advtest.commands.train import harden_rounds_command

    adversary_config = _write(tmp_path / "adv.yaml", TINY_ADVERSARY)
    # demo_episodes 0: the student drives from the first DAgger round.
    config = _write(tmp_path / "rounds.yaml",
                    {**TINY_HARDENING, "adversary_config": str(adversary_config),
                     "dagger": {**TINY_HARDENING["dagger"], "demo_episodes": 0}})
    out = tmp_path / "hardening"
    assert harden_rounds_command(1, shipped_policy_path("victim"), out, config=config,
                                 progress=False) == 0
    rows = json.loads((out / "rounds.json").read_text())
    assert [r["round"] for r in rows] == [1]
    assert rows[0]["victim_training"]["method"].startswith("DAgger")
    assert rows[0]["population"] == [str(out / "round1" / "adversary.zip")]
    assert rows[0]["kept_dagger_round"] in (-1, 0, 1)
    for key in ("success_vs_fresh_adversary_before", "success_vs_fresh_adversary_after",
                "nominal_success_after", "teacher_success_vs_fresh_adversary"):
        assert 0.0 <= rows[0][key] <= 1.0
    assert rows[0]["adversary_env_steps"] == 512 and rows[0]["victim_env_steps"] > 0
    report = (out / "report.md").read_text()
    assert "512, " in report  # the fresh adversary's budget
    assert "| 1 |" in report and "DAgger" in report
    assert (out / "round1" / "victim.zip").exists() and (out / "round1" / "adversary.zip").exists()
    # Resuming with another config is refused (the rounds would mix two runs).
    other = _write(tmp_path / "other.yaml", {**TINY_HARDENING,
                                             "adversary_config": str(adversary_config)})
    with pytest.raises(ValueError, match="another run"):
        harden_rounds_command(2, shipped_policy_path("victim"), out, config=other, progress=False)


@pytest.mark.skipif(not shipped_policy_path("victim").exists(), reason="no shipped victim")
def test_ppo_harden_rounds_train_against_also_against_kinds(tmp_path: Path, monkeypatch) -> None:
    import csv
    import json

    from advtest.commands.train import harden_rounds_command

    monkeypatch.setattr("advtest.train.curves.DEFAULT_OUT", tmp_path / "curves")
    adversary_config = _write(tmp_path / "adv.yaml", TINY_ADVERSARY)
    ppo = {**TINY_VICTIM["ppo"], "total_timesteps": 256, "learning_rate": 1e-4,
           "log_std_init": -1.0}
    config = _write(tmp_path / "rounds.yaml", {
        "method": "ppo", "seed": 2, "n_envs": 1, "nominal_floor": 0.0, "keep": "last",
        "adversary_config": str(adversary_config), "also_against": ["random"], "ppo": ppo,
        "eval": {"episodes": 2, "every": 256, "final_episodes": 2}})
    out = tmp_path / "rounds"
    assert harden_rounds_command(1, shipped_policy_path("victim"), out, config=config,
                                 progress=False) == 0
    row = json.loads((out / "rounds.json").read_text())[0]
    assert row["also_against"] == ["random"] and row["victim_training"]["method"] == "PPO"
    with (out / "round1" / "victim.work" / "curve.csv").open() as handle:
        header = next(csv.reader(handle))
    fresh = str(out / "round1" / "adversary.zip")
    assert header[2:-1] == [fresh, "random", "none"]
    report = (out / "report.md").read_text()
    assert "(PPO) against every round's fresh adversary so far, `random`" in report
    assert "keeping the last weights" in report and "| the last weights |" in report


@pytest.mark.skipif(not shipped_policy_path("victim").exists(), reason="no shipped victim")
def test_ppo_hardening_smoke(tmp_path: Path, monkeypatch) -> None:
    from advtest.commands import train as commands

    monkeypatch.setattr("advtest.train.curves.DEFAULT_OUT", tmp_path / "curves")
    ppo = {**TINY_VICTIM["ppo"], "total_timesteps": 256, "learning_rate": 1e-4,
           "log_std_init": -1.0}
    config = _write(tmp_path / "ppo.yaml", {
        "method": "ppo", "seed": 2, "n_envs": 1, "nominal_floor": 0.0, "ppo": ppo,
        "eval": {"episodes": 2, "every": 256, "final_episodes": 2}})
    out = tmp_path / "ppo_hardened.zip"
    assert commands.harden_victim_command(shipped_policy_path("victim"), "random,none", out,
                                          config=config, progress=False) == 0
    entry = read_manifest(tmp_path)["ppo_hardened.zip"]
    assert entry["method"] == "ppo" and entry["env_steps"] == 256
    assert set(entry["eval_2"]) == {"random", "none"}
    assert (out.parent / "ppo_hardened_curve.csv").exists() and not (tmp_path / "curves").exists()


def test_ppo_hardening_keep_last_ships_the_last_weights(tmp_path: Path, monkeypatch) -> None:
    from stable_baselines3 import PPO

    from advtest.commands import train as commands

    monkeypatch.setattr("advtest.train.curves.DEFAULT_OUT", tmp_path / "curves")
    ppo = {**TINY_VICTIM["ppo"], "total_timesteps": 256, "learning_rate": 1e-3,
           "log_std_init": -1.0}
    settings = {"method": "ppo", "seed": 2, "n_envs": 1, "nominal_floor": 0.0, "ppo": ppo,
                "eval": {"episodes": 2, "every": 256, "final_episodes": 2}}
    init = shipped_policy_path("victim")
    shipped = {}
    for keep in ("best", "last"):
        # A floor of 2 scores every evaluation below the start's, so "best" keeps the start.
        config = _write(tmp_path / f"{keep}.yaml", {**settings, "keep": keep, "nominal_floor": 2})
        out = tmp_path / f"{keep}.zip"
        assert commands.harden_victim_command(init, "none", out, config=config,
                                              progress=False) == 0
        shipped[keep] = PPO.load(str(out), device="cpu").policy.state_dict()
    start = PPO.load(str(init), device="cpu").policy.state_dict()
    last = PPO.load(str(tmp_path / "last.work" / "last.zip"), device="cpu").policy.state_dict()
    weights = [k for k in start if k != "log_std"]
    assert all(bool((shipped["best"][k] == start[k]).all()) for k in weights)
    assert all(bool((shipped["last"][k] == last[k]).all()) for k in weights)
    assert any(not bool((shipped["last"][k] == start[k]).all()) for k in weights)
    assert read_manifest(tmp_path)["last.zip"]["kept"] == "the last weights"
    with pytest.raises(ValueError, match="DAgger keeps its best round"):
        commands.harden_victim_command(init, "none", tmp_path / "d.zip", progress=False,
                                       config=_write(tmp_path / "d.yaml", {**TINY_HARDENING,
                                                                           "keep": "last"}))
    with pytest.raises(ValueError, match="keep must be best or last"):
        commands.harden_victim_command(init, "none", tmp_path / "x.zip", progress=False,
                                       config=_write(tmp_path / "x.yaml", {**settings,
                                                                           "keep": "first"}))


def test_family_imitation_resumes_after_a_stop_during_a_fit(tmp_path: Path, monkeypatch) -> None:
    """Episodes collected before a stop are kept: the resumed run plays no round twice."""
    from advtest.train import victim as victim_module

    config = dict(TINY_VICTIM, scenarios=["scenarios/family/north_standard.yaml", "nominal"])
    config["ppo"] = dict(TINY_VICTIM["ppo"], total_timesteps=0)
    config = _write(tmp_path / "family.yaml", config)
    reference = victim_module.train_victim(config, tmp_path / "a.zip", progress=False)

    real_fit = victim_module.behaviour_clone
    calls = {"n": 0}

    def stop_in_the_second_fit(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt  # the session stops while fitting after DAgger round 1
        return real_fit(*args, **kwargs)

    monkeypatch.setattr(victim_module, "behaviour_clone", stop_in_the_second_fit)
    with pytest.raises(KeyboardInterrupt):
        victim_module.train_victim(config, tmp_path / "b.zip", progress=False)
    monkeypatch.setattr(victim_module, "behaviour_clone", real_fit)
    real_collect = victim_module.collect
    played: list[int] = []

    def counting_collect(*args, **kwargs):
        played.append(len(args[3]))
        return real_collect(*args, **kwargs)

    monkeypatch.setattr(victim_module, "collect", counting_collect)
    resumed = victim_module.train_victim(config, tmp_path / "b.zip", progress=False)
    assert played == []  # both rounds' episodes were on disk
    assert resumed["env_steps"] == reference["env_steps"]
    assert resumed["eval_by_scenario"].keys() == {"north_standard", "nominal"}


def test_curves_of_shipped_policies_go_to_reports_and_others_beside_out(tmp_path) -> None:
    from advtest.commands.train import curve_dir
    from advtest.paths import policies_dir
    from advtest.train import curves

    assert curve_dir(policies_dir() / "adversary_zero_sum.zip") == curves.DEFAULT_OUT
    assert curve_dir(tmp_path / "mine" / "adversary.zip") == tmp_path / "mine"


def test_plain_training_progress_counts_to_where_ppo_stops(monkeypatch, capsys) -> None:
    # PPO collects whole rollouts, so a 100-step budget runs 2 x 64 steps: the last line said
    # "128/100 steps (128%)".
    import gymnasium as gym
    from stable_baselines3 import PPO

    from advtest.train.common import learn_remaining

    monkeypatch.setenv("ADVTEST_PROGRESS", "plain")
    model = PPO("MlpPolicy", gym.make("CartPole-v1"), n_steps=64, batch_size=64, n_epochs=1,
                seed=0, device="cpu")
    assert learn_remaining(model, 100, 0, [], progress=True)
    lines = [line for line in capsys.readouterr().err.splitlines()
             if line.startswith("training: ")]
    assert model.num_timesteps == 128
    assert lines and lines[-1].startswith("training: 128/128 steps (100%)"), lines
