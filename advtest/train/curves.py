"""Publishing training curves: CSV logs of ``advtest train`` -> figures under reports/training/."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

DEFAULT_OUT = Path("reports/training")


def publish_victim_curve(curve_csv: Path, out_dir: Path = DEFAULT_OUT,
                         name: str = "victim") -> list[Path]:
    """Copy the victim's curve CSV and draw success against env steps (SVG and PNG)."""
    from advtest.report.figures import write_training_curve

    out_dir.mkdir(parents=True, exist_ok=True)
    with curve_csv.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    points = [
        {"env_steps": int(r["env_steps"]), "success_rate": float(r["success_rate"]),
         "by_alignment": {"front": float(r["front"]), "rear": float(r["rear"])}}
        for r in rows
    ]
    target_csv = out_dir / f"{name}_curve.csv"
    if curve_csv.resolve() != target_csv.resolve():
        shutil.copyfile(curve_csv, target_csv)
    title = f"{name}: success in nominal (BC, DAgger, then PPO) vs env steps"
    return [target_csv] + [
        write_training_curve(points, out_dir / f"{name}_curve{suffix}", title=title)
        for suffix in (".svg", ".png")
    ]


def publish_adversary_curve(curve_csv: Path, out_dir: Path = DEFAULT_OUT,
                            name: str = "adversary") -> list[Path]:
    """Copy an adversary's curve CSV and draw the victim's success against env steps."""
    from advtest.report.figures import write_training_curve

    out_dir.mkdir(parents=True, exist_ok=True)
    with curve_csv.open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    points = [{"env_steps": int(r["env_steps"]), "success_rate": float(r["victim_success"])}
              for r in rows]
    target_csv = out_dir / f"{name}_curve.csv"
    if curve_csv.resolve() != target_csv.resolve():
        shutil.copyfile(curve_csv, target_csv)
    if not points:
        return [target_csv]
    title = f"{name}: victim success against it vs adversary env steps"
    return [target_csv] + [
        write_training_curve(points, out_dir / f"{name}_curve{suffix}", title=title)
        for suffix in (".svg", ".png")
    ]


def publish_hardening_curve(curve_csv: Path, out_dir: Path = DEFAULT_OUT,
                            name: str = "victim_hardened") -> list[Path]:
    """Copy a hardening run's curve CSV and draw success per condition against env steps.

    The first condition of the mix is the main line; ``none`` is drawn as ``nominal``.
    """
    from advtest.report.figures import write_training_curve

    out_dir.mkdir(parents=True, exist_ok=True)
    with curve_csv.open(newline="") as handle:
        reader = csv.DictReader(handle)
        rows = list(reader)
        fields = list(reader.fieldnames or [])
    kinds = fields[fields.index("samples") + 1:fields.index("score")]
    label = {k: "nominal" if k == "none" else k for k in kinds}
    points = [{"env_steps": int(r["env_steps"]), "success_rate": float(r[kinds[0]]),
               "by_alignment": {label[k]: float(r[k]) for k in kinds[1:]}} for r in rows]
    target_csv = out_dir / f"{name}_curve.csv"
    if curve_csv.resolve() != target_csv.resolve():
        shutil.copyfile(curve_csv, target_csv)
    title = f"{name}: victim success per condition over DAgger rounds vs env steps"
    return [target_csv] + [
        write_training_curve(points, out_dir / f"{name}_curve{suffix}", title=title,
                             main_label=label[kinds[0]])
        for suffix in (".svg", ".png")
    ]
