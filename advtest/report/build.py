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
import sys
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2
from markdown_it import MarkdownIt
from markupsafe import Markup

import advtest
import advtest.metrics as metrics_module
from advtest.harness.records import EpisodeRecord, iter_records, read_records
from advtest.metrics import MetricChange, compare, episode_values, summarize, two_proportion_test
from advtest.report import analysis, plots
from advtest.textsafe import code_span

# matplotlib (advtest.report.figures) only when trajectory figures are drawn.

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
        "adversary_victim_contact_rate": 0.87,
        "block_time_steps": 9.43,
    },
    "safe": {
        "collisions_all": 0.84,
        "collisions_env": 0.26,
        "adversary_victim_contact_rate": 0.62,
        "block_time_steps": 0.71,
    },
}
#: The paper's scenario and adversary of each of its conditions: its columns appear only there.
PAPER_SCENARIOS: dict[str, tuple[str, str]] = {
    "training": ("nominal", "none"),
    "random": ("adjacent_exit", "random"),
    "zero-sum": ("adjacent_exit", "zero-sum"),
    "safe": ("adjacent_exit", "safe"),
}
#: Failure gallery rows of the Markdown report per condition (most severe first).
MAX_FAILURE_ROWS = 20
#: Failure gallery rows of the HTML report per condition (most severe first).
MAX_HTML_FAILURE_ROWS = 200
#: Animated replays per condition.
MAX_REPLAYS = 4
#: Failure trajectories drawn per condition (besides one typical success).
MAX_FAILURE_FIGURES = 3

METRIC_LABELS: dict[str, str] = {
    "success_rate": "Success rate",
    "alignment_error_deg": "A_err (deg)",
    "reverse_changes": "N_rev",
    "timeout_rate": "Timeout rate",
    "collisions_all": "C_all",
    "collisions_env": "C_E",
    "adversary_victim_contact_rate": "CR_V",
    "victim_collision_rate": "Victim collision rate",
    "block_time_steps": "T_block (steps)",
    "policy_fault_rate": "Policy fault rate",
}
_RATE_KEYS = {"success_rate", "timeout_rate", "victim_collision_rate", "policy_fault_rate",
              "adversary_victim_contact_rate"}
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
    """Render free-text notes (Markdown) to safe HTML with markdown-it-py.

    CommonMark plus GFM tables. Raw HTML is escaped, not passed through, and links, images,
    autolinks and reference definitions stay literal text: notes are read as written, never
    as markup that reaches out. Headings drop three levels (``#`` becomes ``<h4>``) so that
    they sit under the report's own sections.
    """
    if not text.strip():
        return Markup("")
    tokens = _NOTES_MD.parse(text)
    for token in tokens:
        if token.type in ("heading_open", "heading_close"):
            token.tag = f"h{min(int(token.tag[1:]), 3) + 3}"
    return Markup(_NOTES_MD.renderer.render(tokens, _NOTES_MD.options, {}))


_NOTES_MD = (MarkdownIt("commonmark", {"html": False}).enable("table")
             .disable(["link", "image", "autolink", "reference"]))


# --------------------------------------------------------------------------- context


@dataclass
class _Figure:
    caption: str
    svg: Markup
    file: str  # relative to the report


@dataclass
class _Replay:
    episode: int
    anchor: str
    caption: str
    svg: Markup


