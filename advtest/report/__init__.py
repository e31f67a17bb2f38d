"""Reports: Markdown and self-contained HTML robustness reports, and their figures.

``write_reports`` and ``rebuild_reports`` live in :mod:`advtest.report.build`, figures in
:mod:`advtest.report.figures`; both are imported lazily so that ``import advtest.report`` does not
pull in matplotlib.
"""

from __future__ import annotations

from typing import Any

__all__ = ["load_run_dir", "rebuild_reports", "write_reports"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from advtest.report import build

        return getattr(build, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
