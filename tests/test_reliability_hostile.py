"""The hostile-input corpus: handwritten (tests/hostile/) and generated files, Hypothesis.

Every hostile scenario is refused with located lines only, fast, by ``advtest validate`` and
by the pytest plugin's collection (F10, F14); record lines of any shape are a record or a
located ``RecordError`` (F7); any text in a Markdown code span stays one inert span (F9).
"""

from __future__ import annotations

import io
import json
import os
import re
import time
from dataclasses import asdict
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_reliability import _short_scenario

from advtest.commands.validate import validate_command
from advtest.harness.records import EpisodeRecord, RecordError, parse_record_line
from advtest.scenario.errors import MAX_SHOWN_PROBLEMS
from advtest.textsafe import code_span

pytest_plugins = ["pytester"]

HOSTILE = Path(__file__).resolve().parent / "hostile"
HANDWRITTEN = sorted(HOSTILE.glob("*.yaml"))
#: One located problem per line: ``file:line: ...`` or ``file: ...``.
LOCATED = re.compile(r"^[^\n]+?\.yaml(:\d+)?: \S")
MAX_VALIDATE_S = 5.0


def _generated(folder: Path) -> list[Path]:
    """Hostile files too large to keep in the repository."""
    files = {
        "deep_100k.yaml": "name: deep\ntarget: " + "[" * 100_000 + "]" * 100_000 + "\n",
        "deep_block.yaml": "name: deep\ntarget:\n" + "".join(
            " " * i + f"k{i}:\n" for i in range(1, 1000)),
        "huge_int.yaml": "name: big\ntarget: {index: " + "9" * 100_000 + "}\n",
        "unknown_100k.yaml": "name: x\ntarget: {index: 3}\n" + "".join(
            f"u{i}: 1\n" for i in range(100_000)),
        "list_520k.yaml": "name: x\ntarget: {index: 3}\nadversaries: [" + "1," * 519_999
                          + "1]\n",
        "twenty_mb.yaml": "name: x\ntarget: {index: 3}\ndescription: '" + "x" * 20_000_000
                          + "'\n",
    }
    paths = []
    for name, text in files.items():
        path = folder / name
        path.write_text(text, encoding="utf-8")
        paths.append(path)
    fifo = folder / "fifo.yaml"
    os.mkfifo(fifo)
    return [*paths, fifo]


@pytest.fixture(scope="module")
def generated(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    return _generated(tmp_path_factory.mktemp("hostile"))


def _check_refused(path: Path) -> list[str]:
    out, err = io.StringIO(), io.StringIO()
    start = time.monotonic()
    status = validate_command([str(path)], stdout=out, stderr=err)
    elapsed = time.monotonic() - start
    lines = err.getvalue().splitlines()
    assert status == 1 and not out.getvalue(), (path.name, out.getvalue())
    assert elapsed < MAX_VALIDATE_S, f"{path.name}: {elapsed:.1f} s"
    assert 1 <= len(lines) <= MAX_SHOWN_PROBLEMS + 1, (path.name, len(lines))
    for line in lines:
        assert line.startswith(str(path)) and LOCATED.match(line), line
        assert "Traceback" not in line
    return lines


@pytest.mark.parametrize("path", HANDWRITTEN, ids=[p.stem for p in HANDWRITTEN])
def test_handwritten_hostile_scenarios_are_refused_located(path: Path) -> None:
    _check_refused(path)
    assert not Path("/tmp/advtest_pwned").exists()


def test_generated_hostile_scenarios_are_refused_located(generated: list[Path]) -> None:
    for path in generated:
        lines = _check_refused(path)
        if path.name == "unknown_100k.yaml":
            assert "more than 20000 YAML values" in lines[0]
        if path.name == "fifo.yaml":
            assert lines == [f"{path}: not a regular file (a FIFO (named pipe))"]


def test_the_plugin_turns_every_hostile_file_into_one_collection_error(
        pytester: pytest.Pytester, generated: list[Path]) -> None:
    names = []
    expect = "\nexpect:\n  none:\n    - {metric: success_rate, op: '>=', value: 0.5}\n"
    for path in [*HANDWRITTEN, *generated]:
        if path.name == "fifo.yaml":
            continue  # below: made in place, never opened for a blocking read
        raw = path.read_bytes()
        if b"\ntarget:" not in raw and b"\nlot:" not in raw:
            raw += b"\ntarget: {index: 3}\n"
        name = f"h_{path.stem}.yaml"
        # The expect section first: the plugin reads only a scenario's worth of a file's head.
        (pytester.path / name).write_bytes(expect.lstrip().encode() + raw)
        names.append(name)
    os.mkfifo(pytester.path / "h_fifo.yaml")  # not collected, and the collection goes on
    start = time.monotonic()
    result = pytester.runpytest_subprocess("--collect-only", "-q", "-p", "no:randomly",
                                           "-p", "no:cacheprovider", timeout=120)
    assert time.monotonic() - start < 90
    out = result.stdout.str() + result.stderr.str()
    assert "INTERNALERROR" not in out, out[-3000:]
    assert "RecursionError" not in out and "Traceback" not in out, out[-3000:]
    for name in names:
        assert f"ERROR collecting {name}" in out, (name, out[-3000:])
        assert re.search(rf"{re.escape(name)}(:\d+)?: \S", out), name
    assert f"{len(names)} errors" in out


# --------------------------------------------------------------------------- records (F7)


def _real_record() -> dict:
    return asdict(EpisodeRecord(
        episode=0, seed=1, scenario="s", scenario_sha256="0" * 64, scenario_path="s.yaml",
        run_seed=0, victim="scripted", adversary="none", alignment="front",
        termination="timeout", success=False, steps=3, duration_s=0.3,
        alignment_error_deg=1.0, position_error_m=2.0, reverse_changes=0,
        trajectory={"dt_s": 0.1, "victim": [[0.0, 0.0, 0.0]], "adversaries": []}))


JSON = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=8),
    lambda children: st.lists(children, max_size=4) | st.dictionaries(
        st.text(max_size=8), children, max_size=4),
    max_leaves=12)
