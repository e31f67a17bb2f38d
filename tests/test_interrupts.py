"""advtest.interrupts: an interrupt raised inside ``deferred()`` waits for the block's end."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import time
from pathlib import Path

import pytest

from advtest import interrupts


class Stop(KeyboardInterrupt):
    pass


def test_a_held_interrupt_is_raised_when_the_outermost_block_ends() -> None:
    done = []
    with pytest.raises(Stop):
        with interrupts.deferred():
            with interrupts.deferred():
                assert interrupts.deferring()
                interrupts.defer(Stop())
                interrupts.defer(KeyboardInterrupt())  # the first held one wins
                done.append("inner")
            done.append("outer")  # still runs: only the outermost end raises
    assert done == ["inner", "outer"] and not interrupts.deferring()
    with interrupts.deferred():  # nothing is left held for the next block
        pass


def test_the_cli_signal_handler_holds_back_inside_a_deferred_block(monkeypatch) -> None:
    from advtest import cli

    monkeypatch.setattr(cli, "_HANDLER_PID", [])
    monkeypatch.setattr(cli, "_SIGNAL_SEEN", [signal.SIGTERM])  # no re-delivery thread
    cli._SIGNAL_HANDLED.clear()
    for signum, raised in ((signal.SIGTERM, cli.Terminated), (signal.SIGINT, KeyboardInterrupt)):
        reached = False
        with pytest.raises(raised):
            with interrupts.deferred():
                cli._on_signal(signum, None)  # held: returns
                reached = True
        assert reached
        with pytest.raises(raised):
            cli._on_signal(signum, None)  # outside a block: raised at once


@pytest.fixture
def sigint_default():
    """SIGINT as in a terminal (a background test run may have it ignored)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_an_interrupt_swallowed_where_python_ignores_errors_is_delivered_again(
        monkeypatch, capsys, sigint_default, signum, code) -> None:
    # Swallowed without a word (an ``except BaseException: pass`` somewhere): the thread's
    # fallback delivers it again after REDELIVER_AFTER_S.
    from advtest import cli

    seen = []
    before = signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)

    def command(args):
        try:
            os.kill(os.getpid(), signum)
            time.sleep(0.5)  # the handler runs here (on the main thread)
        except KeyboardInterrupt as exc:
            seen.append((type(exc), time.monotonic()))
        try:
            for _ in range(1000):  # the command goes on; the interrupt must come again
                time.sleep(0.01)
        except KeyboardInterrupt:
            seen.append(("again", time.monotonic()))
            raise
        seen.append("finished")
        return 0

    monkeypatch.setattr(cli, "_dispatch", command)
    assert cli.main(["run", "adjacent_exit"]) == code
    (first, at), (again, at_again) = seen
    assert first is (cli.Terminated if signum == signal.SIGTERM else KeyboardInterrupt)
    assert again == "again"
    # Not while the first could still be unwinding, and not much later than the fallback.
    assert cli.REDELIVER_AFTER_S * 0.9 <= at_again - at <= cli.REDELIVER_AFTER_S + 3.0
    assert "records written so far are complete" in capsys.readouterr().err
    assert (signal.getsignal(signal.SIGTERM), signal.getsignal(signal.SIGINT)) == before


