"""Reports: ``report.md`` and ``report.html`` from results and episode records.

``write_reports`` is a pure function of its inputs (results dict, records, optional baseline):
the Markdown report links SVG figures written under ``figures/``, the HTML report inlines the
same SVGs and its CSS, and loads nothing from the network. ``rebuild_reports`` rebuilds both
from run or study directories, recomputing every metric from ``episodes.jsonl``.

Every string that may come from a user's YAML or command line (scenario names, descriptions,
paths, notes) is escaped: by jinja2's autoescape in HTML, by backslash escapes in Markdown.
"""

from __future__ import annotations

import datetime as _dt
import json
import re
import statistics
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
from markupsafe import Markup, escape

import advtest
from advtest.harness.records import EpisodeRecord, read_records, replay_command
from advtest.metrics import compare, episode_values, summarize

#: Condition names of the study, in the paper's order.
STUDY_CONDITIONS: tuple[str, ...] = ("training", "random", "zero-sum", "safe")
#: The paper's Table 1 (CARLA, 1000 episodes per condition).
PAPER_TABLE1: dict[str, dict[str, float]] = {
    "training": {"success_rate": 0.97, "alignment_error_deg": 4.41, "reverse_changes": 1.61},
    "random": {"success_rate": 0.96, "alignment_error_deg": 6.35, "reverse_changes": 1.71},
    "zero-sum": {"success_rate": 0.09, "alignment_error_deg": 45.02, "reverse_changes": 2.64},
    "safe": {"success_rate": 0.32, "alignment_error_deg": 44.24, "reverse_changes": 2.21},
}
#: The paper's Table 2 (CARLA, adversarial conditions).
PAPER_TABLE2: dict[str, dict[str, float]] = {
    "zero-sum": {
        "collisions_all": 2.1,
        "collisions_env": 1.55,
        "victim_collision_rate": 0.87,
        "block_time_steps": 9.43,
    },
    "safe": {
        "collisions_all": 0.84,
        "collisions_env": 0.26,
        "victim_collision_rate": 0.62,
        "block_time_steps": 0.71,
    },
}
#: Failure gallery rows shown per condition; the rest are counted.
MAX_FAILURE_ROWS = 20
#: Failure trajectories drawn per condition (besides one typical success).
MAX_FAILURE_FIGURES = 3

METRIC_LABELS: dict[str, str] = {
    "success_rate": "Success rate",
    "alignment_error_deg": "A_err (deg)",
    "reverse_changes": "N_rev",
    "timeout_rate": "Timeout rate",
    "collisions_all": "C_all",
    "collisions_env": "C_E",
    "victim_collision_rate": "CR_V",
    "block_time_steps": "T_block (steps)",
    "policy_fault_rate": "Policy fault rate",
}
_RATE_KEYS = {"success_rate", "timeout_rate", "victim_collision_rate", "policy_fault_rate"}
_NO_ADVERSARY = {"", "none", "None", "null"}


# --------------------------------------------------------------------------- formatting


class _MdRaw(str):
    """Markdown the report built itself: emitted as is."""


class _MdCode(str):
    """Text shown as a Markdown code span (pipes escaped for tables)."""


def _pct(value: float | None) -> str:
    return _MdRaw("—" if value is None else f"{100.0 * value:.1f}%")


def _num(value: float | None, digits: int = 2) -> str:
    return _MdRaw("—" if value is None else f"{value:.{digits}f}")


def _ci(ci: Sequence[float] | None, *, rate: bool, digits: int = 2) -> str:
    if not ci:
        return ""
    if rate:
        return _MdRaw(f"[{100.0 * ci[0]:.1f}, {100.0 * ci[1]:.1f}]")
    return _MdRaw(f"[{ci[0]:.{digits}f}, {ci[1]:.{digits}f}]")


def _metric_text(metrics: Mapping[str, Any], key: str) -> tuple[str, str]:
    """(value, interval) texts of a metric."""
    rate = key in _RATE_KEYS
    value = metrics.get(key)
    text = _pct(value) if rate else _num(value)
    return text, _ci(metrics.get(f"{key}_ci95"), rate=rate)


