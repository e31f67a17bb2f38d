"""Hand-written inline SVG for the HTML report: metric plots and animated episode replays.

No matplotlib here: these are small, fast to build (a 1000-episode study renders in well under
a second) and need no script. The replays are SMIL-animated SVG (``<animateTransform>``): the
cars move by themselves in any modern browser, contacts appear as red rings at their time, and
the page's optional script only adds a play/pause control.

Every string placed in the SVG is XML-escaped.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any
from xml.sax.saxutils import escape as _xml_escape

#: Longest replay on screen (s): longer episodes are played faster.
MAX_REPLAY_S = 12.0
#: Keyframes per replay at most (poses are subsampled evenly beyond it).
MAX_KEYFRAMES = 160

_FONT = 'font-family="Helvetica, Arial, sans-serif"'


def esc(text: Any) -> str:
    """XML-escape ``text`` for element content and attribute values."""
    return _xml_escape(str(text), {'"': "&quot;", "'": "&#39;"})


def _f(x: float) -> str:
    return f"{x:.2f}".rstrip("0").rstrip(".") if math.isfinite(x) else "0"


# --------------------------------------------------------------------------- forest plot


def forest_plot(rows: Sequence[tuple[str, float | None, Sequence[float] | None, int]],
                *, title: str, axis_label: str = "success rate [%]",
                reference: float | None = None, width: int = 640) -> str:
    """Point estimates with 95% intervals, one row per label, on a 0-100% axis.

    Args:
        rows: ``(label, rate, (lo, hi) or None, episodes)``; rates are fractions.
        title: Plot title.
        axis_label: Label under the axis.
        reference: A rate drawn as a dashed vertical line (e.g. the overall rate).
        width: Width in px.
    """
    label_w, right_w, row_h, top = 190, 180, 22, 30
    plot_w = width - label_w - right_w
    height = top + row_h * len(rows) + 40
    out = [f'<svg class="plot forest" xmlns="http://www.w3.org/2000/svg" width="{width}" '
           f'height="{height}" viewBox="0 0 {width} {height}" role="img" '
           f'aria-label="{esc(title)}" {_FONT} font-size="12">',
           f'<text x="4" y="16" font-weight="bold">{esc(title)}</text>']

    def x_of(rate: float) -> float:
        return label_w + plot_w * max(0.0, min(1.0, rate))

    for tick in range(0, 101, 20):
        x = x_of(tick / 100)
        out.append(f'<line x1="{_f(x)}" y1="{top - 4}" x2="{_f(x)}" '
                   f'y2="{top + row_h * len(rows)}" stroke="#e3e3e3"/>')
        out.append(f'<text x="{_f(x)}" y="{top + row_h * len(rows) + 14}" '
                   f'text-anchor="middle" fill="#555">{tick}</text>')
    out.append(f'<text x="{label_w + plot_w / 2:.0f}" y="{height - 6}" text-anchor="middle" '
               f'fill="#555">{esc(axis_label)}</text>')
    if reference is not None:
        x = x_of(reference)
        out.append(f'<line x1="{_f(x)}" y1="{top - 4}" x2="{_f(x)}" '
                   f'y2="{top + row_h * len(rows)}" stroke="#888" stroke-dasharray="4 3"/>')
    for i, (label, rate, ci, n) in enumerate(rows):
        y = top + row_h * i + row_h / 2
        out.append(f'<text x="{label_w - 8}" y="{_f(y + 4)}" text-anchor="end">'
                   f'{esc(label)}</text>')
        if rate is None:
            continue
        if ci:
            out.append(f'<line x1="{_f(x_of(ci[0]))}" y1="{_f(y)}" x2="{_f(x_of(ci[1]))}" '
                       f'y2="{_f(y)}" stroke="#2b6cb0" stroke-width="2"/>')
        out.append(f'<circle cx="{_f(x_of(rate))}" cy="{_f(y)}" r="4.5" fill="#2b6cb0"/>')
        interval = f" [{100 * ci[0]:.0f}, {100 * ci[1]:.0f}]" if ci else ""
        out.append(f'<text x="{label_w + plot_w + 8}" y="{_f(y + 4)}" fill="#333">'
                   f'{100 * rate:.1f}%{interval} n={n}</text>')
    out.append("</svg>")
    return "".join(out)


# --------------------------------------------------------------------------- stacked causes


def _dark(colour: str) -> bool:
    """Whether a ``#rrggbb`` colour is dark enough to need white text."""
    try:
        r, g, b = (int(colour[i:i + 2], 16) for i in (1, 3, 5))
    except ValueError:
        return False
    return 0.299 * r + 0.587 * g + 0.114 * b < 140