FIELDS = list(EpisodeRecord.__dataclass_fields__)


@settings(max_examples=200)
@given(st.one_of(JSON, st.fixed_dictionaries({}, optional={f: JSON for f in FIELDS})))
def test_any_json_line_is_a_record_or_a_located_error(value: object) -> None:
    line = json.dumps(value)
    try:
        record = parse_record_line(line, "e.jsonl", 7)
    except RecordError as exc:
        assert str(exc).startswith("e.jsonl:7: ") and "\n" not in str(exc)
    else:
        assert isinstance(record.episode, int) and isinstance(record.success, bool)


@settings(max_examples=200)
@given(st.sampled_from(FIELDS), JSON)
def test_a_real_record_with_one_field_replaced(field: str, value: object) -> None:
    data = {**_real_record(), field: value}
    try:
        record = parse_record_line(json.dumps(data), "e.jsonl", 1)
    except RecordError as exc:
        assert str(exc).startswith(("e.jsonl:1: not an episode record: field ",
                                    "e.jsonl:1: not valid JSON (Infinity",
                                    "e.jsonl:1: not valid JSON (-Infinity"))
    else:
        from advtest.metrics import summarize

        summarize([record])  # what passes validation, the metrics can digest


@settings(max_examples=100)
@given(st.binary(max_size=64))
def test_any_bytes_are_a_record_or_a_located_error(raw: bytes) -> None:
    try:
        parse_record_line(raw, "e.jsonl", 2)
    except RecordError as exc:
        assert str(exc).startswith("e.jsonl:2: ")


# --------------------------------------------------------------------------- Markdown (F9)


def _renderers() -> list:
    from markdown_it import MarkdownIt

    mdit = MarkdownIt("commonmark", {"html": True}).enable("table")
    renderers = [("markdown-it-py", mdit.render)]
    try:
        import cmarkgfm
        from cmarkgfm.cmark import Options
    except ImportError:
        pass
    else:
        renderers.append(("cmark-gfm", lambda text: cmarkgfm.github_flavored_markdown_to_html(
            text, options=Options.CMARK_OPT_UNSAFE)))
    return renderers


RENDERERS = _renderers()
HOSTILE_TEXT = st.text(st.sampled_from("`|\\<>&*_[]()!# \n\tax=\"'"), max_size=40) | st.text(
    # No NUL (U+FFFD in CommonMark) and no lone surrogates (not encodable text).
    st.characters(blacklist_characters="\x00", blacklist_categories=("Cs",)), max_size=30)


@settings(max_examples=300)
@given(HOSTILE_TEXT)
def test_a_code_span_cannot_be_closed_by_its_content(text: str) -> None:
    from html import unescape

    span = code_span(text)
    document = f"| a | b |\n|---|---|\n| x | {span} |\n"
    for name, render in RENDERERS:
        html = render(document)
        body = html.split("<tbody>", 1)[1]
        cells = re.findall(r"<td>(.*?)</td>", body, flags=re.S)
        assert len(cells) == 2, (name, text, span, html)
        shown = " ".join(text.split())
        if shown:
            match = re.fullmatch(r"<code>(.*)</code>", cells[1], flags=re.S)
            assert match, (name, text, span, cells[1])
            assert "<" not in match.group(1), (name, span, cells[1])
            assert unescape(match.group(1)) == shown, (name, span, cells[1])


def test_report_md_replay_commands_stay_inert(tmp_path: Path) -> None:
    from markdown_it import MarkdownIt

    from advtest.commands.study import run_command

    # A scenario path with backtick runs, a pipe and live-HTML payloads (F9).
    folder = tmp_path / "x``y`|<img src=x onerror=alert(1)>"
    folder.mkdir()
    scenario = _short_scenario(folder, name="inert")
    hostile = folder / "a``<img src=x onerror=alert(2)>``b.yaml"
    scenario.rename(hostile)
    out = tmp_path / "run"
    run_command(str(hostile), victim="scripted", adversary="random", episodes=4, seed=0,
                workers=1, backend="local", out=out, resume=False, address=None,
                progress=False)
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "onerror=alert(2)" in md  # the replay commands are there ...
    for name, render in [("markdown-it-py", MarkdownIt("commonmark", {"html": True})
                          .enable("table").render), *RENDERERS[1:]]:
        html = render(md)
        assert "<img src=x" not in html, name  # ... and inert
        assert len(re.findall("<img", html)) == len(re.findall(r"!\[", md)), name