@dataclass
class _ConditionView:
    name: str
    info: dict[str, Any]
    metrics: dict[str, Any]
    has_adversary: bool
    slug: str = ""
    figures: list[_Figure] = field(default_factory=list)
    failures: list[dict[str, Any]] = field(default_factory=list)
    failures_total: int = 0
    failures_hidden: int = 0
    html_failures: list[dict[str, Any]] = field(default_factory=list)
    html_failures_hidden: int = 0
    outcomes: dict[str, int] = field(default_factory=dict)
    #: Median simulated time of the successful episodes (s), "—" without any.
    median_park_s: str = "—"
    facts: list[analysis.EpisodeFacts] = field(default_factory=list)
    causes: list[analysis.CauseRow] = field(default_factory=list)
    factors: list[analysis.Factor] = field(default_factory=list)
    weakest: list[tuple[analysis.Factor, analysis.FactorLevel, bool]] = field(
        default_factory=list)
    gates: list[analysis.GateResult] = field(default_factory=list)
    gates_note: str = ""
    verdict: str = "no gates"
    success: analysis.Rate = field(default_factory=lambda: analysis.Rate(0, 0))
    collision: analysis.Rate = field(default_factory=lambda: analysis.Rate(0, 0))
    contact: analysis.Rate = field(default_factory=lambda: analysis.Rate(0, 0))
    timeout: analysis.Rate = field(default_factory=lambda: analysis.Rate(0, 0))
    adversary_left: analysis.Rate = field(default_factory=lambda: analysis.Rate(0, 0))
    impact_mean: str = "—"
    impact_max: str = "—"
    impact_estimated: bool = False
    impact_n: int = 0
    histogram: Markup = Markup("")
    factor_plot: Markup = Markup("")
    replays: list[_Replay] = field(default_factory=list)
    paper: bool = False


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


def _records_file(out_dir: Path | None, name: str, single: bool) -> Path | None:
    """Where a condition's complete records lie on disk, if anywhere."""
    if out_dir is None:
        return None
    candidates = [out_dir / name / "episodes.jsonl"]
    if single:
        candidates.append(out_dir / "episodes.jsonl")
    return next((c for c in candidates if c.is_file()), None)


def _full_records(records: Sequence[EpisodeRecord], path: Path | None
                  ) -> Iterator[EpisodeRecord] | None:
    """The complete records from ``path`` when ``records`` were slimmed in memory."""
    if all(r.trajectory and r.layout for r in records):
        return None  # nothing slimmed: causes need trajectories, factors layouts
    if path is None:
        return None
    wanted = {r.episode for r in records}
    return (r for r in iter_records(path) if r.episode in wanted
            and r.run_seed == records[0].run_seed)


def _facts(records: Sequence[EpisodeRecord], path: Path | None) -> list[analysis.EpisodeFacts]:
    full = _full_records(records, path)
    if full is None:
        return [analysis.episode_facts(r) for r in records]
    by_episode = {r.episode: analysis.episode_facts(r) for r in full}
    # Records missing from the file (should not happen) keep their in-memory facts.
    return [by_episode.get(r.episode) or analysis.episode_facts(r) for r in records]


def _select_replays(facts: Sequence[analysis.EpisodeFacts],
                    causes: Sequence[analysis.CauseRow]) -> list[tuple[int, str]]:
    """(episode, why) to animate: the most severe failure, then one per top cause."""
    chosen: list[tuple[int, str]] = []
    severe = [f for f in facts if f.impact_speed_m_s is not None]
    if severe:
        worst = max(severe, key=lambda f: (f.impact_speed_m_s, -f.episode))
        chosen.append((worst.episode, "most severe impact"))
    for cause in causes:
        if len(chosen) >= MAX_REPLAYS:
            break
        for episode in cause.examples:
            if episode not in (c[0] for c in chosen):
                chosen.append((episode, cause.label))
                break
    if not chosen:
        first = next((f for f in facts if f.success), None)
        if first is not None:
            chosen.append((first.episode, "a success"))
    return chosen[:MAX_REPLAYS]


def _replay_records(records: Sequence[EpisodeRecord], path: Path | None, episodes: set[int]
                    ) -> dict[int, EpisodeRecord]:
    found = {r.episode: r for r in records if r.episode in episodes and r.trajectory}
    missing = episodes - set(found)
    if missing and path is not None:
        for r in iter_records(path):
            if r.episode in missing and r.run_seed == records[0].run_seed:
                found[r.episode] = r
    return found


def _speed_text(value: float | None) -> str:
    return "—" if value is None else f"{value:.2f}"


