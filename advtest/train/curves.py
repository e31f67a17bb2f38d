"""Publishing training curves: CSV logs of ``advtest train`` -> figures under reports/training/."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path
from typing import Any

# matplotlib (advtest.report.figures) only when a curve figure is drawn.

DEFAULT_OUT = Path("reports/training")


def published_csv(name: str, out_dir: Path | None = None) -> Path:
    """Where the curve CSV of policy ``name`` is published (default under ``DEFAULT_OUT``)."""
    return (DEFAULT_OUT if out_dir is None else out_dir) / f"{name}_curve.csv"


def copy_curve_csv(curve_csv: Path, out_dir: Path, name: str) -> Path:
    """Copy a run's curve CSV to its published place (unless it is already there)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    target_csv = published_csv(name, out_dir)
    if curve_csv.resolve() != target_csv.resolve():
        shutil.copyfile(curve_csv, target_csv)
    return target_csv


def _read(curve_csv: Path) -> tuple[list[dict[str, str]], list[str]]:
    with curve_csv.open(newline="") as handle:
        reader = csv.DictReader(handle)
        rows = list(reader)
        return rows, list(reader.fieldnames or [])


def _publish(curve_csv: Path, out_dir: Path, name: str, points: list[dict[str, Any]],
             title: str, main_label: str = "all", kept_steps: int | None = None) -> list[Path]:
    """Copy the CSV and draw ``points`` as ``<name>_curve.svg`` and ``.png`` beside it."""
    from advtest.report.figures import write_training_curve

    target_csv = copy_curve_csv(curve_csv, out_dir, name)
    return [target_csv] + [
        write_training_curve(points, out_dir / f"{name}_curve{suffix}", title=title,
                             main_label=main_label, kept_steps=kept_steps)
        for suffix in (".svg", ".png")
    ]


def publish_victim_curve(curve_csv: Path, out_dir: Path = DEFAULT_OUT,
                         name: str = "victim", scenarios: int = 1) -> list[Path]:
    """Copy the victim's curve CSV and draw success against env steps (SVG and PNG).

    ``scenarios`` > 1: the run evaluated several scenarios and the curve is their mean.
    """
    rows, _ = _read(curve_csv)
    points = [
        {"env_steps": int(r["env_steps"]), "success_rate": float(r["success_rate"]),
         "by_alignment": {"front": float(r["front"]), "rear": float(r["rear"])}}
        for r in rows
    ]
    return _publish(curve_csv, out_dir, name, points,
                    f"{name}: success in nominal (BC, DAgger, then PPO) vs env steps"
                    if scenarios == 1 else
                    f"{name}: success, mean over {scenarios} scenarios, vs env steps")


def publish_adversary_curve(curve_csv: Path, out_dir: Path = DEFAULT_OUT,
                            name: str = "adversary", kept_steps: int | None = None) -> list[Path]:
    """Copy an adversary's curve CSV and draw the victim's success against env steps.

    ``kept_steps``: the kept checkpoint's env steps (its rule is in the config), marked.
    """
    rows, _ = _read(curve_csv)
    points = [{"env_steps": int(r["env_steps"]), "success_rate": float(r["victim_success"])}
              for r in rows]
    if not points:
        return [copy_curve_csv(curve_csv, out_dir, name)]
    return _publish(curve_csv, out_dir, name, points,
                    f"{name}: victim success against it vs adversary env steps",
                    kept_steps=kept_steps)


def publish_hardening_curve(curve_csv: Path, out_dir: Path = DEFAULT_OUT,
                            name: str = "victim_hardened") -> list[Path]:
    """Copy a hardening run's curve CSV and draw success per condition against env steps.

    The first condition of the mix is the main line; ``none`` is drawn as ``nominal``.
    """
    rows, fields = _read(curve_csv)
    kinds = fields[fields.index("samples") + 1:fields.index("score")]
    label = {k: "nominal" if k == "none" else k for k in kinds}
    points = [{"env_steps": int(r["env_steps"]), "success_rate": float(r[kinds[0]]),
               "by_alignment": {label[k]: float(r[k]) for k in kinds[1:]}} for r in rows]
    return _publish(curve_csv, out_dir, name, points,
                    f"{name}: victim success per condition over DAgger rounds vs env steps",
                    main_label=label[kinds[0]])