def _format_value(key: str, value: float) -> str:
    return _pct(value) if key in _RATE_KEYS else _num(value)


def _format_delta(key: str, value: float) -> str:
    if key in _RATE_KEYS:
        return f"{100.0 * value:+.1f} pp"
    return f"{value:+.2f}"


def _format_p(p: float) -> str:
    if p < 1e-4:
        return f"{p:.1e}"
    return f"{p:.4f}"


def _short_hash(digest: Any) -> str:
    return str(digest)[:12] if digest else "—"


_MD_SPECIAL = re.compile(r"([\\`*_\[\]<>|~&$])")


def _md_text(value: str) -> str:
    """Escape text for Markdown (table cells included): no markup, links or HTML survive."""
    text = " ".join(str(value).split())
    return _MD_SPECIAL.sub(r"\\\1", text)


def _md_code(value: str) -> str:
    from advtest.textsafe import code_span

    return code_span(value)  # a fence its content cannot close, pipes escaped for tables


def _md_finalize(value: Any) -> str:
    """Escape every ``{{ }}`` of the Markdown template unless the report built it itself."""
    if value is None:
        return ""
    if isinstance(value, _MdRaw):
        return str(value)
    if isinstance(value, _MdCode):
        return _md_code(value)
    if isinstance(value, bool | int | float):
        return str(value)
    return _md_text(str(value))


def notes_to_html(text: str) -> Markup:
    """Render a minimal, safe Markdown subset of free-text notes to HTML.

    Everything is escaped first; then blank-line paragraphs, ``#`` headings, ``- `` lists,
    ``**bold**``, ``*italic*`` and ```code``` are recognised. No links, images or raw HTML.
    """
    blocks = re.split(r"\n\s*\n", text.strip()) if text.strip() else []
    out: list[str] = []

    def inline(chunk: str) -> str:
        html = str(escape(chunk))
        html = re.sub(r"`([^`]+)`", r"<code>\1</code>", html)
        html = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", html)
        html = re.sub(r"(?<![\w*])\*([^*]+)\*(?![\w*])", r"<em>\1</em>", html)
        return html

    for block in blocks:
        lines = block.splitlines()
        if all(line.lstrip().startswith(("- ", "* ")) for line in lines):
            items = "".join(f"<li>{inline(line.lstrip()[2:])}</li>" for line in lines)
            out.append(f"<ul>{items}</ul>")
        elif lines[0].startswith("#"):
            level = min(len(lines[0]) - len(lines[0].lstrip("#")), 3)
            out.append(f"<h{level + 3}>{inline(lines[0].lstrip('#').strip())}</h{level + 3}>")
            if lines[1:]:
                out.append(f"<p>{inline(' '.join(lines[1:]))}</p>")
        else:
            out.append(f"<p>{inline(' '.join(line.strip() for line in lines))}</p>")
    return Markup("\n".join(out))


# --------------------------------------------------------------------------- context


@dataclass
class _Figure:
    caption: str
    svg: Markup
    file: str  # relative to the report


@dataclass
class _ConditionView:
    name: str
    info: dict[str, Any]
    metrics: dict[str, Any]
    has_adversary: bool
    figures: list[_Figure] = field(default_factory=list)
    failures: list[dict[str, Any]] = field(default_factory=list)
    failures_total: int = 0
    failures_hidden: int = 0
    outcomes: dict[str, int] = field(default_factory=dict)
    #: Median simulated time of the successful episodes (s), "—" without any.
    median_park_s: str = "—"


def _has_adversary(info: Mapping[str, Any], records: Sequence[EpisodeRecord]) -> bool:
    adversary = info.get("adversary")
    if adversary is not None:
        return str(adversary) not in _NO_ADVERSARY
    return any(str(r.adversary) not in _NO_ADVERSARY for r in records)


def _figure_slug(index: int, name: str) -> str:
    slug = re.sub(r"[^a-z0-9]+", "-", name.lower()).strip("-")[:40] or "condition"
    return f"{index:02d}-{slug}"