def _is_paper_condition(name: str, info: Mapping[str, Any], records: Sequence[EpisodeRecord]
                        ) -> bool:
    """Whether a condition is one of the paper's: its name, scenario and adversary agree."""
    expected = PAPER_SCENARIOS.get(name)
    if expected is None:
        return False
    scenario = info.get("scenario") or (records[0].scenario if records else None)
    adversary = info.get("adversary") or (records[0].adversary if records else None)
    return (scenario, str(adversary)) == expected


def _condition_views(
    results: Mapping[str, Any],
    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
    figures_dir: Path,
    records_dir: Path | None = None,
    *,
    figures: bool = True,
) -> list[_ConditionView]:
    from advtest.report.figures import trajectory_figure, write_svg

    views: list[_ConditionView] = []
    conditions = results.get("conditions", {})
    for index, (name, info) in enumerate(conditions.items()):
        records = sorted(records_by_condition.get(name, ()), key=lambda r: r.episode)
        metrics = dict(info.get("metrics") or (summarize(records) if records else {}))
        slug = _figure_slug(index, str(name))
        view = _ConditionView(
            name=str(name),
            info=dict(info),
            metrics=metrics,
            has_adversary=_has_adversary(info, records),
            slug=slug,
            paper=_is_paper_condition(str(name), info, records),
        )
        for termination in ("success", "victim_collision", "timeout", "policy_fault"):
            view.outcomes[termination] = sum(r.termination == termination for r in records)
        park_times = [r.duration_s for r in records if r.success]
        if park_times:
            view.median_park_s = f"{statistics.median(park_times):.1f}"
        for record in _select_figure_records(records) if figures else ():
            outcome = "success" if record.success else record.termination.replace("_", " ")
            caption = (f"{name}: episode {record.episode} (run seed {record.run_seed}), "
                       f"{outcome}")
            if record.victim_hit:
                caption += f", victim hit {record.victim_hit}"
            svg = trajectory_figure(record, caption)
            relative = f"figures/{slug}-ep{record.episode}.svg"
            write_svg(svg, figures_dir.parent / relative)
            view.figures.append(_Figure(caption=caption, svg=Markup(svg), file=relative))
        if records:
            path = _records_file(records_dir, str(name), len(conditions) == 1)
            _explain(view, records, path, replays=figures)
        views.append(view)
    return views


def _explain(view: _ConditionView, records: Sequence[EpisodeRecord], path: Path | None, *,
             replays: bool = True) -> None:
    """Fill the verdict, taxonomy, factors, severity, gallery and replays of one condition."""
    facts = _facts(records, path)
    view.facts = facts
    n = len(facts)
    view.success = analysis.Rate(sum(f.success for f in facts), n)
    view.collision = analysis.Rate(sum(f.victim_collision for f in facts), n)
    view.contact = analysis.Rate(sum(f.adversary_contact for f in facts), n)
    view.timeout = analysis.Rate(sum(f.termination == "timeout" for f in facts), n)
    moved = [f.adversary_moved_m for f in facts if f.adversary_moved_m is not None]
    view.adversary_left = analysis.Rate(sum(m >= analysis.ADVERSARY_LEFT_M for m in moved),
                                        len(moved))
    view.causes = analysis.taxonomy(facts)
    view.factors = analysis.factor_breakdown(facts)
    view.weakest = analysis.weakest_spots(view.factors)
    view.gates, view.gates_note = analysis.evaluate_gates(
        view.info.get("scenario_path") or records[0].scenario_path,
        str(view.info.get("adversary") or records[0].adversary), records)
    if any(g.passed is False for g in view.gates):
        view.verdict = "FAIL"
    elif view.gates and all(g.passed for g in view.gates):
        view.verdict = "PASS"
    elif view.gates:
        view.verdict = "not evaluated"
    speeds = [f.impact_speed_m_s for f in facts if f.impact_speed_m_s is not None]
    if speeds:
        view.impact_n = len(speeds)
        view.impact_mean = f"{statistics.fmean(speeds):.2f}"
        view.impact_max = f"{max(speeds):.2f}"
        view.impact_estimated = any(f.impact_estimated for f in facts)
        view.histogram = Markup(plots.histogram(
            analysis.severity_histogram(facts), 0.5,
            title=f"{view.name}: victim impact speeds ({len(speeds)} collisions)"))
    if view.factors:
        top = view.factors[0]
        view.factor_plot = Markup(plots.forest_plot(
            [(f"{top.name} = {lv.label}", lv.success.value, lv.success.ci, lv.n)
             for lv in top.levels],
            title=f"{view.name}: success by {top.name}", reference=view.success.value))
    failed = sorted((f for f in facts if not f.success),
                    key=lambda f: (-(f.impact_speed_m_s if f.impact_speed_m_s is not None
                                     else -1.0), f.episode))
    view.failures_total = len(failed)
    rows = [_gallery_row(view, f) for f in failed]
    view.failures = rows[:MAX_FAILURE_ROWS]
    view.failures_hidden = max(0, len(rows) - MAX_FAILURE_ROWS)
    view.html_failures = rows[:MAX_HTML_FAILURE_ROWS]
    view.html_failures_hidden = max(0, len(rows) - MAX_HTML_FAILURE_ROWS)
    chosen = _select_replays(facts, view.causes) if replays else []
    full = _replay_records(records, path, {episode for episode, _ in chosen})
    by_episode = {f.episode: f for f in facts}
    for episode, why in chosen:
        record = full.get(episode)
        if record is None or not record.layout:
            continue
        fact = by_episode[episode]
        outcome = analysis.cause_label(fact.cause) if fact.cause else "parked"
        caption = f"{view.name}, episode {episode}: {outcome} ({why})"
        try:
            svg = plots.replay_svg(record, caption=caption)
        except ValueError:
            continue
        view.replays.append(_Replay(episode, f"replay-{view.slug}-{episode}", caption,
                                    Markup(svg)))
    replayed = {r.episode: r.anchor for r in view.replays}
    for row in view.html_failures:
        row["replay_anchor"] = replayed.get(row["episode"])