def stacked_causes(rows: Sequence[tuple[str, int, Sequence[tuple[str, str, str, int]]]],
                   *, title: str, width: int = 900) -> str:
    """Per condition, a bar of all its episodes split into success and each failure cause.

    Args:
        rows: ``(condition, episodes, [(cause_key, label, colour, count), ...])``.
        title: Plot title.
        width: Width in px.
    """
    label_w, row_h, top = 170, 24, 30
    plot_w = width - label_w - 20
    legend: dict[str, tuple[str, str]] = {"success": ("parked", "#a6d96a")}
    for _, _, causes in rows:
        for key, label, colour, _count in causes:
            legend.setdefault(key, (label, colour))
    legend_rows = math.ceil(len(legend) / 3)
    height = top + row_h * len(rows) + 20 + 18 * legend_rows
    out = [f'<svg class="plot stacked" xmlns="http://www.w3.org/2000/svg" width="{width}" '
           f'height="{height}" viewBox="0 0 {width} {height}" role="img" '
           f'aria-label="{esc(title)}" {_FONT} font-size="12">',
           f'<text x="4" y="16" font-weight="bold">{esc(title)}</text>']
    for i, (name, n, causes) in enumerate(rows):
        y = top + row_h * i
        out.append(f'<text x="{label_w - 8}" y="{y + 15}" text-anchor="end">{esc(name)}</text>')
        failures = sum(c[3] for c in causes)
        segments = [("success", "parked", "#a6d96a", n - failures), *causes]
        x = float(label_w)
        for key, label, colour, count in segments:
            if count <= 0 or n <= 0:
                continue
            w = plot_w * count / n
            out.append(f'<rect x="{_f(x)}" y="{y + 2}" width="{_f(w)}" height="{row_h - 6}" '
                       f'fill="{esc(colour)}" data-cause="{esc(key)}"><title>{esc(name)}: '
                       f'{esc(label)} {count}/{n} ({100 * count / n:.1f}%)</title></rect>')
            if w > 34:
                ink = "#fff" if _dark(colour) else "#111"
                out.append(f'<text x="{_f(x + w / 2)}" y="{y + 15}" text-anchor="middle" '
                           f'font-size="10" fill="{ink}">{100 * count / n:.0f}%</text>')
            x += w
    y0 = top + row_h * len(rows) + 14
    for j, (_key, (label, colour)) in enumerate(legend.items()):
        lx = label_w + (j % 3) * (plot_w / 3)
        ly = y0 + 18 * (j // 3)
        out.append(f'<rect x="{_f(lx)}" y="{ly - 10}" width="12" height="12" '
                   f'fill="{esc(colour)}"/><text x="{_f(lx + 16)}" y="{ly}">{esc(label)}</text>')
    out.append("</svg>")
    return "".join(out)


# --------------------------------------------------------------------------- histogram


def histogram(bins: Sequence[tuple[float, int]], bin_width: float, *, title: str,
              axis_label: str = "victim impact speed [m/s]", width: int = 420) -> str:
    """Vertical bars of counts per bin (``(lower edge, count)``)."""
    left, bottom, top, height = 36, 34, 26, 190
    plot_w, plot_h = width - left - 10, height - top - bottom
    peak = max((c for _, c in bins), default=0) or 1
    out = [f'<svg class="plot histogram" xmlns="http://www.w3.org/2000/svg" width="{width}" '
           f'height="{height}" viewBox="0 0 {width} {height}" role="img" '
           f'aria-label="{esc(title)}" {_FONT} font-size="11">',
           f'<text x="4" y="15" font-weight="bold">{esc(title)}</text>']
    bw = plot_w / max(1, len(bins))
    for i, (lo, count) in enumerate(bins):
        h = plot_h * count / peak
        x = left + i * bw
        out.append(f'<rect x="{_f(x + 1)}" y="{_f(top + plot_h - h)}" width="{_f(bw - 2)}" '
                   f'height="{_f(h)}" fill="#d6604d"><title>{lo:g}–{lo + bin_width:g} m/s: '
                   f'{count}</title></rect>')
        if count:
            out.append(f'<text x="{_f(x + bw / 2)}" y="{_f(top + plot_h - h - 3)}" '
                       f'text-anchor="middle" font-size="10">{count}</text>')
        if len(bins) <= 12 or i % 2 == 0:
            out.append(f'<text x="{_f(x)}" y="{top + plot_h + 13}" text-anchor="middle" '
                       f'fill="#555">{lo:g}</text>')
    out.append(f'<line x1="{left}" y1="{top + plot_h}" x2="{left + plot_w}" '
               f'y2="{top + plot_h}" stroke="#999"/>')
    out.append(f'<text x="{left + plot_w / 2:.0f}" y="{height - 4}" text-anchor="middle" '
               f'fill="#555">{esc(axis_label)}</text></svg>')
    return "".join(out)


# --------------------------------------------------------------------------- replays


def _box_points(x: float, y: float, length: float, width: float, heading: float) -> str:
    c, s = math.cos(heading), math.sin(heading)
    hl, hw = length / 2, width / 2
    pts = []
    for u, v in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw)):
        pts.append(f"{_f(x + u * c - v * s)},{_f(y + u * s + v * c)}")
    return " ".join(pts)


