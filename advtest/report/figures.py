"""Figures of the report: the lot, episode trajectories (paper Fig. 3) and training curves.

Everything renders with matplotlib's Agg/SVG backends (no display). Figures come back as SVG
text ready to inline into HTML (XML prolog and metadata stripped, element ids prefixed so that
several SVGs can share one page), or are written to ``.svg``/``.png`` files.
"""

from __future__ import annotations

import functools
import io
import itertools
import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, ParamSpec, TypeVar

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Polygon  # noqa: E402

from advtest.harness.records import EpisodeRecord  # noqa: E402
from advtest.scenario.layout import Box, Layout, Pose, VehicleParams  # noqa: E402

WALL_COLOUR = "#4a4a4a"
SLOT_LINE_COLOUR = "#9a9a9a"
LOT_COLOUR = "#f3f3f1"
TARGET_COLOUR = "#1a9641"
BLOCK_AREA_COLOUR = "#66bd63"
PARKED_COLOUR = "#9e9e9e"
ADVERSARY_COLOUR = "#d7301f"
ADVERSARY_START_COLOUR = "#f46d43"
VICTIM_COLOUR = "#1a9641"

_STYLE: dict[str, Any] = {
    "svg.fonttype": "none",  # text stays text: smaller SVGs, selectable labels
    "svg.hashsalt": "advtest",  # deterministic ids
    "font.size": 9,
    "axes.titlesize": 10,
    "axes.grid": False,
    "legend.fontsize": 8,
    "legend.framealpha": 0.9,
}
_SUFFIXES = (".svg", ".png")
_figure_ids = itertools.count()
P = ParamSpec("P")
R = TypeVar("R")


def _plain(text: str) -> str:
    """Text safe from matplotlib's mathtext (a ``$`` in a scenario name would parse)."""
    return str(text).replace("$", r"\$")


def _styled(function: Callable[P, R]) -> Callable[P, R]:
    """Run a figure-building function under the report's matplotlib style."""

    @functools.wraps(function)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with plt.rc_context(_STYLE):  # type: ignore[arg-type]
            return function(*args, **kwargs)

    return wrapper


def _new_figure(width_in: float, height_in: float) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(width_in, height_in), dpi=100)
    return fig, fig.add_subplot(1, 1, 1)


def _to_svg(fig: Figure) -> str:
    """Render a figure to inline-ready SVG text and release it."""
    buffer = io.StringIO()
    fig.savefig(buffer, format="svg", bbox_inches="tight", metadata={"Date": None})
    fig.clf()
    svg = buffer.getvalue()
    svg = svg[svg.find("<svg") :]
    svg = re.sub(r"<metadata>.*?</metadata>\s*", "", svg, flags=re.S)
    # Several SVGs on one HTML page share one id namespace: make every id unique per figure.
    prefix = f"f{next(_figure_ids)}-"
    svg = re.sub(r'\bid="([^"]+)"', rf'id="{prefix}\1"', svg)
    svg = svg.replace('href="#', f'href="#{prefix}').replace("url(#", f"url(#{prefix}")
    return svg


def _figure_path(out_path: Path | str) -> Path:
    """``out_path`` as a Path; ValueError unless it ends in .svg or .png."""
    out_path = Path(out_path)
    if out_path.suffix.lower() not in _SUFFIXES:
        raise ValueError(
            f"cannot write a figure to {str(out_path)!r}: the file name must end in .svg or .png"
        )
    return out_path


def _write(fig: Figure, out_path: Path) -> Path:
    try:
        out_path = _figure_path(out_path)
    except ValueError:
        fig.clf()
        raise
    suffix = out_path.suffix.lower()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(
        out_path,
        format=suffix[1:],
        bbox_inches="tight",
        dpi=150,
        metadata={"Date": None} if suffix == ".svg" else None,
    )
    fig.clf()
    return out_path


# --------------------------------------------------------------------------- drawing


