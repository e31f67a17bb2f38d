r"""Untrusted text in Markdown: code spans that their content cannot close.

A CommonMark code span opened by a run of N backticks ends at the next run of exactly N
backticks, so a fence must be longer than every backtick run of the content; content that
begins or ends with a backtick needs a space of padding (which renderers strip). Inside a
code span nothing else is markup, raw HTML included, so a well-fenced span is inert.

In a GFM table the row is split into cells before inline parsing, at every ``|`` that has no
backslash right before it, code spans included; the backslash is dropped from the cell. So
``table=True`` writes each ``|`` as ``\|`` (checked against cmark-gfm and markdown-it-py in
``tests/test_reliability_textsafe.py``): the cell cannot be split, the span cannot be cut open,
and the text shows as given.
"""

from __future__ import annotations

import re

_BACKTICK_RUNS = re.compile(r"`+")


def code_span(text: object, *, table: bool = True) -> str:
    """``text`` as one inert Markdown code span, on one line.

    Whitespace runs (newlines included) become single spaces. With ``table`` (the default:
    every span of advtest's reports sits in a table cell) pipes are escaped for GFM tables.

    >>> code_span("advtest run x")
    '`advtest run x`'
    >>> code_span("a ``b`` c")
    '``` a ``b`` c ```'
    >>> code_span("`x")
    '`` `x ``'
    """
    content = " ".join(str(text).split())
    if table:
        content = content.replace("|", "\\|")
    longest = max((len(run) for run in _BACKTICK_RUNS.findall(content)), default=0)
    fence = "`" * (longest + 1)
    if longest or not content:
        # Pad so that a leading or trailing backtick cannot join the fence.
        return f"{fence} {content} {fence}"
    return f"{fence}{content}{fence}"