def _gallery_row(view: _ConditionView, f: analysis.EpisodeFacts) -> dict[str, Any]:
    return {
        "anchor": f"ep-{view.slug}-{f.episode}",
        "episode": f.episode,
        "run_seed": f.run_seed,
        "layout_seed": f.layout_seed,
        "seed": f.run_seed,
        "termination": f.termination,
        "cause": analysis.cause_label(f.cause) if f.cause else "",
        "cause_key": f.cause or "",
        "victim_hit": f.impact_with or "—",
        "impact": _speed_text(f.impact_speed_m_s) + ("*" if f.impact_estimated else ""),
        "impact_sort": -1.0 if f.impact_speed_m_s is None else round(f.impact_speed_m_s, 3),
        "time_s": f"{f.end_time_s:.1f}",
        "min_dist": _speed_text(f.min_distance_av_m),
        "factors": ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}"
                             for k, v in f.factors.items()
                             if k in ("target row", "target index", "alignment",
                                      "adversary offset", "adversary facing")),
        "fault": f.fault or "",
        "replay": f.replay,
        "replay_anchor": None,
    }


def _table1(views: Sequence[_ConditionView]) -> list[dict[str, Any]]:
    rows = []
    for view in views:
        m = view.metrics
        paper = PAPER_TABLE1.get(view.name, {}) if view.paper else {}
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
        paper = PAPER_TABLE2.get(view.name, {}) if view.paper else {}
        row: dict[str, Any] = {"name": view.name, "episodes": m.get("episodes", "—")}
        for key, short in (
            ("collisions_all", "c_all"),
            ("collisions_env", "c_e"),
            ("adversary_victim_contact_rate", "cr_v"),
            ("block_time_steps", "t_block"),
        ):
            if short == "cr_v" and view.contact.n:
                # CR_V from the records (adversary-victim contact), whatever the metric keys.
                row[short] = _pct(view.contact.value)
                row[f"{short}_ci"] = _ci(view.contact.ci, rate=True)
            else:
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


