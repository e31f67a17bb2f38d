"""The ``advtest`` command line.

Argument parsing and dispatch only: every command's body is in ``advtest.commands`` (falsify's
in ``advtest.falsify``). Exit codes: 0 success; 1 invalid input (a one-line located message, no
traceback); 2 usage errors (argparse).

Imports of advtest's modules are inside the functions here, on purpose: a command's module is
imported only when that command runs, so that ``advtest --help`` and ``advtest validate`` load
none of torch, SB3, gymnasium, scipy or matplotlib (``tests/test_layers.py`` checks it), and the
error types below are imported only when an error is reported (``harness.runner`` pulls in
gymnasium, ``agents.policies`` numpy).
"""

from __future__ import annotations

import _thread
import argparse
import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from advtest import __version__, interrupts
from advtest.paths import DEFAULT_VICTIM


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _non_negative(text: str) -> int:
    value = int(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {value}")
    return value


def _add_run_options(p: argparse.ArgumentParser, *, episodes: int, out: str) -> None:
    p.add_argument("--victim", default=DEFAULT_VICTIM,
                   help="victim: shipped kind (victim_rl, victim, victim_family, hardened), "
                        "scripted, a .zip, an .onnx, or package.module:factory "
                        f"(default: {DEFAULT_VICTIM})")
    _add_play_options(p, "episodes per condition", episodes)
    p.add_argument("--out", type=Path, default=Path(out), help=f"output folder (default {out})")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted run in --out")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_trust_option(p)


def _add_play_options(p: argparse.ArgumentParser, what: str, episodes: int = 1000) -> None:
    """--episodes, --seed, --workers, --backend, --address."""
    p.add_argument("--episodes", type=_positive, default=episodes,
                   help=f"{what} (default {episodes})")
    p.add_argument("--seed", type=_non_negative, default=0, help="run seed (default 0)")
    p.add_argument("--workers", type=_positive, default=None,
                   help="worker processes (default: the core count)")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local worker processes or a Ray cluster (default local)")
    p.add_argument("--address", default=None, help="Ray cluster address (with --backend ray)")


def _add_trust_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--trust-policy", action="store_true",
                   help="allow stable-baselines3 to unpickle policy zips given by path that "
                        "cannot be loaded from their weights alone (runs code from the file; "
                        "same as ADVTEST_TRUST_POLICIES=1)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser (exposed for docs and tests)."""
    parser = argparse.ArgumentParser(
        prog="advtest",
        description="Scenario-based adversarial safety testing of automated-parking policies.")
    parser.add_argument("--version", action="version", version=f"advtest {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("validate", help="validate scenario YAML files or folders")
    p.add_argument("paths", nargs="+", help="scenario files or folders")

    p = sub.add_parser("show", help="draw a sampled layout of a scenario (.svg or .png)")
    p.add_argument("scenario", help="scenario file or shipped stem (nominal, adjacent_exit)")
    p.add_argument("--seed", type=_non_negative, default=0)
    p.add_argument("--out", type=Path, required=True, help="output .svg or .png")

    p = sub.add_parser("run", help="run a victim against a scenario's adversaries")
    p.add_argument("scenario", help="scenario file or shipped stem")
    p.add_argument("--adversary", default="none",
                   help="none, random, scripted-exit, zero-sum, safe (shipped: trained "
                        "against victim_rl in adjacent_exit), zero-sum-family, safe-family "
                        "(shipped: trained against victim_rl over scenarios/attack_family), a "
                        ".zip, or trained:zero-sum / trained:safe (trained against --victim in "
                        "this scenario, cached; see `advtest attack`) (default none)")
    p.add_argument("--episode", type=_non_negative, default=None,
                   help="replay only this episode index of the run (with the run's --seed)")
    _add_run_options(p, episodes=100, out="runs/latest")

    p = sub.add_parser("study", help="the paper's experiment on the shipped defaults "
                                     "(into a scratch folder)")
    _add_run_options(p, episodes=1000, out="runs/study")
    p.add_argument("--notes", type=Path, default=None,
                   help="markdown discussion to include in the report")
    p.add_argument("--publish-to", type=Path, default=None, metavar="DIR",
                   help="write the committed DIR under reports/ (not reports/study, which "
                        "`advtest publish` writes) from a clean git tree, recording its "
                        "commit: a study of another victim, e.g. reports/highway/study")

    p = sub.add_parser("publish", help="the study into the committed reports/study, with "
                                       "docs/study_notes.md (needs a clean git tree)")
    _add_play_options(p, "episodes per condition")
    p.add_argument("--resume", action="store_true",
                   help="continue an interrupted publish run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")

    p = sub.add_parser("family", help="victims on every member of a lot family (no adversary)")
    p.add_argument("--victim", action="append", default=None,
                   help=f"victim (as for run); repeat for several (default: {DEFAULT_VICTIM})")
    p.add_argument("--family", type=Path, default=Path("scenarios/family"),
                   help="folder of scenario files (default scenarios/family)")
    _add_play_options(p, "episodes per member and victim")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default runs/family; not with --publish)")
    p.add_argument("--publish", action="store_true",
                   help="write the committed reports/family (needs a clean git tree)")
    p.add_argument("--publish-to", type=Path, default=None, metavar="DIR",
                   help="write the committed DIR under reports/ instead (needs a clean git "
                        "tree), e.g. reports/highway/family")
    p.add_argument("--member", action="append", default=None, metavar="STEM",
                   help="play only this member of --family (repeat for several)")
    p.add_argument("--resume", action="store_true", help="continue an interrupted run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_trust_option(p)

    p = sub.add_parser("report", help="rebuild reports from run or study folders' records")
    p.add_argument("dirs", nargs="+", type=Path)
    p.add_argument("--baseline", type=Path, default=None,
                   help="folder to compare against (same scenario; other victims labelled)")
    p.add_argument("--compare", action="store_true",
                   help="put the runs side by side: each metric's change against the first "
                        "run and its significance")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: first dir)")

    p = sub.add_parser("train", help="train a victim or an adversary")
    tsub = p.add_subparsers(dest="role", required=True, metavar="ROLE")
    tv = tsub.add_parser("victim", help="train the victim (BC warm start + PPO)")
    tv.add_argument("--config", type=Path, default=None,
                    help="default configs/victim.yaml, with --against configs/hardening.yaml")
    tv.add_argument("--out", type=Path, default=Path("policies/victim.zip"))
    tv.add_argument("--init", type=Path, default=None, help="start from this victim zip")
    tv.add_argument("--against", default=None,
                    help="hardening: comma list of adversary kinds to fine-tune against "
                         "(e.g. safe,zero-sum,none)")
    tv.add_argument("--no-progress", action="store_true")
    ta = tsub.add_parser("adversary", help="train an adversary with PPO")
    ta.add_argument("--reward", choices=("zero-sum", "safe"), required=True)
    ta.add_argument("--config", type=Path, default=None,
                    help="hyper-parameters (default configs/adversary_<reward>.yaml)")
    ta.add_argument("--init", type=Path, default=None, help="start from this adversary zip")
    ta.add_argument("--victim", default=DEFAULT_VICTIM,
                    help=f"frozen victim (default: {DEFAULT_VICTIM})")
    ta.add_argument("--scenario", default="adjacent_exit")
    ta.add_argument("--out", type=Path, required=True)
    ta.add_argument("--no-progress", action="store_true")

    p = sub.add_parser("attack", help="train (or reuse from the cache) an adversary against "
                                      "this victim in this scenario")
    p.add_argument("scenario", help="scenario file or shipped stem")
    p.add_argument("--victim", default=DEFAULT_VICTIM,
                   help=f"victim kind or .zip (default: {DEFAULT_VICTIM})")
    p.add_argument("--reward", choices=("zero-sum", "safe"), default="zero-sum")
    p.add_argument("--config", type=Path, default=None,
                   help="training config (default: configs/attack_zero_sum.yaml for "
                        "zero-sum, configs/attack_safe.yaml for safe)")
    p.add_argument("--steps", type=_positive, default=None, help="PPO step budget override")
    p.add_argument("--seed", type=_non_negative, default=0, help="training seed offset")
    p.add_argument("--cache", type=Path, default=None,
                   help="cache folder (default $ADVTEST_CACHE or ~/.cache/advtest)")
    p.add_argument("--seeds", type=_positive, default=1,
                   help="train this many adversaries (seeds 0..K-1), keep the strongest on "
                        "held-out episodes")
    p.add_argument("--backend", choices=("local", "ray"), default="local",
                   help="local processes or Ray tasks (local Ray on 127.0.0.1, or --address)")
    p.add_argument("--address", default=None, help="Ray cluster address (or RAY_ADDRESS)")
    p.add_argument("--workers", type=_positive, default=1, help="parallel trainings")
    p.add_argument("--no-progress", action="store_true")

    p = sub.add_parser("falsify", help="search a scenario's distributions for victim failures")
    p.add_argument("scenario", help="scenario file or shipped stem")
    p.add_argument("--adversary", default="none", help="none, random, zero-sum, safe or a .zip")
    p.add_argument("--victim", default=DEFAULT_VICTIM,
                   help=f"victim kind or .zip (default: {DEFAULT_VICTIM})")
    p.add_argument("--max-examples", type=_positive, default=50)
    _add_trust_option(p)
    p.add_argument("--seed", type=_non_negative, default=0)
    p.add_argument("--out", type=Path, default=Path("runs/falsify"))
    p.add_argument("--fail-on-found", action="store_true",
                   help="exit 3 when a failure was found (for CI gates; default: exit 0)")

    p = sub.add_parser("estimate", help="estimate the victim's failure probability under the "
                                        "scenario's distributions (importance sampling)")
    p.add_argument("scenario", help="scenario file or shipped stem")
    p.add_argument("--victim", default=DEFAULT_VICTIM,
                   help=f"victim kind or .zip (default: {DEFAULT_VICTIM})")
    p.add_argument("--adversary", default="none", help="none, random, zero-sum, safe or a .zip")
    p.add_argument("--episodes", type=_positive, default=1000,
                   help="episodes in all, cross-entropy stages included (default 1000)")
    p.add_argument("--seed", type=_non_negative, default=0)
    p.add_argument("--method", choices=("is", "mc"), default="is",
                   help="is: importance sampling with a cross-entropy proposal (default); "
                        "mc: plain Monte Carlo, the episodes of `advtest run`")
    p.add_argument("--stages", type=_non_negative, default=None,
                   help="cross-entropy stages before the final one (default 4)")
    p.add_argument("--defensive", type=float, default=0.1,
                   help="nominal share of the proposal; weights stay below 1/this (default 0.1)")
    p.add_argument("--floor", type=float, default=None,
                   help="each parameter's own nominal share in its proposal, in [0, 1) "
                        "(default 0.3)")
    p.add_argument("--near-miss", action="store_true",
                   help="before the first failure, adapt toward the episodes that nearly fail "
                        "(default: stay nominal until a failure is found)")
    _add_trust_option(p)
    p.add_argument("--out", type=Path, default=Path("runs/estimate"))

    p = sub.add_parser("estimate-validate", help="check advtest estimate's importance sampling "
                                                 "against a plain Monte Carlo reference")
    p.add_argument("scenario", help="scenario file or shipped stem")
    p.add_argument("--victim", default="victim", help="victim kind or .zip (default shipped)")
    p.add_argument("--adversary", default="none", help="none, random, zero-sum, safe or a .zip")
    p.add_argument("--episodes", type=_positive, default=1000,
                   help="episodes per importance-sampling seed, CE stages included "
                        "(default 1000)")
    p.add_argument("--seeds", type=_positive, default=8, help="seeds 0..R-1 (default 8)")
    p.add_argument("--reference", type=Path, nargs="+", required=True,
                   help="estimate.json files of `advtest estimate SCENARIO --method mc` runs "
                        "(distinct seeds), pooled into the plain-MC reference")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default runs/estimate-validate; not with --publish)")
    p.add_argument("--publish", action="store_true",
                   help="write reports/search/estimate.json and .md (needs a clean git tree)")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")
    _add_trust_option(p)

    p = sub.add_parser("search-bench", help="compare corner-case search methods (random, "
                                            "falsify, CMA-ES, cross-entropy, VerifAI, "
                                            "learned adversaries) on one scenario and budget")
    p.add_argument("scenario", nargs="?", default="adjacent_exit",
                   help="scenario file or shipped stem (default adjacent_exit)")
    p.add_argument("--victim", default=DEFAULT_VICTIM,
                   help=f"victim kind or .zip (default: {DEFAULT_VICTIM})")
    p.add_argument("--adversary", default="none",
                   help="adversary of the search methods (default none)")
    p.add_argument("--budget", type=_positive, default=300,
                   help="simulated episodes per method and seed (default 300)")
    p.add_argument("--seeds", type=_positive, default=3, help="seeds 0..R-1 (default 3)")
    p.add_argument("--methods", default=None,
                   help="comma list of random, falsify, cma-es, cross-entropy, verifai-halton, "
                        "verifai-ce, verifai-sa, verifai-bo, zero-sum, safe (default all but "
                        "verifai-bo)")
    p.add_argument("--out", type=Path, default=None,
                   help="output folder (default runs/search; not with --publish)")
    p.add_argument("--publish", action="store_true",
                   help="write the committed reports/search (needs a clean git tree)")
    p.add_argument("--no-progress", action="store_true", help="no progress lines")
    _add_trust_option(p)

    p = sub.add_parser("harden", help="rounds of: train an adversary, fine-tune the victim")
    p.add_argument("--rounds", type=_positive, default=2)
    p.add_argument("--victim", type=Path, default=Path("policies/victim.zip"))
    p.add_argument("--out", type=Path, default=Path("reports/hardening"))
    p.add_argument("--config", type=Path, default=Path("configs/hardening_rounds.yaml"),
                   help="victim fine-tuning and fresh-adversary settings of every round")
    p.add_argument("--no-progress", action="store_true")

    p = sub.add_parser("spec", help="print the policy contract of a role (observation, action)")
    p.add_argument("role", choices=("victim", "adversary"))
    p.add_argument("--json", action="store_true", help="as JSON")

    p = sub.add_parser("export", help="export an SB3 policy zip to ONNX")
    p.add_argument("--onnx", required=True, metavar="ZIP",
                   help="policy: a .zip or a shipped kind (victim, hardened, zero-sum, safe)")
    p.add_argument("--out", type=Path, required=True, help="output .onnx file")
    _add_trust_option(p)

    p = sub.add_parser("bench", help="benchmarks against highway-env parking-v0")
    p.add_argument("--quick", action="store_true", help="a shorter, noisier run")
    p.add_argument("--pyperf", type=Path, metavar="PATH",
                   help="also write the timings as pyperf JSON (python -m pyperf compare_to)")
    p.add_argument("--json", type=Path, metavar="PATH", help="also write the figures as JSON")
    return parser


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived (``kill PID``, ``Popen.terminate()``, systemd): unwind as for Ctrl-C."""


_SIGNAL_HANDLED = threading.Event()  # set once main() has caught the interrupt
_SIGNAL_SEEN: list[int] = []  # the first SIGINT / SIGTERM of this command, once it came
_HANDLER_PID: list[int] = []  # the process that installed the handlers
#: Seconds before a signal is delivered again when nothing reported it swallowed (a last
#: resort: long enough for the unwinding it started to finish undisturbed).
REDELIVER_AFTER_S = 2.0


def _interrupt_for(signum: int) -> KeyboardInterrupt:
    return Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def _on_signal(signum: int, frame: object) -> None:
    """SIGINT and SIGTERM: raise in the main thread, and again if that was swallowed.

    Python raises a signal's exception wherever the main thread is. Where that is inside a
    pymunk contact callback (cffi), an at-fork hook or a ``__del__``, Python reports the
    exception as unraisable and goes on. So ``World.step`` holds interrupts back for the step
    (``interrupts.hold``: this handler then defers), ``_quiet_unraisable`` delivers a swallowed
    one again once the main thread has left the hook, and should some code swallow it without
    a word, a thread delivers it again every ``REDELIVER_AFTER_S`` until main() has caught it.
    """
    if _HANDLER_PID and os.getpid() != _HANDLER_PID[0]:
        # A forked worker, before its own handlers are set (a signal pending at the fork is
        # inherited): the run is going down, so go quietly.
        os._exit(128 + signum)
    if _SIGNAL_HANDLED.is_set():
        return  # already unwinding
    if not _SIGNAL_SEEN:
        # Started before it is noted: a second signal during the start starts its own.
        threading.Thread(target=_redeliver, args=(signum, _SIGNAL_HANDLED),
                         name="advtest-interrupt", daemon=True).start()
        _SIGNAL_SEEN.append(signum)
    if interrupts.deferring():  # e.g. starting worker processes: raised when that ends
        interrupts.defer(_interrupt_for(signum))
        return
    raise _interrupt_for(signum)


def _quiet_unraisable(hook: object) -> object:
    """An ``unraisablehook`` that delivers a swallowed interrupt again instead of printing it."""
    def quiet(unraisable: object) -> None:
        if _SIGNAL_SEEN and isinstance(getattr(unraisable, "exc_value", None),
                                       KeyboardInterrupt):
            _IN_HOOK[0] += 1
            try:
                if not _SIGNAL_HANDLED.is_set():
                    threading.Thread(target=_deliver_after_hook,
                                     args=(_SIGNAL_SEEN[0], _SIGNAL_HANDLED), daemon=True,
                                     name="advtest-interrupt-again").start()
            finally:
                _IN_HOOK[0] -= 1
            return
        hook(unraisable)  # type: ignore[operator]

    return quiet


_DELIVERY_LOCK = threading.Lock()  # a delivery again and its end (``_stop_delivering``)


def _deliver(signum: int, handled: threading.Event) -> None:
    with _DELIVERY_LOCK:
        if not handled.is_set():
            _thread.interrupt_main(signum)


#: Set while the main thread is in ``_quiet_unraisable``'s delivery: an interrupt raised in
#: the hook would be swallowed once more (and printed).
_IN_HOOK = [0]


def _deliver_after_hook(signum: int, handled: threading.Event) -> None:
    while _IN_HOOK[0] and not handled.is_set():
        time.sleep(0.001)
    _deliver(signum, handled)


def _redeliver(signum: int, handled: threading.Event) -> None:
    # ``handled`` is this command's event: a later main() in the same process has its own.
    while not handled.wait(REDELIVER_AFTER_S):
        _deliver(signum, handled)


def _stop_delivering() -> None:
    """No delivery after this; one made just before has its handler run here, by ours."""
    with _DELIVERY_LOCK:
        _SIGNAL_HANDLED.set()
    _run_pending_handlers()


def _run_pending_handlers() -> None:
    """Nothing: Python runs the handlers of pending signals as a Python function starts."""


#: Commands that checkpoint as they train, and resume when run again with the same arguments.
_RESUMED_BY_RERUN = ("train", "attack", "harden")


def _interrupted(args: argparse.Namespace, signum: int, when: str = "") -> int:
    """Say the command was stopped, and return its exit code (130 for SIGINT, 143 SIGTERM)."""
    _stop_delivering()
    what = "terminated (SIGTERM)" if signum == signal.SIGTERM else "interrupted"
    if when:
        kept = ""  # the command had finished
    elif hasattr(args, "resume"):
        kept = "; records written so far are complete (use --resume)"
    elif args.command in _RESUMED_BY_RERUN:
        kept = "; its checkpoints are kept (the same command again continues from the last)"
    else:
        kept = ""
    print(f"advtest: {what}{when}{kept}", file=sys.stderr)
    return 128 + signum


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``advtest`` console script."""
    global _SIGNAL_HANDLED
    args = build_parser().parse_args(argv)
    main_thread = threading.current_thread() is threading.main_thread()
    # SIGINT (Ctrl-C) and SIGTERM unwind the command: worker processes stopped, records so far
    # kept. A SIGINT that is ignored (a background job) stays ignored. What is replaced is
    # noted before it is, and replaced inside the try, so that a signal that comes at once
    # still finds every handler restored by the finally.
    previous: dict[int, Any] = {}
    previous_hook = sys.unraisablehook
    try:
        if main_thread:
            # A new event: a redelivery thread of an earlier call in this process keeps its own.
            _SIGNAL_HANDLED = threading.Event()
            _SIGNAL_SEEN.clear()
            _HANDLER_PID[:] = [os.getpid()]
            previous[signal.SIGTERM] = signal.getsignal(signal.SIGTERM)
            if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
                previous[signal.SIGINT] = signal.default_int_handler
            sys.unraisablehook = _quiet_unraisable(previous_hook)  # type: ignore[assignment]
            for signum in previous:
                signal.signal(signum, _on_signal)
        code = _dispatch(args)
        if main_thread and _SIGNAL_SEEN:
            # Every delivery of the signal was swallowed until the command ended: still
            # report it (a supervisor that sent SIGTERM expects 143).
            return _interrupted(args, _SIGNAL_SEEN[0],
                                f" as the command ended (it had finished: exit status {code})")
        return code
    except KeyboardInterrupt as exc:
        return _interrupted(args, signal.SIGTERM if isinstance(exc, Terminated)
                            else signal.SIGINT)
    except Exception as exc:  # noqa: BLE001 - user-facing errors become one clean line
        if main_thread and _SIGNAL_SEEN:  # e.g. a worker that went down with the run
            return _interrupted(args, _SIGNAL_SEEN[0])
        from advtest.agents.policies import PolicyError
        from advtest.harness.runner import RunError
        from advtest.provenance import DirtyTreeError
        from advtest.scenario.errors import ScenarioError

        # OSError, not only FileNotFoundError: an unwritable --out (a path under a file, a
        # read-only folder) is invalid input too, not a crash.
        if isinstance(exc, ScenarioError | PolicyError | RunError | OSError | ValueError
                      | DirtyTreeError):
            # One line per error (a ScenarioError: one line per located problem); wrapped
            # library messages (torch's load_state_dict) may span several.
            one_line = " ".join(str(exc).split())
            print(f"advtest: {one_line}" if not isinstance(exc, ScenarioError) else str(exc),
                  file=sys.stderr)
            return 1
        raise
    finally:
        if main_thread:
            _stop_delivering()  # before our handlers go, so that none is left pending
            for signum, handler in previous.items():
                signal.signal(signum, handler)
            sys.unraisablehook = previous_hook