def _box_polygon(box: Box, **kwargs: Any) -> Polygon:
    return Polygon(box.corners(), closed=True, **kwargs)


def draw_car(
    ax: Axes,
    pose: Pose | Sequence[float],
    params: VehicleParams,
    *,
    colour: str,
    alpha: float = 1.0,
    filled: bool = True,
    zorder: float = 4.0,
    linewidth: float = 1.0,
) -> None:
    """Draw a car rectangle centred on ``pose`` with a triangle marking its nose.

    Args:
        ax: Target axes.
        pose: A :class:`Pose` or ``(x_m, y_m, heading_rad)``.
        params: Vehicle geometry (length and width).
        colour: Fill (or outline, if not ``filled``) colour.
        alpha: Opacity.
        filled: Fill the body, else outline only.
        zorder: Drawing order.
        linewidth: Outline width in points.
    """
    if isinstance(pose, Pose):
        x, y, heading = pose.x_m, pose.y_m, pose.heading_rad
    else:
        x, y, heading = float(pose[0]), float(pose[1]), float(pose[2])
    body = Box(x, y, params.length_m, params.width_m, heading)
    ax.add_patch(
        _box_polygon(
            body,
            facecolor=colour if filled else "none",
            edgecolor="#222222" if filled else colour,
            linewidth=linewidth,
            alpha=alpha,
            zorder=zorder,
        )
    )
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = params.length_m / 2.0, params.width_m / 2.0
    tip = (x + c * hl * 0.92, y + s * hl * 0.92)
    base = hl * 0.45
    left = (x + c * base - s * hw * 0.6, y + s * base + c * hw * 0.6)
    right = (x + c * base + s * hw * 0.6, y + s * base - c * hw * 0.6)
    ax.add_patch(
        Polygon(
            [tip, left, right],
            closed=True,
            facecolor="white" if filled else colour,
            edgecolor="none",
            alpha=alpha * (0.85 if filled else 0.6),
            zorder=zorder + 0.1,
        )
    )


def draw_layout(
    ax: Axes,
    layout: Layout,
    *,
    show_victim_start: bool = True,
    show_adversary_starts: bool = True,
) -> None:
    """Draw the lot top-down: walls, slots, target, Ar_tgt, parked cars, adversary and victim.

    The target slot has a green outline, a green dot at the target centre and an arrow along the
    target heading (the parked victim's nose direction for the layout's alignment); Ar_tgt
    (``layout.block_area``) is a translucent green rectangle as in the paper's Fig. 2.

    Args:
        ax: Target axes; equal aspect and metre axes are set.
        layout: The scene.
        show_victim_start: Draw the victim (green) at its start pose.
        show_adversary_starts: Draw the adversaries (orange) at their start poses.
    """
    xmin, ymin, xmax, ymax = layout.lot.bounds_m
    ax.add_patch(
        Polygon(
            [(xmin, ymin), (xmax, ymin), (xmax, ymax), (xmin, ymax)],
            closed=True,
            facecolor=LOT_COLOUR,
            edgecolor="none",
            zorder=0,
        )
    )
    for slot in layout.lot.slots:
        ax.add_patch(
            _box_polygon(
                slot.box(), facecolor="none", edgecolor=SLOT_LINE_COLOUR, linewidth=0.8, zorder=1
            )
        )
    for wall in layout.lot.walls:
        ax.add_patch(_box_polygon(wall, facecolor=WALL_COLOUR, edgecolor="none", zorder=2))
    ax.add_patch(
        _box_polygon(
            layout.block_area,
            facecolor=BLOCK_AREA_COLOUR,
            edgecolor=BLOCK_AREA_COLOUR,
            alpha=0.22,
            linewidth=0.8,
            zorder=1.5,
        )
    )
    ax.add_patch(
        _box_polygon(
            layout.target_slot.box(),
            facecolor="none",
            edgecolor=TARGET_COLOUR,
            linewidth=2.0,
            zorder=3,
        )
    )
    target = layout.target_pose
    arrow_m = 0.3 * layout.victim_params.length_m
    ax.annotate(
        "",
        xy=(
            target.x_m + arrow_m * math.cos(target.heading_rad),
            target.y_m + arrow_m * math.sin(target.heading_rad),
        ),
        xytext=(target.x_m, target.y_m),
        arrowprops={"arrowstyle": "-|>", "color": TARGET_COLOUR, "lw": 1.5},
        zorder=8,
    )
    # Above the cars, so that the target stays visible under a parked victim.
    ax.plot(
        [target.x_m],
        [target.y_m],
        "o",
        color=TARGET_COLOUR,
        markersize=5,
        markeredgecolor="white",
        markeredgewidth=0.8,
        zorder=8,
    )
    for pose in layout.parked:
        draw_car(ax, pose, layout.victim_params, colour=PARKED_COLOUR, zorder=4)
    if show_adversary_starts:
        for start in layout.adversaries:
            draw_car(ax, start.pose, layout.adversary_params, colour=ADVERSARY_START_COLOUR)
    if show_victim_start:
        draw_car(ax, layout.victim_start, layout.victim_params, colour=VICTIM_COLOUR, zorder=5)
    margin = 0.5
    ax.set_xlim(xmin - margin, xmax + margin)
    ax.set_ylim(ymin - margin, ymax + margin)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.tick_params(labelsize=7)


