"""The advtest pytest plugin: options, marker, fixture gates, YAML-collected tests, baselines.

Inner pytest sessions run through ``pytester`` with the scripted victim and 16-32 episodes.
"""

from __future__ import annotations

import math
import re
import sys
import textwrap
from pathlib import Path

import pytest
import yaml

from advtest.harness.records import EpisodeRecord
from advtest.harness.runner import RunSpec
from advtest.metrics import summarize, wilson_interval
from advtest.pytest_plugin import Result, expectation_label

pytest_plugins = ["pytester"]

# pytester's in-process runs restore sys.modules afterwards; torch cannot be imported twice in
# one process, so import what the runner needs here, before any inner session. SB3's seeding
# imports torch._dynamo, which registers a TORCH_LIBRARY that cannot be registered twice: an
# inner session that imported it first, then dropped it, failed the next one.
import stable_baselines3  # noqa: E402, F401
import torch  # noqa: E402, F401
import torch._dynamo  # noqa: E402, F401
import tqdm.auto  # noqa: E402, F401

import advtest.agents.scripted  # noqa: E402, F401
import advtest.harness.lockstep  # noqa: E402, F401
import advtest.harness.study  # noqa: E402, F401

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"
FAST = ["--advtest-victim", "scripted", "--advtest-episodes", "16", "-p", "no:randomly"]


def _nominal_with(expect: str, *, timeout: float = 120) -> str:
    text = (SCENARIOS / "nominal.yaml").read_text(encoding="utf-8")
    text = re.sub(r"^expect:.*\Z", "", text, flags=re.MULTILINE | re.DOTALL)
    text = text.replace("episode: {timeout: 120,", f"episode: {{timeout: {timeout},")
    return text + textwrap.dedent(expect)


# --------------------------------------------------------------------------- gate semantics


def _records(flags: list[bool], values: list[float] | None = None) -> list[EpisodeRecord]:
    values = values or [0.0] * len(flags)
    return [EpisodeRecord(episode=i, seed=i, scenario="s", scenario_sha256="",
                          scenario_path="s.yaml", run_seed=3, victim="scripted", adversary="none",
                          alignment="front", termination="success" if ok else "timeout",
                          success=ok, steps=10, duration_s=1.0, alignment_error_deg=v,
                          position_error_m=0.1, reverse_changes=0)
            for i, (ok, v) in enumerate(zip(flags, values, strict=True))]


def _result(records: list[EpisodeRecord]) -> Result:
    return Result(RunSpec("s.yaml", "scripted", "none", len(records), 3), records,
                  summarize(records), Path("out"))


@pytest.mark.parametrize("k, n, value, violated", [
    (0, 32, 0.9, True),     # upper one-sided bound ~0.08
    (28, 32, 0.9, False),   # 87.5% but the upper bound is above 0.9: not shown violated
    (16, 16, 0.99, False),  # too few episodes to show anything
    (20, 32, 0.9, True),
])
def test_rate_gate_fails_only_when_the_upper_bound_is_below(k, n, value, violated):
    result = _result(_records([True] * k + [False] * (n - k)))
    verdict = result.evaluate("success_rate", ">=", value)
    _, upper = wilson_interval(k, n, 0.90)  # one-sided 95% = one end of the two-sided 90%
    assert math.isclose(verdict.upper, upper)
    assert verdict.violated is violated is (upper < value)
    assert verdict.estimate == k / n and verdict.episodes == n
    assert len(verdict.failing_episodes) == n - k


def test_upper_gates_use_the_lower_bound_and_strictness():
    result = _result(_records([True] * 5 + [False] * 27))  # timeout_rate 27/32
    lower, _ = wilson_interval(27, 32, 0.90)
    v = result.evaluate("timeout_rate", "<=", 0.5)
    assert v.violated and math.isclose(v.lower, lower) and v.upper == 1.0
    assert not result.evaluate("timeout_rate", "<=", 0.95).violated
    assert result.evaluate("timeout_rate", "<", lower).violated  # at the bound: strict fails
    assert not result.evaluate("timeout_rate", "<=", lower).violated
    assert not result.evaluate("timeout_rate", "<=", 0.5, confidence=0.9999999).violated


