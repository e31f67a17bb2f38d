"""advtest.interrupts: an interrupt raised inside ``deferred()`` waits for the block's end."""

from __future__ import annotations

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


def test_the_cli_sigterm_handler_holds_back_inside_a_deferred_block(monkeypatch) -> None:
    from advtest import cli

    monkeypatch.setattr(cli, "_HANDLER_PID", [])
    cli._SIGTERM_HANDLED.set()  # no re-delivery thread in this test
    cli._SIGTERM_HANDLED.clear()
    cli._SIGTERM_SEEN.set()
    try:
        with pytest.raises(cli.Terminated):
            with interrupts.deferred():
                cli._on_sigterm(15, None)  # held: returns
                reached = True
        assert reached
        with pytest.raises(cli.Terminated):
            cli._on_sigterm(15, None)  # outside a block: raised at once
    finally:
        cli._SIGTERM_SEEN.clear()