def _layout_figure_size(layout: Layout, width_in: float = 7.0) -> tuple[float, float]:
    xmin, ymin, xmax, ymax = layout.lot.bounds_m
    aspect = (ymax - ymin + 1.0) / max(xmax - xmin + 1.0, 1e-6)
    return width_in, min(max(width_in * aspect + 0.9, 2.5), 9.0)


def _layout_legend_handles(layout: Layout, *, trajectories: bool) -> list[Any]:
    handles: list[Any] = [
        Patch(facecolor="none", edgecolor=TARGET_COLOUR, linewidth=2.0, label="target slot"),
        Patch(facecolor=BLOCK_AREA_COLOUR, alpha=0.3, label="Ar_tgt"),
    ]
    if layout.parked:
        handles.append(Patch(facecolor=PARKED_COLOUR, edgecolor="#222222", label="parked (E)"))
    if trajectories:
        handles.append(Line2D([], [], color=VICTIM_COLOUR, linewidth=2.0, label="victim (V)"))
        if layout.adversaries:
            handles.append(
                Line2D([], [], color=ADVERSARY_COLOUR, linewidth=2.0, label="adversary (A)")
            )
    else:
        handles.append(Patch(facecolor=VICTIM_COLOUR, edgecolor="#222222", label="victim start"))
        if layout.adversaries:
            handles.append(
                Patch(facecolor=ADVERSARY_START_COLOUR, edgecolor="#222222", label="adversary")
            )
    return handles


@_styled
def layout_figure_svg(layout: Layout, title: str | None = None) -> str:
    """The lot of one layout as inline-ready SVG text."""
    fig = _layout_figure(layout, title)
    return _to_svg(fig)


def _layout_figure(layout: Layout, title: str | None) -> Figure:
    fig, ax = _new_figure(*_layout_figure_size(layout))
    draw_layout(ax, layout)
    if title is None:
        title = f"{layout.scenario}  (seed {layout.seed}, {layout.alignment} alignment)"
    ax.set_title(_plain(title))
    ax.legend(
        handles=_layout_legend_handles(layout, trajectories=False),
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        borderaxespad=0.0,
    )
    return fig


@_styled
def show_figure(layout: Layout, out_path: Path | str) -> Path:
    """Write the lot of one layout to ``out_path`` (``.svg`` or ``.png``, by suffix).

    Used by ``advtest show SCENARIO --seed S --out FILE``.

    Raises:
        ValueError: If the suffix is neither ``.svg`` nor ``.png``.
    """
    out_path = _figure_path(out_path)
    return _write(_layout_figure(layout, None), out_path)