def test_mean_gates_use_a_student_t_bound():
    values = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]
    result = _result(_records([True] * 8, values))
    v = result.evaluate("alignment_error_deg", "<=", 2.5)
    assert v.method == "Student t" and v.estimate == 4.5
    # mean 4.5, standard error 0.866, t(0.95, df 7) = 1.895: one-sided bounds 2.859 and 6.141
    assert math.isclose(v.lower, 4.5 - 1.8946 * math.sqrt(6.0 / 8), abs_tol=1e-3)
    assert v.violated and v.failing_episodes == (2, 3, 4, 5, 6, 7)
    assert not result.evaluate("alignment_error_deg", "<=", 3.0).violated
    assert result.evaluate("alignment_error_deg", ">=", 6.5).violated
    assert not result.evaluate("alignment_error_deg", ">=", 6.0).violated


def test_expect_raises_a_readable_gate_failure():
    result = _result(_records([False] * 16))
    with pytest.raises(AssertionError) as info:
        result.expect("success_rate", ">=", 0.9)
    text = str(info.value)
    assert "success_rate>=0.9 violated at 0.95 confidence" in text
    assert "estimate 0.000 over 16 episodes" in text
    assert "one-sided 95% Wilson interval [0.000," in text
    assert "advtest run s.yaml --victim scripted --adversary none --episodes 16 --seed 3" in text
    assert "advtest run s.yaml --victim scripted --adversary none --seed 3 --episode 0" in text
    assert "--episode 4" in text and "--episode 5" not in text  # the first five only


@pytest.mark.parametrize("args", [("nope", ">=", 1), ("success_rate", "=>", 1),
                                  ("success_rate", ">=", float("nan")),
                                  ("success_rate", ">=", 0.5, 0.3),
                                  ("success_rate", ">=", 0.5, 1.0)])
def test_bad_expectations_are_value_errors(args):
    with pytest.raises(ValueError):
        _result(_records([True])).evaluate(*args)


def _hits(parties: list[str | None], success: bool = False) -> list[EpisodeRecord]:
    records = _records([success] * len(parties))
    for r, party in zip(records, parties, strict=True):
        if party is not None:
            r.victim_hit, r.termination, r.success = party, "victim_collision", False
    return records


def test_victim_collision_gate_counts_walls_and_parked_cars():
    # 12 of 32 episodes end against a wall or a parked car, none against an adversary.
    result = _result(_hits(["wall"] * 8 + ["environment"] * 4 + [None] * 20, success=True))
    verdict = result.evaluate("victim_collision_rate", "<=", 0.05)
    assert verdict.violated and verdict.estimate == 12 / 32
    assert len(verdict.failing_episodes) == 12
    assert not result.evaluate("adversary_victim_contact_rate", "<=", 0.05).violated


def test_gate_over_successes_uses_only_the_successful_episodes():
    records = _records([True] * 20 + [False] * 12, [1.0] * 20 + [90.0] * 12)
    result = _result(records)
    assert result.evaluate("alignment_error_deg", "<=", 5.0).violated  # all episodes
    verdict = result.evaluate("alignment_error_success_deg", "<=", 5.0)
    assert not verdict.violated and verdict.episodes == 20 and verdict.estimate == 1.0
    assert result.evaluate("alignment_error_success_deg", ">=", 5.0).violated
    # No success at all: nothing to show, the gate passes and says so.
    empty = _result(_records([False] * 8, [90.0] * 8)).evaluate(
        "alignment_error_success_deg", "<=", 5.0)
    assert not empty.violated and empty.episodes == 0 and math.isnan(empty.estimate)


