"""Provenance: the git commit of the code that made a result, and the clean-tree rule.

A result that is committed (a shipped policy's manifest entry, the published study) must name
a commit that reproduces it: ``clean_commit`` and ``require_clean_tree`` refuse a checkout with
uncommitted changes to tracked files, instead of recording ``<sha>-dirty``, which names no
code. ``git_commit`` (with ``-dirty``) stays for scratch results, where it is an honest label.

Ground floor: imports nothing from advtest.
"""

from __future__ import annotations

import subprocess
from pathlib import Path

#: The checkout holding this package (in an installed wheel: site-packages, not a git tree).
REPO_ROOT = Path(__file__).resolve().parents[1]


class DirtyTreeError(RuntimeError):
    """The checkout has uncommitted changes to tracked files, so no commit reproduces it."""


def _git(args: list[str], root: Path) -> str | None:
    try:
        done = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True,
                              timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    return done.stdout if done.returncode == 0 else None


def head_commit(root: Path | None = None) -> str | None:
    """HEAD of the checkout whose top folder is ``root``, else None.

    None also when ``root`` is only somewhere inside another checkout (an installed package in
    a virtual environment that sits in some git tree): that tree's commit says nothing about
    the package.
    """
    root = (root or REPO_ROOT).resolve()
    top = _git(["rev-parse", "--show-toplevel"], root)
    if top is None or Path(top.strip()).resolve() != root:
        return None
    out = _git(["rev-parse", "HEAD"], root)
    if out is None:
        return None
    return out.strip() or None


def changed_files(root: Path | None = None, paths: list[str] | None = None) -> list[str]:
    """Tracked files with uncommitted changes (staged or not), optionally under ``paths``.

    Untracked files are not counted: they are not part of any commit either way.
    """
    args = ["status", "--porcelain", "--untracked-files=no"]
    if paths:
        args += ["--", *paths]
    out = _git(args, root or REPO_ROOT)
    if not out:
        return []
    return [line[3:] for line in out.splitlines() if line.strip()]


def git_commit(root: Path | None = None) -> str:
    """HEAD, with ``-dirty`` if tracked files have changes; ``unknown`` outside a checkout."""
    root = root or REPO_ROOT
    head = head_commit(root)
    if head is None:
        return "unknown"
    return head + ("-dirty" if changed_files(root) else "")


def require_clean_tree(what: str, root: Path | None = None) -> None:
    """Refuse to go on from a checkout with uncommitted changes to tracked files.

    Args:
        what: What would be made, for the message (``"publishing the study"``).
        root: The checkout (default: the one holding this package).

    Raises:
        DirtyTreeError: Tracked files have uncommitted changes; the message names up to five.
    """
    changed = changed_files(root)
    if changed:
        shown = ", ".join(changed[:5]) + (f" and {len(changed) - 5} more" if len(changed) > 5
                                          else "")
        raise DirtyTreeError(
            f"{what} needs a clean git tree (a commit that reproduces it), but tracked files "
            f"have uncommitted changes: {shown}; commit or stash them first")


def clean_commit(what: str = "recording a commit", root: Path | None = None) -> str:
    """HEAD of a clean checkout, for results that are committed (manifests, published reports).

    Returns:
        The commit sha; ``unknown`` outside a git checkout (an installed wheel).

    Raises:
        DirtyTreeError: Tracked files have uncommitted changes.
    """
    root = root or REPO_ROOT
    head = head_commit(root)
    if head is None:
        return "unknown"
    require_clean_tree(what, root)
    return head


def tracked_files_under(folder: Path) -> list[str]:
    """Files under ``folder`` that git tracks, in whichever checkout holds it (else none)."""
    folder = Path(folder).resolve()
    existing = folder
    while not existing.is_dir() and existing != existing.parent:
        existing = existing.parent
    out = _git(["ls-files", "--full-name", "--", str(folder)], existing)
    return [line for line in (out or "").splitlines() if line.strip()]


def checkout_relative(path: str | Path) -> str:
    """``path`` as a published report names it: relative to the checkout when inside it."""
    try:
        return str(Path(path).resolve().relative_to(REPO_ROOT))
    except ValueError:
        return str(path)