# --------------------------------------------------------------------------- trajectories


def _as_record_dict(record: EpisodeRecord | Mapping[str, Any]) -> Mapping[str, Any]:
    if isinstance(record, EpisodeRecord):
        return {
            "episode": record.episode,
            "success": record.success,
            "termination": record.termination,
            "trajectory": record.trajectory,
            "layout": record.layout,
        }
    return record


def _poses(path: Any) -> list[tuple[float, float, float]]:
    return [(float(p[0]), float(p[1]), float(p[2])) for p in (path or []) if len(p) >= 3]


def _intermediate_indices(count: int, samples: int = 4) -> list[int]:
    if count <= 2:
        return []
    step = (count - 1) / (samples + 1)
    return sorted({int(round(step * k)) for k in range(samples + 1)} - {count - 1})


@_styled
def trajectory_figure(
    records: EpisodeRecord | Mapping[str, Any] | Iterable[EpisodeRecord | Mapping[str, Any]],
    title: str,
) -> str:
    """Episode trajectories over their lot, in the manner of the paper's Fig. 3, as SVG text.

    The lot comes from the first record's ``layout``; the victim's path is green, the
    adversaries' red; car outlines are drawn at the final poses (solid) and at a few
    intermediate poses (faded). A victim ending in a collision gets a black cross.

    Args:
        records: One record or several (records or their dicts) played in the same lot.
        title: Figure title (plain text; no mathtext).

    Returns:
        Inline-ready SVG text.

    Raises:
        ValueError: If there is no record or the first one has no ``layout``.
    """
    if isinstance(records, EpisodeRecord | Mapping):
        items = [_as_record_dict(records)]
    else:
        items = [_as_record_dict(r) for r in records]
    if not items:
        raise ValueError("trajectory_figure needs at least one record")
    if not items[0].get("layout"):
        raise ValueError(f"record of episode {items[0].get('episode')} has no layout to draw")
    layout = Layout.from_dict(dict(items[0]["layout"]))
    fig, ax = _new_figure(*_layout_figure_size(layout, 6.0))
    draw_layout(ax, layout, show_victim_start=False, show_adversary_starts=False)
    single = len(items) == 1
    line_alpha = 0.95 if single else max(0.25, 0.9 / len(items) ** 0.5)
    for item in items:
        trajectory = item.get("trajectory") or {}
        paths = [
            (_poses(trajectory.get("victim")), layout.victim_params, VICTIM_COLOUR, 5.0),
        ] + [
            (_poses(path), layout.adversary_params, ADVERSARY_COLOUR, 4.5)
            for path in trajectory.get("adversaries") or []
        ]
        for poses, params, colour, zorder in paths:
            if not poses:
                continue
            xs, ys = [p[0] for p in poses], [p[1] for p in poses]
            ax.plot(xs, ys, color=colour, linewidth=1.6, alpha=line_alpha, zorder=zorder + 2)
            if single:
                for index in _intermediate_indices(len(poses)):
                    draw_car(
                        ax,
                        poses[index],
                        params,
                        colour=colour,
                        alpha=0.35,
                        filled=False,
                        zorder=zorder,
                        linewidth=0.8,
                    )
            draw_car(ax, poses[-1], params, colour=colour, alpha=0.85, zorder=zorder + 1)
        victim_path = _poses(trajectory.get("victim"))
        if victim_path and item.get("termination") == "victim_collision":
            x, y, _ = victim_path[-1]
            ax.plot([x], [y], "x", color="black", markersize=9, mew=2.0, zorder=9)
    ax.set_title(_plain(title))
    ax.legend(
        handles=_layout_legend_handles(layout, trajectories=True),
        loc="upper left",
        bbox_to_anchor=(1.01, 1.0),
        borderaxespad=0.0,
    )
    return _to_svg(fig)


# --------------------------------------------------------------------------- training curve