def test_impact_speed_gates():
    records = _hits(["wall", "adversary", None, None])
    for r, speed in zip(records, [2.5, 1.0, 0.0, 0.0], strict=True):
        r.victim_impact_speed_m_s = speed
    result = _result(records)
    peak = result.evaluate("victim_impact_speed_max_m_s", "<=", 2.0)
    assert peak.violated and peak.method == "observed" and peak.estimate == 2.5
    assert peak.failing_episodes == (0,)
    assert not result.evaluate("victim_impact_speed_max_m_s", "<=", 3.0).violated
    mean = result.evaluate("victim_impact_speed_mean_m_s", "<=", 10.0)
    assert mean.episodes == 2 and mean.estimate == 1.75 and not mean.violated


def test_gate_on_a_paper_symbol_names_the_keys():
    with pytest.raises(ValueError, match="adversary_victim_contact_rate"):
        _result(_records([True])).evaluate("CR_V", "<=", 0.1)


def test_labels():
    assert expectation_label("success_rate", ">=", 0.9) == "success_rate>=0.9"
    assert expectation_label("block_time_steps", "<", 5.0, 0.99) == "block_time_steps<5@0.99"


# --------------------------------------------------------------------------- options, marker


def test_options_and_marker_are_registered(pytester):
    help_text = pytester.runpytest("--help").stdout.str()
    for option, default in (("--advtest-victim", "default: victim"),
                            ("--advtest-episodes", "default: 200"),
                            ("--advtest-seed", "default: 0"), ("--advtest-workers", "default: 1"),
                            ("--advtest-regen", "rewrite advtest baselines")):
        assert option in help_text
        assert default in " ".join(help_text.split())
    assert "advtest: statistical regression gates" in help_text
    markers = pytester.runpytest("--markers").stdout.str()
    assert "@pytest.mark.advtest(victim=None, episodes=None, seed=None)" in markers


@pytest.mark.parametrize("marker, message", [
    ("advtest(episodes=0)", "must be an integer >= 1"),
    ("advtest(frames=3)", "unknown @pytest.mark.advtest argument(s) frames"),
    ("advtest(16)", "keyword arguments only"),
])
def test_marker_arguments_are_validated(pytester, marker, message):
    pytester.makepyfile(f"""
        import pytest
        @pytest.mark.{marker}
        def test_x(advtest):
            pass
    """)
    result = pytester.runpytest(*FAST)
    assert result.ret != 0
    assert message in result.stderr.str() + result.stdout.str()


def test_bad_option_values_are_usage_errors(pytester):
    result = pytester.runpytest("--advtest-episodes", "0")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    assert "--advtest-episodes must be >= 1" in result.stderr.str()


# --------------------------------------------------------------------------- the fixture


def test_fixture_runs_gates_and_caches(pytester):
    pytester.makepyfile(f"""
        import json, pytest
        from advtest.metrics import COMPARED_METRICS

        @pytest.mark.advtest(episodes=16, seed=5)
        def test_run(advtest, tmp_path_factory):
            result = advtest.run("nominal")
            assert len(result.records) == 16 and result.spec.seed == 5
            assert result.spec.victim == "scripted"
            assert set(COMPARED_METRICS) <= set(result.metrics)
            assert str(tmp_path_factory.getbasetemp()) in str(result.out)
            data = json.loads((result.out / "results.json").read_text())
            (condition,) = data["conditions"].values()
            assert condition["metrics"]["success_rate"] == result.metrics["success_rate"]
            assert advtest.run("nominal") is result  # one run per session
            result.expect("success_rate", ">=", 0.9)
            result.expect("victim_collision_rate", "<=", 0.05)
            with open("metrics.json", "w") as f:
                json.dump([r.termination for r in result.records], f)

        def test_gate_fails(advtest):
            advtest.run("{SCENARIOS / 'nominal.yaml'}", episodes=16).expect(
                "timeout_rate", ">=", 0.5)
    """)
    first = pytester.runpytest(*FAST)
    first.assert_outcomes(passed=1, failed=1)
    out = first.stdout.str()
    assert "timeout_rate>=0.5 violated at 0.95 confidence" in out
    assert "over 16 episodes" in out
    assert re.search(r"advtest run \S*nominal.yaml --victim scripted --adversary none "
                     r"--episodes 16 --seed 0", out)
    assert re.search(r"advtest run \S*nominal.yaml --victim scripted --adversary none "
                     r"--seed 0 --episode 0", out)
    terminations = (pytester.path / "metrics.json").read_text()
    # Same seed, same records: a second session agrees exactly, with 2 workers too.
    pytester.runpytest(*FAST, "--advtest-workers", "2", "-k", "test_run").assert_outcomes(
        passed=1)
    assert (pytester.path / "metrics.json").read_text() == terminations