def _box_polygon(box: Mapping[str, Any], **attrs: str) -> str:
    extra = " ".join(f'{k.replace("_", "-")}="{esc(v)}"' for k, v in attrs.items())
    points = _box_points(box["x_m"], box["y_m"], box["length_m"], box["width_m"],
                         box.get("heading_rad", 0.0))
    return f'<polygon points="{points}" {extra}/>'


def _car_shape(length: float, width: float, colour: str) -> str:
    hl, hw = length / 2, width / 2
    return (f'<rect x="{_f(-hl)}" y="{_f(-hw)}" width="{_f(length)}" height="{_f(width)}" '
            f'fill="{colour}" stroke="#222" stroke-width="0.08"/>'
            f'<polygon points="{_f(hl * 0.92)},0 {_f(hl * 0.45)},{_f(hw * 0.6)} '
            f'{_f(hl * 0.45)},{_f(-hw * 0.6)}" fill="#fff" opacity="0.85"/>')


def _unwrap_deg(headings: Sequence[float]) -> list[float]:
    out: list[float] = []
    for h in headings:
        d = math.degrees(h)
        if out:
            while d - out[-1] > 180:
                d -= 360
            while d - out[-1] < -180:
                d += 360
        out.append(d)
    return out


def _subsample(n: int, limit: int) -> list[int]:
    if n <= limit:
        return list(range(n))
    step = (n - 1) / (limit - 1)
    return sorted({int(round(i * step)) for i in range(limit)})


def _animated_car(poses: Sequence[Sequence[float]], indices: Sequence[int], hold: int,
                  dur: float, length: float, width: float, colour: str, css: str) -> str:
    xs = [poses[i] for i in indices] + [poses[indices[-1]]] * hold
    translate = ";".join(f"{_f(p[0])} {_f(p[1])}" for p in xs)
    rotate = ";".join(_f(d) for d in _unwrap_deg([p[2] for p in xs]))
    return (f'<g class="{css}"><animateTransform attributeName="transform" type="translate" '
            f'values="{translate}" dur="{_f(dur)}s" repeatCount="indefinite"/>'
            f'<g><animateTransform attributeName="transform" type="rotate" values="{rotate}" '
            f'dur="{_f(dur)}s" repeatCount="indefinite"/>{_car_shape(length, width, colour)}'
            f'</g></g>')