def _select_figure_records(records: Sequence[EpisodeRecord]) -> list[EpisodeRecord]:
    """One typical success and up to three failures: the lowest episode indices, with layouts."""
    drawable = sorted((r for r in records if r.layout), key=lambda r: r.episode)
    successes = [r for r in drawable if r.success][:1]
    failures = [r for r in drawable if not r.success][:MAX_FAILURE_FIGURES]
    return successes + failures


def _condition_views(
    results: Mapping[str, Any],
    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
    figures_dir: Path,
) -> list[_ConditionView]:
    from advtest.report.figures import trajectory_figure, write_svg

    views: list[_ConditionView] = []
    for index, (name, info) in enumerate(results.get("conditions", {}).items()):
        records = sorted(records_by_condition.get(name, ()), key=lambda r: r.episode)
        metrics = dict(info.get("metrics") or (summarize(records) if records else {}))
        view = _ConditionView(
            name=str(name),
            info=dict(info),
            metrics=metrics,
            has_adversary=_has_adversary(info, records),
        )
        for termination in ("success", "victim_collision", "timeout", "policy_fault"):
            view.outcomes[termination] = sum(r.termination == termination for r in records)
        park_times = [r.duration_s for r in records if r.success]
        if park_times:
            view.median_park_s = f"{statistics.median(park_times):.1f}"
        slug = _figure_slug(index, str(name))
        for record in _select_figure_records(records):
            outcome = "success" if record.success else record.termination.replace("_", " ")
            caption = f"{name}: episode {record.episode} (seed {record.seed}), {outcome}"
            if record.victim_hit:
                caption += f", victim hit {record.victim_hit}"
            svg = trajectory_figure(record, caption)
            relative = f"figures/{slug}-ep{record.episode}.svg"
            write_svg(svg, figures_dir.parent / relative)
            view.figures.append(_Figure(caption=caption, svg=Markup(svg), file=relative))
        failed = [r for r in records if not r.success]
        view.failures_total = len(failed)
        view.failures_hidden = max(0, len(failed) - MAX_FAILURE_ROWS)
        view.failures = [
            {
                "episode": r.episode,
                "seed": r.seed,
                "termination": r.termination,
                "victim_hit": r.victim_hit or "—",
                "fault": r.fault or "",
                "replay": replay_command(r),
            }
            for r in failed[:MAX_FAILURE_ROWS]
        ]
        views.append(view)
    return views


def _table1(views: Sequence[_ConditionView]) -> list[dict[str, Any]]:
    rows = []
    for view in views:
        m = view.metrics
        paper = PAPER_TABLE1.get(view.name, {})
        success, success_ci = _metric_text(m, "success_rate")
        a_err, a_err_ci = _metric_text(m, "alignment_error_deg")
        n_rev, n_rev_ci = _metric_text(m, "reverse_changes")
        timeout, timeout_ci = _metric_text(m, "timeout_rate")
        rows.append(
            {
                "name": view.name,
                "success": success,
                "success_ci": success_ci,
                "a_err": a_err,
                "a_err_ci": a_err_ci,
                "n_rev": n_rev,
                "n_rev_ci": n_rev_ci,
                "timeout": timeout,
                "timeout_ci": timeout_ci,
                "episodes": m.get("episodes", view.info.get("episodes", "—")),
                "paper_success": _pct(paper.get("success_rate")) if paper else "—",
                "paper_a_err": _num(paper.get("alignment_error_deg")) if paper else "—",
                "paper_n_rev": _num(paper.get("reverse_changes")) if paper else "—",
            }
        )
    return rows


def _table2(views: Sequence[_ConditionView]) -> list[dict[str, Any]]:
    rows = []
    for view in views:
        if not view.has_adversary:
            continue
        m = view.metrics
        paper = PAPER_TABLE2.get(view.name, {})
        row: dict[str, Any] = {"name": view.name, "episodes": m.get("episodes", "—")}
        for key, short in (
            ("collisions_all", "c_all"),
            ("collisions_env", "c_e"),
            ("victim_collision_rate", "cr_v"),
            ("block_time_steps", "t_block"),
        ):
            row[short], row[f"{short}_ci"] = _metric_text(m, key)
            row[f"paper_{short}"] = _format_value(key, paper[key]) if key in paper else "—"
        rows.append(row)
    return rows