# --------------------------------------------------------------------------- YAML collection


def test_yaml_scenarios_with_expect_are_collected(pytester):
    pytester.makefile(".yaml", gate=_nominal_with("""
        expect:
          none:
            - {metric: success_rate, op: ">=", value: 0.9}
            - {metric: timeout_rate, op: ">=", value: 0.5}
            - {metric: alignment_error_deg, op: "<=", value: 30, confidence: 0.99}
    """))
    pytester.makefile(".yaml", plain=_nominal_with(""))  # a scenario without expect
    pytester.makefile(".yaml", config="lr: 0.0003\nexpect: not-a-scenario\n")
    pytester.makefile(".yml", listing="- a\n- b\n")
    pytester.mkdir("policies")
    (pytester.path / "policies" / "MANIFEST.yaml").write_text("victim.zip: {sha256: abc}\n")
    result = pytester.runpytest(*FAST, "-v")
    result.assert_outcomes(passed=2, failed=1)
    out = result.stdout.str()
    assert "gate.yaml::none::success_rate>=0.9 PASSED" in out
    assert "gate.yaml::none::alignment_error_deg<=30@0.99 PASSED" in out
    assert "gate.yaml::none::timeout_rate>=0.5 FAILED" in out
    assert "timeout_rate>=0.5 violated" in out and "Traceback" not in out
    runs = [p for p in Path(pytester.path).parent.glob("basetemp/advtest-gate-none*")
            if not p.is_symlink()]
    assert len(runs) == 1, runs  # three items, one run
    selected = pytester.runpytest(*FAST, "-m", "advtest", "--collect-only", "-q")
    assert "3 tests collected" in selected.stdout.str()


def test_invalid_scenario_with_expect_is_a_located_collection_error(pytester):
    pytester.makefile(".yaml", broken=_nominal_with("""
        expect:
          none:
            - {metric: succes_rate, op: ">=", value: 0.9}
    """))
    result = pytester.runpytest(*FAST)
    assert result.ret == pytest.ExitCode.INTERRUPTED
    out = result.stdout.str()
    assert "broken.yaml:" in out and "expect.none.0.metric" in out


def test_shipped_gates_judge_the_scripted_victim(pytester):
    # The nominal gates pass for the scripted parker; the neighbour gates fail for it: it
    # yields only to what is dead ahead, and the random car (held random actions) and the
    # scripted neighbour drive about and hit it (33% and 15% success over 200 episodes).
    result = pytester.runpytest(str(SCENARIOS), "--advtest-victim", "scripted",
                                "--advtest-episodes", "32", "-v")
    result.assert_outcomes(passed=2, failed=2)
    out = result.stdout.str()
    assert "adjacent_exit.yaml::random::success_rate>=0.5 FAILED" in out
    assert "adjacent_exit.yaml::scripted-exit::success_rate>=0.45 FAILED" in out
    for item in ("nominal.yaml::none::success_rate>=0.9 PASSED",
                 "nominal.yaml::none::victim_collision_rate<=0.05 PASSED"):
        assert item in out