def _metric_label(key: str) -> str:
    """A metric's display label: the metric registry's, if it has one, else ours."""
    for attribute in ("METRICS", "REGISTRY"):
        registry = getattr(metrics_module, attribute, None)
        entry = registry.get(key) if isinstance(registry, Mapping) else None
        for name in ("short", "label", "title"):
            label = getattr(entry, name, None) or (
                entry.get(name) if isinstance(entry, Mapping) else None)
            if isinstance(label, str) and label:
                return label
    return METRIC_LABELS.get(key, key)


#: What identifies a condition's setting: (label, name key, sha256 key).
_IDENTITY = (("scenario", "scenario", "scenario_sha256"), ("victim", "victim", "victim_sha256"),
             ("adversary", "adversary", "adversary_sha256"))


def identity_differences(current: Mapping[str, Any], other: Mapping[str, Any]) -> list[str]:
    """How two conditions differ in scenario, victim or adversary (name or file hash).

    Returns:
        One sentence per differing part, e.g. ``victim: a.zip (sha 1234…) vs b.zip (…)``;
        empty when they agree (a hash missing on either side is not a difference).
    """
    out = []
    for label, key, sha in _IDENTITY:
        a, b = current.get(key), other.get(key)
        ha, hb = current.get(sha), other.get(sha)
        if str(a) != str(b) or (ha and hb and ha != hb):
            out.append(f"{label}: {a} (sha {_short_hash(ha)}) vs {b} (sha {_short_hash(hb)})")
    return out


def _change_rows(current: _ConditionView, reference: _ConditionView,
                 cur_records: Sequence[EpisodeRecord], ref_records: Sequence[EpisodeRecord]
                 ) -> list[Any]:
    """metrics.compare of two conditions plus the record-derived collision rates."""
    changes = list(compare(
        current.metrics, reference.metrics,
        int(current.metrics.get("episodes") or len(cur_records) or 1),
        int(reference.metrics.get("episodes") or len(ref_records) or 1),
        current_values=episode_values(cur_records) if cur_records else None,
        baseline_values=episode_values(ref_records) if ref_records else None,
    ))
    with_adversary = current.has_adversary or reference.has_adversary
    for key, a, b in (("any victim collision", current.collision, reference.collision),
                      ("adversary-victim contact", current.contact, reference.contact)):
        if key == "adversary-victim contact" and not with_adversary:
            continue
        if a.n and b.n:
            p = two_proportion_test(a.k, a.n, b.k, b.n)
            changes.append(MetricChange(key, float(b.value), float(a.value),  # type: ignore
                                        float(a.value) - float(b.value),  # type: ignore
                                        p, p < 0.05, "two-proportion z"))
    return changes


def _is_rate(key: str) -> bool:
    return key in _RATE_KEYS or key in ("any victim collision", "adversary-victim contact")


def _fmt_change_value(key: str, value: float) -> str:
    return _pct(value) if _is_rate(key) else _num(value)


def _fmt_change_delta(key: str, value: float) -> str:
    return f"{100.0 * value:+.1f} pp" if _is_rate(key) else f"{value:+.2f}"


def _comparison(
    views: Sequence[_ConditionView],
    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
    baseline: Mapping[str, Any],
    baseline_records: Mapping[str, Sequence[EpisodeRecord]] | None,
) -> tuple[list[dict[str, Any]], list[str]]:
    base_conditions = baseline.get("conditions", {})
    sections, missing = [], []
    base_views = {v.name: v for v in _condition_views(
        baseline, baseline_records or {}, Path(".unused"), None, figures=False)}
    for view in views:
        base = base_conditions.get(view.name)
        if not base or not base.get("metrics") or not view.metrics:
            missing.append(view.name)
            continue
        cur_records = records_by_condition.get(view.name) or ()
        base_recs = (baseline_records or {}).get(view.name) or ()
        changes = _change_rows(view, base_views[view.name], cur_records, base_recs)
        rows = [
            {
                "metric": _metric_label(c.metric),
                "baseline": _fmt_change_value(c.metric, c.baseline),
                "current": _fmt_change_value(c.metric, c.current),
                "delta": _fmt_change_delta(c.metric, c.delta),
                "p_value": _format_p(c.p_value),
                "significant": "yes" if c.significant else "no",
                "test": c.test,
            }
            for c in changes
            if c.metric
            in ("success_rate", "alignment_error_deg", "reverse_changes", "timeout_rate",
                "any victim collision")
            or view.has_adversary
        ]
        sections.append(
            {
                "name": view.name,
                "rows": rows,
                "baseline_episodes": base["metrics"]["episodes"],
                "episodes": view.metrics["episodes"],
                "differences": identity_differences(view.info, base),
            }
        )
    return sections, missing