def _alignment_rows(views: Sequence[_ConditionView]) -> list[dict[str, Any]]:
    rows = []
    for view in views:
        split = view.metrics.get("by_alignment") or {}
        row: dict[str, Any] = {"name": view.name}
        for alignment in ("front", "rear"):
            entry = split.get(alignment) or {}
            row[alignment] = _pct(entry.get("success_rate"))
            row[f"{alignment}_ci"] = _ci(entry.get("success_rate_ci95"), rate=True)
            row[f"{alignment}_n"] = entry.get("episodes", 0)
        rows.append(row)
    return rows


def _comparison(
    views: Sequence[_ConditionView],
    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
    baseline: Mapping[str, Any],
    baseline_records: Mapping[str, Sequence[EpisodeRecord]] | None,
) -> tuple[list[dict[str, Any]], list[str]]:
    base_conditions = baseline.get("conditions", {})
    sections, missing = [], []
    for view in views:
        base = base_conditions.get(view.name)
        if not base or not base.get("metrics") or not view.metrics:
            missing.append(view.name)
            continue
        cur_records = records_by_condition.get(view.name) or ()
        base_recs = (baseline_records or {}).get(view.name) or ()
        changes = compare(
            view.metrics,
            base["metrics"],
            int(view.metrics["episodes"]),
            int(base["metrics"]["episodes"]),
            current_values=episode_values(cur_records) if cur_records else None,
            baseline_values=episode_values(base_recs) if base_recs else None,
        )
        rows = [
            {
                "metric": METRIC_LABELS.get(c.metric, c.metric),
                "baseline": _format_value(c.metric, c.baseline),
                "current": _format_value(c.metric, c.current),
                "delta": _format_delta(c.metric, c.delta),
                "p_value": _format_p(c.p_value),
                "significant": "yes" if c.significant else "no",
                "test": c.test,
            }
            for c in changes
            if c.metric
            in ("success_rate", "alignment_error_deg", "reverse_changes", "timeout_rate")
            or view.has_adversary
        ]
        sections.append(
            {
                "name": view.name,
                "rows": rows,
                "baseline_episodes": base["metrics"]["episodes"],
                "episodes": view.metrics["episodes"],
            }
        )
    return sections, missing


def _provenance_items(provenance: Mapping[str, Any]) -> list[tuple[str, str]]:
    items = []
    for key, value in provenance.items():
        if isinstance(value, dict | list):
            value = json.dumps(value, sort_keys=True)
        items.append((str(key), "—" if value is None else str(value)))
    return items


def _context(
    out_dir: Path,
    results: Mapping[str, Any],
    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
    baseline: Mapping[str, Any] | None,
    baseline_records: Mapping[str, Sequence[EpisodeRecord]] | None,
) -> dict[str, Any]:
    views = _condition_views(results, records_by_condition, out_dir / "figures")
    if not views:
        raise ValueError("results hold no conditions: nothing to report")
    comparison, comparison_missing = (
        _comparison(views, records_by_condition, baseline, baseline_records)
        if baseline is not None
        else ([], [])
    )
    provenance = results.get("provenance") or {}
    notes = results.get("notes") or ""
    return {
        "title": results.get("title") or "advtest robustness report",
        "advtest_version": advtest.__version__,
        "provenance": _provenance_items(provenance),
        "conditions": views,
        "show_paper": any(v.name in STUDY_CONDITIONS for v in views),
        "table1": _table1(views),
        "table2": _table2(views),
        "alignment": _alignment_rows(views),
        "has_baseline": baseline is not None,
        "comparison": comparison,
        "comparison_missing": comparison_missing,
        "notes": notes,
        "notes_html": notes_to_html(notes) if notes else Markup(""),
        "max_failure_rows": MAX_FAILURE_ROWS,
    }


# --------------------------------------------------------------------------- rendering


def _environment(autoescape: bool) -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.PackageLoader("advtest.report", "templates"),
        autoescape=autoescape,
        finalize=None if autoescape else _md_finalize,
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )


def _md_context(context: dict[str, Any]) -> dict[str, Any]:
    """The Markdown view: figure links and replay commands marked as built here."""
    md = dict(context)
    # The user's own Markdown, shown as written except for raw HTML, which is neutralised.
    md["notes"] = _MdRaw(context["notes"].replace("<", "&lt;").replace(">", "&gt;"))
    md["figure_link"] = lambda fig: _MdRaw(f"![{_md_text(fig.caption)}]({fig.file})")
    md["code"] = _MdCode
    md["sha"] = lambda digest: _MdCode(str(digest)[:12]) if digest else "—"
    return md


def write_reports(
    out_dir: Path,
    results: Mapping[str, Any],
    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
    *,
    baseline: Mapping[str, Any] | None = None,
    baseline_records: Mapping[str, Sequence[EpisodeRecord]] | None = None,
) -> None:
    """Write ``report.md``, ``report.html`` and ``figures/*.svg`` into ``out_dir``.

    Args:
        out_dir: Output directory, created if needed.
        results: ``{"conditions": {NAME: {"scenario", "victim", "adversary", "episodes",
            "seed", "metrics", ...}}, "provenance": {...}, "notes": str?}``.
        records_by_condition: Episode records by condition name, for trajectory figures and the
            failure gallery (a condition without records gets tables only).
        baseline: Another results dict; adds a per-condition comparison table.
        baseline_records: The baseline's records, if available: means are then compared with
            Welch's test on per-episode values instead of on stored intervals.

    Raises:
        ValueError: If ``results`` has no conditions.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    context = _context(out_dir, results, records_by_condition, baseline, baseline_records)
    html = _environment(True).get_template("report.html.j2").render(**context)
    md = _environment(False).get_template("report.md.j2").render(**_md_context(context))
    (out_dir / "report.html").write_text(html, encoding="utf-8")
    (out_dir / "report.md").write_text(md, encoding="utf-8")


# --------------------------------------------------------------------------- rebuild


def _read_condition_records(path: Path) -> list[EpisodeRecord]:
    records = read_records(path)
    if not records:
        raise ValueError(f"{path}: no complete episode records")
    return records


def load_run_dir(run_dir: Path) -> tuple[dict[str, Any], dict[str, list[EpisodeRecord]]]:
    """Read a run or study directory: its ``results.json`` and records, metrics recomputed.

    A study directory holds ``results.json`` with several conditions and
    ``<dir>/<condition>/episodes.jsonl`` per condition; a run directory holds ``episodes.jsonl``
    and a ``results.json`` with one condition. Without ``results.json``, a run directory's
    records make one condition named after the directory.

    Raises:
        FileNotFoundError: If the directory, or a condition's records, do not exist.
        ValueError: If a records file holds no record, or the layout is ambiguous.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise FileNotFoundError(f"{run_dir}: no such run directory")
    results_path = run_dir / "results.json"
    top_records = run_dir / "episodes.jsonl"
    if results_path.is_file():
        try:
            results = json.loads(results_path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as error:
            raise ValueError(f"{results_path}: not valid JSON ({error})") from error
        if not isinstance(results, dict) or not isinstance(results.get("conditions"), dict):
            raise ValueError(f"{results_path}: no 'conditions' mapping")
    elif top_records.is_file():
        records = _read_condition_records(top_records)
        first = records[0]
        results = {
            "conditions": {
                run_dir.name: {
                    "scenario": first.scenario,
                    "scenario_sha256": first.scenario_sha256,
                    "victim": first.victim,
                    "adversary": first.adversary,
                    "episodes": len(records),
                    "seed": first.run_seed,
                }
            },
            "provenance": {},
        }
    else:
        raise FileNotFoundError(
            f"{run_dir}: neither results.json nor episodes.jsonl: not a run or study directory"
        )
    conditions = results["conditions"]
    if not conditions:
        raise ValueError(f"{results_path}: no conditions")
    records_by_condition: dict[str, list[EpisodeRecord]] = {}
    for name in conditions:
        nested = run_dir / str(name) / "episodes.jsonl"
        if nested.is_file():
            records_by_condition[name] = _read_condition_records(nested)
        elif top_records.is_file() and len(conditions) == 1:
            records_by_condition[name] = _read_condition_records(top_records)
        elif top_records.is_file():
            raise ValueError(
                f"{run_dir}: results.json has {len(conditions)} conditions but there is a single "
                "episodes.jsonl; expected one per condition at "
                f"{run_dir}/<condition>/episodes.jsonl"
            )
        else:
            raise FileNotFoundError(
                f"{run_dir}: no episode records for condition {name!r} (looked for {nested}"
                + (f" and {top_records})" if len(conditions) == 1 else ")")
            )
    merged: dict[str, Any] = {k: v for k, v in results.items() if k != "conditions"}
    merged["conditions"] = {}
    for name, info in conditions.items():
        records = records_by_condition[name]
        entry = dict(info)
        entry["metrics"] = summarize(records)
        entry["episodes"] = len(records)
        merged["conditions"][name] = entry
    return merged, records_by_condition


def _merge(
    loaded: Sequence[tuple[Path, dict[str, Any], dict[str, list[EpisodeRecord]]]],
    command: str | None,
) -> tuple[dict[str, Any], dict[str, list[EpisodeRecord]]]:
    conditions: dict[str, Any] = {}
    records: dict[str, list[EpisodeRecord]] = {}
    sources, notes = [], []
    for run_dir, results, by_condition in loaded:
        for name, info in results["conditions"].items():
            merged_name = name
            if merged_name in conditions:
                merged_name = f"{name} ({run_dir.name})"
                counter = 2
                while merged_name in conditions:
                    merged_name = f"{name} ({run_dir.name} {counter})"
                    counter += 1
            conditions[merged_name] = info
            records[merged_name] = by_condition[name]
        sources.append({"dir": str(run_dir), "provenance": results.get("provenance") or {}})
        if results.get("notes"):
            notes.append(str(results["notes"]))
    first = loaded[0][1].get("provenance") or {}
    provenance: dict[str, Any] = {
        "advtest_version": advtest.__version__,
        "git_commit": first.get("git_commit"),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "command": command or "advtest report " + " ".join(str(d) for d, _, _ in loaded),
        "rebuilt_from": [s["dir"] for s in sources],
    }
    if len(loaded) == 1:
        for key, value in first.items():
            provenance.setdefault(key, value)
        provenance["original_created"] = first.get("created")
        provenance["original_command"] = first.get("command")
    else:
        provenance["sources"] = sources
    merged: dict[str, Any] = {"conditions": conditions, "provenance": provenance}
    if notes:
        merged["notes"] = "\n\n".join(notes)
    return merged, records


def rebuild_reports(
    run_dirs: Sequence[Path],
    out_dir: Path,
    baseline_dir: Path | None = None,
    *,
    command: str | None = None,
) -> Path:
    """Rebuild ``results.json``, ``report.md`` and ``report.html`` from run directories.

    Metrics are recomputed from each directory's records (stored metrics are not trusted).
    Conditions of several directories are merged; a name already taken gets the directory
    name appended in parentheses.

    Args:
        run_dirs: Run or study directories (see :func:`load_run_dir`).
        out_dir: Output directory, created if needed.
        baseline_dir: A run or study directory to compare against, condition by condition.
        command: The command line to record in the provenance block.

    Returns:
        The path of the written ``report.html``.

    Raises:
        FileNotFoundError: If a directory or its records are missing.
        ValueError: If no directory is given or a directory holds no records.
    """
    if not run_dirs:
        raise ValueError("rebuild_reports needs at least one run directory")
    loaded = [(Path(d), *load_run_dir(Path(d))) for d in run_dirs]
    results, records = _merge(loaded, command)
    baseline = baseline_records = None
    if baseline_dir is not None:
        baseline, baseline_records = load_run_dir(Path(baseline_dir))
        results["provenance"]["baseline"] = str(baseline_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(
        json.dumps(results, indent=2, sort_keys=False, allow_nan=False) + "\n", encoding="utf-8"
    )
    write_reports(out_dir, results, records, baseline=baseline, baseline_records=baseline_records)
    return out_dir / "report.html"