def replay_svg(record: Any, *, caption: str, px_per_m: float = 14.0) -> str:
    """A self-playing top-down replay of one episode (SMIL-animated SVG).

    The lot (walls, slots, target, Ar_tgt, parked cars) is static; the victim (green) and the
    adversaries (red) move along their recorded trajectories with their paths traced faintly;
    each victim contact (``contacts`` of newer records, else the final pose of a victim
    collision) appears as a red ring at its time. Long episodes play faster (the speed-up is in
    the caption line).

    Args:
        record: An ``EpisodeRecord`` with ``layout`` and ``trajectory``.
        caption: The animation's accessible label.
        px_per_m: Scale.

    Raises:
        ValueError: If the record has no layout or no victim trajectory.
    """
    layout = record.layout or {}
    trajectory = record.trajectory or {}
    victim = [p for p in trajectory.get("victim") or [] if len(p) >= 3]
    if not layout or not victim:
        raise ValueError(f"episode {record.episode} has no layout or trajectory to replay")
    dt = float(trajectory.get("dt_s") or 0.1)
    lot = layout["lot"]
    xmin, ymin, xmax, ymax = lot["bounds_m"]
    # Crop the long aisle ends to where the cars go.
    xs = [p[0] for p in victim] + [p[0] for path in trajectory.get("adversaries") or []
                                   for p in path]
    xs += [layout["target_pose"]["x_m"]]
    xmin, xmax = max(xmin, min(xs) - 6.0), min(xmax, max(xs) + 6.0)
    margin = 0.6
    w_m, h_m = xmax - xmin + 2 * margin, ymax - ymin + 2 * margin
    width, height = w_m * px_per_m, h_m * px_per_m
    duration = max(dt * (len(victim) - 1), dt)
    speedup = max(1.0, duration / MAX_REPLAY_S)
    play_s = duration / speedup
    indices = _subsample(len(victim), MAX_KEYFRAMES)
    hold = max(2, len(indices) // 6)
    dur = play_s * (len(indices) + hold - 1) / max(1, len(indices) - 1)
    vp, ap = layout["victim_params"], layout.get("adversary_params") or layout["victim_params"]
    # y up: flip inside a group, text outside it.
    flip = (f'transform="translate({_f(-(xmin - margin) * px_per_m)},'
            f'{_f((ymax + margin) * px_per_m)}) scale({_f(px_per_m)},{_f(-px_per_m)})"')
    out = [f'<svg class="replay" xmlns="http://www.w3.org/2000/svg" width="{_f(width)}" '
           f'height="{_f(height + 20)}" viewBox="0 0 {_f(width)} {_f(height + 20)}" '
           f'role="img" aria-label="{esc(caption)}" data-episode="{record.episode}" '
           f'{_FONT} font-size="11">',
           f'<rect width="{_f(width)}" height="{_f(height)}" fill="#f3f3f1"/>',
           f"<g {flip}>"]
    for slot in lot.get("slots") or ():
        box = {"x_m": slot["x_m"], "y_m": slot["y_m"], "length_m": slot["depth_m"],
               "width_m": slot["width_m"], "heading_rad": slot["heading_rad"]}
        out.append(_box_polygon(box, fill="none", stroke="#9a9a9a", stroke_width="0.06"))
    for wall in lot.get("walls") or ():
        out.append(_box_polygon(wall, fill="#4a4a4a"))
    if layout.get("block_area"):
        out.append(_box_polygon(layout["block_area"], fill="#66bd63", fill_opacity="0.2"))
    target = layout["target_slot"]
    out.append(_box_polygon({"x_m": target["x_m"], "y_m": target["y_m"],
                             "length_m": target["depth_m"], "width_m": target["width_m"],
                             "heading_rad": target["heading_rad"]},
                            fill="none", stroke="#1a9641", stroke_width="0.2"))
    for pose in layout.get("parked") or ():
        out.append(f'<g transform="translate({_f(pose["x_m"])} {_f(pose["y_m"])}) '
                   f'rotate({_f(math.degrees(pose["heading_rad"]))})">'
                   f'{_car_shape(vp["length_m"], vp["width_m"], "#9e9e9e")}</g>')
    paths = [(victim, "#1a9641")] + [
        ([p for p in path if len(p) >= 3], "#d7301f")
        for path in trajectory.get("adversaries") or []]
    for poses, colour in paths:
        if len(poses) >= 2:
            points = " ".join(f"{_f(p[0])},{_f(p[1])}" for p in poses)
            out.append(f'<polyline points="{points}" fill="none" stroke="{colour}" '
                       f'stroke-width="0.12" stroke-opacity="0.45"/>')
    for poses, colour in paths[1:]:
        if poses:
            sub = [min(i, len(poses) - 1) for i in indices]
            out.append(_animated_car(poses, sub, hold, dur, ap["length_m"], ap["width_m"],
                                     colour, "adversary"))
    out.append(_animated_car(victim, indices, hold, dur, vp["length_m"], vp["width_m"],
                             "#1a9641", "victim"))
    for t_s, speed in _victim_contacts(record, duration):
        k = min(len(victim) - 1, max(0, int(round(t_s / dt))))
        frac = min(1.0, (indices.index(min(indices, key=lambda i: abs(i - k)))) /
                   max(1, len(indices) + hold - 1))
        x, y = victim[k][0], victim[k][1]
        label = f"contact at {t_s:.1f} s" + (f", {speed:.2f} m/s" if speed is not None else "")
        out.append(f'<circle class="contact" cx="{_f(x)}" cy="{_f(y)}" r="1.6" fill="none" '
                   f'stroke="#e41a1c" stroke-width="0.35" opacity="0"><title>{esc(label)}'
                   f'</title><animate attributeName="opacity" values="0;1" '
                   f'keyTimes="0;{frac:.4f}" calcMode="discrete" dur="{_f(dur)}s" '
                   f'repeatCount="indefinite"/></circle>')
    out.append("</g>")
    # Timeline: a bar filling over the episode.
    out.append(f'<rect x="0" y="{_f(height + 4)}" width="{_f(width)}" height="4" fill="#ddd"/>'
               f'<rect class="timeline" x="0" y="{_f(height + 4)}" width="0" height="4" '
               f'fill="#2b6cb0"><animate attributeName="width" values="0;{_f(width)};'
               f'{_f(width)}" keyTimes="0;{(len(indices) - 1) / (len(indices) + hold - 1):.4f};1"'
               f' dur="{_f(dur)}s" repeatCount="indefinite"/></rect>')
    speed_text = f"{speedup:.1f}× speed" if speedup > 1.05 else "real time"
    out.append(f'<text x="2" y="{_f(height + 18)}" fill="#555">episode {record.episode} · '
               f'{duration:.1f} s, {speed_text}</text></svg>')
    return "".join(out)


def _victim_contacts(record: Any, duration: float) -> list[tuple[float, float | None]]:
    """(time, speed) of victim contacts: the record's ``contacts`` if any, else its end."""
    contacts = getattr(record, "contacts", None) or []
    out = []
    for c in contacts:
        if not isinstance(c, Mapping):
            continue
        if "victim" in (c.get("a"), c.get("b")):
            try:
                out.append((float(c.get("t_s", duration)),
                            None if c.get("speed_m_s") is None else float(c["speed_m_s"])))
            except (TypeError, ValueError):
                continue
    if not out and record.termination == "victim_collision":
        out.append((duration, getattr(record, "victim_impact_speed_m_s", None)))
    return out
