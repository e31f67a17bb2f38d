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
    # As in a pymunk contact callback (cffi drops what it raises): the first delivery is lost.
    from advtest import cli

    seen = []

    def command(args):
        try:
            os.kill(os.getpid(), signum)
            time.sleep(0.5)  # the handler runs here (on the main thread)
        except KeyboardInterrupt as exc:
            seen.append((type(exc), time.monotonic()))
        for _ in range(500):  # the command goes on; the interrupt must come again
            time.sleep(0.01)
        seen.append("finished")
        return 0

    monkeypatch.setattr(cli, "_dispatch", command)
    assert cli.main(["run", "adjacent_exit"]) == code
    first, at = seen[0]
    assert first is (cli.Terminated if signum == signal.SIGTERM else KeyboardInterrupt)
    assert "finished" not in seen
    assert "records written so far are complete" in capsys.readouterr().err
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_interrupt_swallowed_to_the_end_of_the_command_is_still_reported(
        monkeypatch, capsys) -> None:
    from advtest import cli

    monkeypatch.setattr(cli, "_redeliver", lambda signum: None)  # every delivery swallowed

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
def test_the_signal_stress_script_sees_every_signal_handled(capsys, name, code) -> None:
    # benchmarks/signal_stress.py behind threat_model.md's figures, on a few trials.
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        import signal_stress
    finally:
        sys.path.pop(0)
    assert signal_stress.main(["--trials", "3", "--signal", name, "--seed", "1"]) == 0
    line = capsys.readouterr().out.strip().splitlines()[-1]
    assert f"exit codes {{{code}: 3}}" in line, line  # none lost (a lost one exits 0)