def _curve_point(point: Any) -> tuple[float, float, dict[str, float]]:
    """Normalise one training-curve point to ``(env_steps, success_rate, by_alignment)``."""
    if isinstance(point, Mapping):
        steps, rate = point["env_steps"], point["success_rate"]
        split = point.get("by_alignment") or {}
    else:
        steps, rate = point[0], point[1]
        rest = list(point[2:])
        if len(rest) == 1 and isinstance(rest[0], Mapping):
            split = rest[0]
        else:
            split = dict(zip(("front", "rear"), rest, strict=False))
    by_alignment: dict[str, float] = {}
    for name, value in split.items():
        if isinstance(value, Mapping):
            value = value.get("success_rate")
        if value is not None:
            by_alignment[str(name)] = float(value)
    return float(steps), float(rate), by_alignment


def _training_curve(points: Sequence[Any], title: str, main_label: str = "all",
                    kept_steps: int | None = None) -> Figure:
    parsed = sorted((_curve_point(p) for p in points), key=lambda p: p[0])
    if not parsed:
        raise ValueError("training_curve_figure needs at least one point")
    fig, ax = _new_figure(6.0, 3.4)
    steps = [p[0] for p in parsed]
    ax.plot(
        steps,
        [100.0 * p[1] for p in parsed],
        "-o",
        color="#2b83ba",
        markersize=3,
        linewidth=1.8,
        label=_plain(main_label),
    )
    styles = {"front": ("#1a9641", "--"), "rear": ("#d7191c", ":"),
              "zero-sum": ("#d7191c", ":"), "random": ("#fdae61", "-."),
              "nominal": ("#1a9641", "--")}
    names = sorted({name for p in parsed for name in p[2]})
    for name in names:
        series = [(p[0], 100.0 * p[2][name]) for p in parsed if name in p[2]]
        colour, style = styles.get(name, ("#777777", "-."))
        ax.plot(
            [s for s, _ in series],
            [v for _, v in series],
            style,
            color=colour,
            linewidth=1.3,
            label=_plain(name),
        )
    if kept_steps is not None:
        ax.axvline(kept_steps, color="#444444", linestyle="--", linewidth=1.0,
                   label=f"kept checkpoint ({kept_steps:,} steps)")
    ax.set_ylim(-2, 102)
    ax.set_xlabel("environment steps")
    ax.set_ylabel("success rate [%]")
    ax.set_title(_plain(title))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    return fig


@_styled
def training_curve_figure(points: Sequence[Any], title: str = "Victim training") -> str:
    """Success rate against environment steps, optionally split by alignment, as SVG text.

    Args:
        points: ``(env_steps, success_rate)``, ``(env_steps, success_rate, front, rear)``,
            ``(env_steps, success_rate, {"front": r, "rear": r})`` tuples, or dicts with keys
            ``env_steps``, ``success_rate`` and optionally ``by_alignment`` (values either rates
            or ``summarize``'s ``{"success_rate": r, ...}``). Rates are fractions in [0, 1].
        title: Figure title.

    Returns:
        Inline-ready SVG text.
    """
    return _to_svg(_training_curve(points, title))


@_styled
def write_training_curve(
    points: Sequence[Any], out_path: Path | str, title: str = "Victim training",
    main_label: str = "all", kept_steps: int | None = None,
) -> Path:
    """Write :func:`training_curve_figure`'s plot to ``.svg`` or ``.png`` (by suffix).

    ``kept_steps``: the env steps of the shipped checkpoint, drawn as a dashed vertical line.

    Raises:
        ValueError: If the suffix is neither ``.svg`` nor ``.png``.
    """
    out_path = _figure_path(out_path)
    return _write(_training_curve(points, title, main_label, kept_steps), out_path)


def write_svg(svg: str, out_path: Path) -> Path:
    """Write inline SVG text as a standalone ``.svg`` file."""
    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    text = svg if svg.startswith("<?xml") else '<?xml version="1.0" encoding="utf-8"?>\n' + svg
    out_path.write_text(text, encoding="utf-8")
    return out_path