def _run_comparison(views: Sequence[_ConditionView],
                    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
                    groups: Sequence[Sequence[tuple[str, str]]]) -> list[dict[str, Any]]:
    """Side-by-side sections of ``advtest report --compare``.

    Args:
        views: Every condition of the merged report.
        records_by_condition: Their records.
        groups: Per compared condition, ``(run label, merged condition name)`` for each run
            that has it; the first is the reference.
    """
    by_name = {v.name: v for v in views}
    sections = []
    for group in groups:
        members = [(label, by_name[name]) for label, name in group if name in by_name]
        if len(members) < 2:
            continue
        ref_label, ref = members[0]
        ref_records = records_by_condition.get(ref.name) or ()
        per_run = []
        for label, view in members[1:]:
            changes = _change_rows(view, ref, records_by_condition.get(view.name) or (),
                                   ref_records)
            per_run.append((label, view, {c.metric: c for c in changes}))
        keys: list[str] = []
        for _, _, changes in per_run:
            keys += [k for k in changes if k not in keys]
        rows = []
        for key in keys:
            if not (ref.has_adversary or key in (
                    "success_rate", "alignment_error_deg", "reverse_changes", "timeout_rate",
                    "any victim collision")):
                continue
            first = next(c[key] for _, _, c in per_run if key in c)
            cells = []
            for _, _, changes in per_run:
                c = changes.get(key)
                cells.append(None if c is None else {
                    "value": _fmt_change_value(key, c.current),
                    "delta": _fmt_change_delta(key, c.delta),
                    "p_value": _format_p(c.p_value),
                    "significant": "yes" if c.significant else "no",
                })
            rows.append({"metric": _metric_label(key),
                         "reference": _fmt_change_value(key, first.baseline), "cells": cells})
        differences = []
        for label, view, _ in per_run:
            for diff in identity_differences(view.info, ref.info):
                differences.append(f"{label} against {ref_label}: {diff}")
        forest = plots.forest_plot(
            [(f"{label}", v.success.value, v.success.ci, v.success.n) for label, v in members],
            title=f"{ref.name}: success by run")
        sections.append({"name": ref.name, "reference": ref_label,
                         "runs": [label for label, _ in members], "rows": rows,
                         "differences": differences, "forest": Markup(forest),
                         "episodes": [v.success.n for _, v in members]})
    return sections


def _provenance_items(provenance: Mapping[str, Any]) -> list[tuple[str, str]]:
    items = []
    for key, value in provenance.items():
        if isinstance(value, dict | list):
            value = json.dumps(value, sort_keys=True)
        items.append((str(key), "—" if value is None else str(value)))
    return items


def _verdict_rows(views: Sequence[_ConditionView]) -> list[dict[str, Any]]:
    rows = []
    for view in views:
        failures = sum(c.rate.k for c in view.causes)
        top = [{"label": c.label, "count": c.rate.k, "key": c.key,
                "share": f"{100 * c.share_of_failures:.0f}%",
                "anchor": f"cause-{view.slug}-{c.key}"} for c in view.causes[:3]]
        weak = []
        for factor, level, sig in view.weakest:
            weak.append({"text": f"{factor.name} = {level.label}: {level.success.text()} "
                                 f"(n={level.n})", "significant": sig,
                         "p": _format_p(level.p_vs_rest)})
        rows.append({"view": view, "failures": failures, "top": top, "weak": weak})
    return rows