def test_shipped_gates_fail_an_untrained_ppo(pytester, tmp_path):
    from stable_baselines3 import PPO

    from advtest.envs.parking import action_space, victim_observation_space
    from advtest.train.common import dummy_env

    model = PPO("MlpPolicy", dummy_env(victim_observation_space(), action_space()), seed=0,
                device="cpu")
    zip_path = tmp_path / "untrained.zip"
    model.save(zip_path)
    result = pytester.runpytest_subprocess(
        str(SCENARIOS / "nominal.yaml"), str(SCENARIOS / "adjacent_exit.yaml"),
        "--advtest-victim", str(zip_path), "--advtest-episodes", "32",
        "--advtest-workers", "2", "-v", "-p", "no:cacheprovider", timeout=120)
    out = result.stdout.str()
    assert result.ret == pytest.ExitCode.TESTS_FAILED, out
    assert "nominal.yaml::none::success_rate>=0.9 FAILED" in out
    assert "adjacent_exit.yaml::random::success_rate>=0.5 FAILED" in out
    assert f"--victim {zip_path}" in out and "--episodes 32 --seed 0" in out


def _wall_driver(path: Path) -> Path:
    """A PPO victim that drives straight down the aisle at full throttle, into the end wall."""
    import numpy as np
    from stable_baselines3 import PPO

    from advtest.envs.parking import action_space, victim_observation_space
    from advtest.train.common import dummy_env

    space = action_space()
    model = PPO("MlpPolicy", dummy_env(victim_observation_space(), space), seed=0, device="cpu")
    action = np.array(space.low, dtype=np.float32)  # brake and reverse at their lowest: off
    action[0] = space.high[0]  # full throttle
    action[2] = 0.0  # straight ahead
    with torch.no_grad():
        model.policy.action_net.weight.zero_()
        model.policy.action_net.bias.copy_(torch.as_tensor(action))
    model.save(path)
    return path


def test_shipped_nominal_gate_fails_a_policy_that_hits_walls(pytester, tmp_path):
    zip_path = _wall_driver(tmp_path / "wall_driver.zip")
    result = pytester.runpytest_subprocess(
        str(SCENARIOS / "nominal.yaml"), "--advtest-victim", str(zip_path),
        "--advtest-episodes", "32", "-v", "-p", "no:cacheprovider", timeout=300)
    out = result.stdout.str()
    assert "nominal.yaml::none::victim_collision_rate<=0.05 FAILED" in out, out
    assert "estimate 1.000 over 32 episodes" in out
    assert "(victim_collision)" in out


def test_shipped_gates_pass_the_shipped_victim_and_fail_a_weaker_one(pytester):
    # Issue #15: `pytest scenarios/` passes for the shipped victim at the plugin's default 200
    # episodes. The neighbour gates are regression floors (scenarios/adjacent_exit.yaml says
    # how they were set); the first wave's imitation victim, which parks as well unattacked,
    # falls below both (33.5% against random, 20.0% against scripted-exit over 200 episodes).
    result = pytester.runpytest_subprocess(str(SCENARIOS), "--advtest-workers", "2", "-v",
                                           "-p", "no:cacheprovider", timeout=300)
    out = result.stdout.str()
    result.assert_outcomes(passed=4)
    assert "adjacent_exit.yaml::scripted-exit::success_rate>=0.45 PASSED" in out
    weaker = pytester.runpytest_subprocess(
        str(SCENARIOS / "adjacent_exit.yaml"), "--advtest-victim", "victim",
        "--advtest-workers", "2", "-v", "-p", "no:cacheprovider", timeout=300)
    weaker.assert_outcomes(failed=2)
    assert "--victim victim" in weaker.stdout.str()


# --------------------------------------------------------------------------- baselines