@pytest.mark.parametrize(("signum", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_an_interrupt_dropped_by_a_pymunk_callback_is_delivered_again_at_once(
        monkeypatch, capsys, sigint_default, signum, code) -> None:
    # cffi reports what a callback raises as unraisable and goes on; the hook delivers it again
    # at once, well before the thread's fallback would.
    import pymunk

    from advtest import cli

    space = pymunk.Space()
    for x, kind in ((0.0, 1), (1.0, 2)):
        body = pymunk.Body(1.0, 1.0)
        body.position = (x, 0.0)
        shape = pymunk.Circle(body, 1.0)
        shape.collision_type = kind
        space.add(body, shape)
    timeline = {}

    def begin(arbiter, space, data):
        timeline["sent"] = time.monotonic()
        os.kill(os.getpid(), signum)
        time.sleep(0.2)  # the handler raises here, inside the callback

    space.on_collision(1, 2, begin=begin)

    def command(args):
        try:
            space.step(0.01)  # the callback's exception is dropped by cffi
            timeline["stepped"] = True
            for _ in range(300):
                time.sleep(0.01)
        except KeyboardInterrupt:
            timeline["caught"] = time.monotonic()
            raise
        return 0

    monkeypatch.setattr(cli, "_dispatch", command)
    assert cli.main(["run", "adjacent_exit"]) == code
    assert timeline.get("stepped"), "the interrupt was not dropped inside the callback"
    assert timeline["caught"] - timeline["sent"] < cli.REDELIVER_AFTER_S / 2
    assert "Exception ignored" not in capsys.readouterr().err


def test_an_interrupt_swallowed_to_the_end_of_the_command_is_still_reported(
        monkeypatch, capsys) -> None:
    from advtest import cli

    monkeypatch.setattr(cli, "_redeliver", lambda signum, handled: None)  # every delivery swallowed

    def command(args):
        with contextlib.suppress(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.5)
        return 0

    monkeypatch.setattr(cli, "_dispatch", command)
    assert cli.main(["run", "adjacent_exit"]) == 143
    assert "terminated (SIGTERM) as the command ended" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "hint"), [
    (["run", "adjacent_exit"], "records written so far are complete (use --resume)"),
    (["attack", "adjacent_exit"], "the same command again continues from the last"),
    (["train", "adversary", "--reward", "safe", "--out", "x.zip"], "checkpoints are kept"),
    (["validate", "scenarios"], None),
])
def test_the_interrupt_message_says_how_that_command_continues(monkeypatch, capsys, argv,
                                                                hint) -> None:
    from advtest import cli

    def command(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "_dispatch", command)
    assert cli.main(argv) == 130
    err = capsys.readouterr().err
    assert err.startswith("advtest: interrupted")
    if hint is None:
        assert err.strip() == "advtest: interrupted"
    else:
        assert hint in err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="POSIX signals to a child")
@pytest.mark.parametrize(("name", "code"), [("SIGINT", 130), ("SIGTERM", 143)])
def test_the_signal_stress_script_runs_and_counts_exit_codes(capsys, name, code) -> None:
    # A smoke test of benchmarks/signal_stress.py (behind threat_model.md's figures): 3 trials
    # are far too few to catch a signal lost 1 time in 40; the tests above are for that.
    import _benchmarks

    signal_stress = _benchmarks.load("signal_stress")
    assert signal_stress.main(["--trials", "3", "--signal", name, "--seed", "1"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert f"exit codes {{{code}: 3}}" in line, line  # none lost (a lost one exits 0)


def test_a_signal_during_a_world_step_is_raised_as_the_step_ends(monkeypatch, capsys) -> None:
    # Raised inside a contact callback (or pymunk's wrapper around it), cffi would drop it: the
    # CLI's handler holds it over World.step instead, which raises it once the cars are synced.
    import dataclasses

    from advtest import cli
    from advtest.scenario import load_scenario, sample_layout
    from advtest.scenario.layout import EpisodeSettings, Pose
    from advtest.sim.world import World

    # Without the callbacks' own guard (it would catch an interrupt raised in their body).
    monkeypatch.setattr(World, "_guarded", lambda self, callback: callback)
    root = Path(__file__).resolve().parents[1]
    base = sample_layout(load_scenario(root / "scenarios" / "nominal.yaml"), 0)
    world = World(dataclasses.replace(base, parked=(), victim_start=Pose(41.0, 0.0, 0.0),
                                      episode=EpisodeSettings(control_hz=10)))
    redelivered = []
    monkeypatch.setattr(cli, "_redeliver", lambda signum, handled: None)
    monkeypatch.setattr(cli, "_deliver", lambda signum, handled: redelivered.append(signum))
    track = World._track_penetration
    sent = []

    def signal_inside(self, arbiter):
        if not sent:
            sent.append(self.physics_steps)
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)  # the handler runs here, inside the callback
        track(self, arbiter)

    monkeypatch.setattr(World, "_track_penetration", signal_inside)
    steps = []

    def command(args):
        for _ in range(100):  # full throttle into the east wall
            world.step((1.0, 0.0, 0.0, 0.0), ())
            steps.append(world.physics_steps)
        return 0

    monkeypatch.setattr(cli, "_dispatch", command)
    assert cli.main(["run", "adjacent_exit"]) == 143
    assert sent, "the car never touched the wall"
    assert redelivered == []  # held and raised by the step, not swallowed and delivered again
    assert "terminated (SIGTERM);" in capsys.readouterr().err
    # The step in which it came ran to its end (physics_steps counts once all have run).
    assert world.physics_steps > (steps[-1] if steps else 0)