def _dispatch(args: argparse.Namespace) -> int:
    """Run the command's body in ``advtest.commands`` (each imported only when it runs)."""
    if getattr(args, "trust_policy", False):
        from advtest.agents.policies import TRUST_ENV

        os.environ[TRUST_ENV] = "1"  # read by every loader, worker processes included
    if args.command == "validate":
        from advtest.commands import validate

        return validate.from_args(args)
    if args.command == "show":
        from advtest.commands import show

        return show.from_args(args)
    if args.command in ("run", "study", "publish"):
        from advtest.commands import study

        return {"run": study.run_from_args, "study": study.study_from_args,
                "publish": study.publish_from_args}[args.command](args)
    if args.command == "family":
        from advtest.commands import family

        return family.from_args(args)
    if args.command == "report":
        from advtest.commands import report

        return report.from_args(args)
    if args.command in ("train", "harden"):
        from advtest.commands import train

        return train.train_from_args(args) if args.command == "train" else (
            train.harden_from_args(args))
    if args.command == "attack":
        from advtest.commands import attack

        return attack.from_args(args)
    if args.command == "falsify":
        from advtest.falsify import falsify_command

        return falsify_command(args.scenario, adversary=args.adversary, victim=args.victim,
                               max_examples=args.max_examples, seed=args.seed, out=args.out,
                               fail_on_found=args.fail_on_found)
    if args.command == "estimate":
        from advtest.estimate import Settings, estimate_command

        if not 0.0 < args.defensive <= 1.0:
            print(f"advtest: --defensive must be in (0, 1], got {args.defensive}",
                  file=sys.stderr)
            return 1
        if args.floor is not None and not 0.0 <= args.floor < 1.0:
            print(f"advtest: --floor must be in [0, 1), got {args.floor}", file=sys.stderr)
            return 1
        given = {"stages": args.stages, "floor": args.floor}
        settings = Settings(defensive=args.defensive, near_miss=args.near_miss,
                            **{k: v for k, v in given.items() if v is not None})
        return estimate_command(args.scenario, victim=args.victim, adversary=args.adversary,
                                episodes=args.episodes, seed=args.seed, method=args.method,
                                out=args.out, settings=settings)
    if args.command == "estimate-validate":
        from advtest.commands import estimate_validate

        return estimate_validate.from_args(args)
    if args.command == "search-bench":
        from advtest.commands import search_bench

        return search_bench.from_args(args)
    if args.command == "spec":
        from advtest.commands import spec

        return spec.from_args(args)
    if args.command == "export":
        from advtest.commands import export

        return export.from_args(args)
    if args.command == "bench":
        from advtest.commands import bench

        return bench.from_args(args)
    raise AssertionError(args.command)


def entry() -> None:
    """The ``advtest`` console script (and ``python -m advtest.cli``): :func:`main`, then exit.

    After an interruption (exit 130 or 143: the records so far are flushed, the worker processes
    told to stop) the process ends at once rather than through the interpreter's shutdown, which
    joins the process pool's manager thread: SIGTERM during the pool's start could leave a worker
    that never takes its stop sentinel, and the run then hung at exit (1 in 10 under load in
    the fault matrix). Workers die with their parent (``die_with_parent``); a local Ray instance
    is shut down first.
    """
    code = main()
    if code in (130, 143):
        ray = sys.modules.get("ray")
        if ray is not None and getattr(ray, "is_initialized", lambda: False)():
            with contextlib.suppress(Exception):
                ray.shutdown()
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(Exception):
                stream.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