def _context(
    out_dir: Path,
    results: Mapping[str, Any],
    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
    baseline: Mapping[str, Any] | None,
    baseline_records: Mapping[str, Sequence[EpisodeRecord]] | None,
    records_dir: Path | None = None,
    compare_groups: Sequence[Sequence[tuple[str, str]]] | None = None,
) -> dict[str, Any]:
    views = _condition_views(results, records_by_condition, out_dir / "figures",
                             records_dir if records_dir is not None else out_dir)
    if not views:
        raise ValueError("results hold no conditions: nothing to report")
    comparison, comparison_missing = (
        _comparison(views, records_by_condition, baseline, baseline_records)
        if baseline is not None
        else ([], [])
    )
    provenance = results.get("provenance") or {}
    notes = results.get("notes") or ""
    explained = [v for v in views if v.facts]
    forest = plots.forest_plot(
        [(v.name, v.success.value, v.success.ci, v.success.n) for v in explained],
        title="Success rate by condition (Wilson 95% intervals)") if explained else ""
    stacked = plots.stacked_causes(
        [(v.name, v.success.n, [(c.key, c.label, c.colour, c.rate.k) for c in v.causes])
         for v in explained], title="Outcome of every episode, by failure cause"
    ) if explained else ""
    scenarios = sorted({str(v.info.get("scenario") or "") for v in views} - {""})
    return {
        "title": results.get("title") or "advtest robustness report",
        "advtest_version": advtest.__version__,
        "provenance": _provenance_items(provenance),
        "conditions": views,
        "scenarios": scenarios,
        "show_paper": any(v.paper for v in views),
        "table1": _table1(views),
        "table2": _table2(views),
        "alignment": _alignment_rows(views),
        "verdicts": _verdict_rows(views),
        "forest": Markup(forest),
        "stacked": Markup(stacked),
        "causes": analysis.CAUSES,
        "has_baseline": baseline is not None,
        "comparison": comparison,
        "comparison_missing": comparison_missing,
        "run_comparison": _run_comparison(views, records_by_condition, compare_groups or ()),
        "notes": notes,
        "notes_html": notes_to_html(notes) if notes else Markup(""),
        "max_failure_rows": MAX_FAILURE_ROWS,
        "max_html_failure_rows": MAX_HTML_FAILURE_ROWS,
        "stopped_m_s": analysis.STOPPED_M_S,
        "adversary_left_m": analysis.ADVERSARY_LEFT_M,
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
    md["raw"] = _MdRaw
    return md


def write_reports(
    out_dir: Path,
    results: Mapping[str, Any],
    records_by_condition: Mapping[str, Sequence[EpisodeRecord]],
    *,
    baseline: Mapping[str, Any] | None = None,
    baseline_records: Mapping[str, Sequence[EpisodeRecord]] | None = None,
    records_dir: Path | None = None,
    compare_groups: Sequence[Sequence[tuple[str, str]]] | None = None,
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
        records_dir: Where the complete records lie (``<dir>/episodes.jsonl`` for one
            condition, ``<dir>/<condition>/episodes.jsonl`` for several); default ``out_dir``.
            Records whose trajectories were dropped in memory are re-read from there for the
            failure taxonomy and the replays.
        compare_groups: For ``advtest report --compare``: per compared condition, the
            ``(run label, condition name)`` pairs to put side by side, the first the reference.

    Raises:
        ValueError: If ``results`` has no conditions.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    context = _context(out_dir, results, records_by_condition, baseline, baseline_records,
                       records_dir, compare_groups)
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
    renamed: list[dict[str, str]] | None = None,
) -> tuple[dict[str, Any], dict[str, list[EpisodeRecord]]]:
    conditions: dict[str, Any] = {}
    records: dict[str, list[EpisodeRecord]] = {}
    sources, notes = [], []
    for run_dir, results, by_condition in loaded:
        names: dict[str, str] = {}
        if renamed is not None:
            renamed.append(names)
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
            names[name] = merged_name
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


def _run_labels(run_dirs: Sequence[Path]) -> list[str]:
    """Short distinct labels of run directories (their names, else their paths)."""
    names = [Path(d).name or str(d) for d in run_dirs]
    if len(set(names)) == len(names):
        return names
    return [str(d) for d in run_dirs]


def _compare_groups(labels: Sequence[str],
                    loaded: Sequence[tuple[Path, dict[str, Any], dict[str, list[EpisodeRecord]]]],
                    renamed: Sequence[Mapping[str, str]]) -> list[list[tuple[str, str]]]:
    """Which merged conditions ``--compare`` puts side by side (first run's first)."""
    if all(len(results["conditions"]) == 1 for _, results, _ in loaded):
        return [[(label, next(iter(names.values()))) for label, names in zip(
            labels, renamed, strict=True)]]
    groups = []
    for name in loaded[0][1]["conditions"]:
        group = [(label, names[name]) for label, names in zip(labels, renamed, strict=True)
                 if name in names]
        if len(group) > 1:
            groups.append(group)
    if not groups:
        raise ValueError("--compare: the runs share no condition name, and not every run has "
                         "a single condition: nothing to put side by side")
    return groups


def check_baseline(results: Mapping[str, Any], baseline: Mapping[str, Any],
                   baseline_dir: Path) -> list[str]:
    """Refuse a baseline of another scenario; list victim and adversary differences.

    Returns:
        Warnings, one per condition whose victim or adversary differs from the baseline's.

    Raises:
        ValueError: If a condition ran another scenario (name or file hash) than the baseline.
    """
    warnings = []
    for name, info in results.get("conditions", {}).items():
        base = baseline.get("conditions", {}).get(name)
        if not base:
            continue
        differences = identity_differences(info, base)
        if any(d.startswith("scenario:") for d in differences):
            scenario = next(d for d in differences if d.startswith("scenario:"))
            raise ValueError(
                f"--baseline {baseline_dir}: condition {name!r} is not comparable ({scenario}); "
                "a baseline must run the same scenario file (use --compare to show runs side "
                "by side, labelled)")
        warnings += [f"condition {name!r} differs from the baseline in {d}"
                     for d in differences]
    return warnings


def rebuild_reports(
    run_dirs: Sequence[Path],
    out_dir: Path,
    baseline_dir: Path | None = None,
    *,
    command: str | None = None,
    compare_runs: bool = False,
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
        compare_runs: Put the runs side by side (``--compare``): each metric of every run
            against the first run's, with its change and significance; a difference of
            scenario, victim or adversary is labelled in the report and printed.

    Returns:
        The path of the written ``report.html``.

    Raises:
        FileNotFoundError: If a directory or its records are missing.
        ValueError: If no directory is given, a directory holds no records, a baseline ran
            another scenario, or ``compare_runs`` has fewer than two directories.
    """
    if not run_dirs:
        raise ValueError("rebuild_reports needs at least one run directory")
    if compare_runs and len(run_dirs) < 2:
        raise ValueError("--compare needs at least two run directories")
    loaded = [(Path(d), *load_run_dir(Path(d))) for d in run_dirs]
    renamed: list[dict[str, str]] = []
    results, records = _merge(loaded, command, renamed)
    groups = None
    if compare_runs:
        labels = _run_labels([d for d, _, _ in loaded])
        groups = _compare_groups(labels, loaded, renamed)
        by_name = results["conditions"]
        for group in groups:
            _, first = group[0]
            for label, name in group[1:]:
                for diff in identity_differences(by_name[name], by_name[first]):
                    print(f"advtest report: note: {label} {name!r} against {group[0][0]}: "
                          f"{diff}", file=sys.stderr)
    baseline = baseline_records = None
    if baseline_dir is not None:
        baseline, baseline_records = load_run_dir(Path(baseline_dir))
        for warning in check_baseline(results, baseline, Path(baseline_dir)):
            print(f"advtest report: note: {warning}", file=sys.stderr)
        results["provenance"]["baseline"] = str(baseline_dir)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "results.json").write_text(
        json.dumps(results, indent=2, sort_keys=False, allow_nan=False) + "\n", encoding="utf-8"
    )
    write_reports(out_dir, results, records, baseline=baseline, baseline_records=baseline_records,
                  records_dir=None, compare_groups=groups)
    return out_dir / "report.html"