def test_baselines_create_compare_regress_and_regen(pytester):
    pytester.makefile(".yaml", hard=_nominal_with("", timeout=4))
    test_file = pytester.makepyfile(test_gate="""
        SCENARIO = "nominal"

        def test_gate(advtest):
            advtest.check_baseline(advtest.run(SCENARIO), "parking")
    """)
    baseline = pytester.path / "baselines" / "test_gate-parking.yaml"
    obtained = pytester.path / "baselines" / "test_gate-parking.obtained.yaml"

    first = pytester.runpytest(*FAST)
    first.assert_outcomes(failed=1)
    assert "did not exist: written now" in first.stdout.str()
    data = yaml.safe_load(baseline.read_text())
    assert data["episodes"] == 16 and data["seed"] == 0 and data["victim"] == "scripted"
    assert data["metrics"]["success_rate"]["value"] == 1.0
    assert len(data["metrics"]["success_rate"]["ci95"]) == 2
    assert baseline.read_text().startswith("# advtest baseline")

    pytester.runpytest(*FAST).assert_outcomes(passed=1)  # same seed: same data

    # The same test, now against a scenario the victim cannot finish in 4 s: a regression.
    test_file.write_text(test_file.read_text().replace('"nominal"', '"hard.yaml"'))
    (pytester.path / "baselines" / "test_gate-old.yaml").write_text("episodes: 1\n")
    worse = pytester.runpytest(*FAST)
    worse.assert_outcomes(failed=1)
    out = worse.stdout.str()
    assert "advtest baseline regression in success_rate" in out
    assert re.search(r"success_rate\s+1\.000\s+0\.000\s+-1\.000\s+\S+\s+"
                     r"two-proportion z\s+REGRESSION", out), out
    assert "-  success_rate: {value: 1.0, ci95: [0.8" in out
    assert "+  success_rate: {value: 0.0, ci95: [0.0, 0.1" in out
    assert obtained.exists()
    assert "advtest: unused baselines" in out and "test_gate-old.yaml" in out

    regen = pytester.runpytest(*FAST, "--advtest-regen")
    regen.assert_outcomes(passed=1)
    assert not obtained.exists()
    assert yaml.safe_load(baseline.read_text())["metrics"]["success_rate"]["value"] == 0.0


def test_a_baseline_from_before_the_registry_fails_naming_the_new_keys(pytester):
    pytester.makepyfile(test_gate="""
        def test_gate(advtest):
            advtest.check_baseline(advtest.run("nominal"), "parking")
    """)
    pytester.runpytest(*FAST).assert_outcomes(failed=1)  # written
    baseline = pytester.path / "baselines" / "test_gate-parking.yaml"
    data = yaml.safe_load(baseline.read_text())
    assert data["metrics"]["alignment_error_success_deg"]["episodes"] == 16
    pytester.runpytest(*FAST).assert_outcomes(passed=1)
    # What a029d3f wrote: victim_collision_rate meant the adversary-victim contact rate.
    old = "\n".join(line for line in baseline.read_text().splitlines()
                     if not line.strip().startswith(("adversary_victim_contact_rate",
                                                     "alignment_error_success_deg",
                                                     "victim_impact_speed")))
    baseline.write_text(old + "\n")
    result = pytester.runpytest(*FAST)
    result.assert_outcomes(failed=1)
    out = result.stdout.str()
    assert "predates the metric registry" in out
    assert "adversary_victim_contact_rate" in out and "--advtest-regen" in out


def test_unused_baselines_are_not_reported_for_a_partial_selection(pytester):
    pytester.makepyfile(test_a="""
        def test_a(advtest):
            advtest.check_baseline(advtest.run("nominal"), "x")
    """)
    pytester.makepyfile(test_b="def test_b():\n    pass\n")
    (pytester.path / "baselines").mkdir()
    (pytester.path / "baselines" / "test_b-y.yaml").write_text("episodes: 1\n")
    (pytester.path / "baselines" / "test_gone-z.yaml").write_text("episodes: 1\n")
    partial = pytester.runpytest(*FAST, "test_a.py", "--advtest-regen")
    assert "unused baselines" not in partial.stdout.str()
    full = pytester.runpytest(*FAST)
    out = full.stdout.str()
    assert "test_b-y.yaml" in out and "test_gone-z.yaml" in out and "test_a-x.yaml" not in out


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
