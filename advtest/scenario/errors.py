"""Located scenario errors: one ``Problem`` per fault, gathered in a ``ScenarioError``."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace

FieldPath = tuple[str | int, ...]


def format_path(path: Sequence[str | int]) -> str:
    """Dotted field path, list indices included (``adversaries.0.slot_offset``)."""
    return ".".join(str(part) for part in path)


@dataclass(frozen=True)
class Problem:
    """One fault in a scenario.

    Attributes:
        file: The scenario file name, or ``None`` for a spec built in Python.
        line: The 1-based line of the offending key, or ``None`` when unknown.
        field_path: Dotted path of the field (``victim.distance``); empty for whole-file faults.
        message: What is wrong, in one line.
    """

    file: str | None
    line: int | None
    field_path: str
    message: str

    def __str__(self) -> str:
        where = self.file or "<scenario>"
        if self.line is not None:
            where = f"{where}:{self.line}"
        if self.field_path:
            return f"{where}: {self.field_path}: {self.message}"
        return f"{where}: {self.message}"


#: Most problems an error shows (``str()``); the rest are counted on one last line.
MAX_SHOWN_PROBLEMS = 20


class ScenarioError(Exception):
    """An invalid scenario; ``problems`` lists every fault found, ``str()`` one per line.

    ``str()`` shows the first ``MAX_SHOWN_PROBLEMS`` problems and then one line counting the
    others (a file of 100k unknown keys printed 100k lines).
    """

    def __init__(self, problems: Iterable[Problem]) -> None:
        self.problems: list[Problem] = list(problems)
        super().__init__(self._text())

    def _text(self) -> str:
        shown = [str(p) for p in self.problems[:MAX_SHOWN_PROBLEMS]]
        hidden = len(self.problems) - len(shown)
        if hidden > 0:
            first = self.problems[0]
            where = first.file or "<scenario>"
            shown.append(f"{where}: ... and {hidden} more problems not shown "
                         f"({len(self.problems)} in all)")
        return "\n".join(shown)

    @classmethod
    def single(
        cls,
        message: str,
        field_path: str = "",
        file: str | None = None,
        line: int | None = None,
    ) -> ScenarioError:
        """An error holding one problem."""
        return cls([Problem(file, line, field_path, message)])

    def located(self, file: str | None, line_of: object = None) -> ScenarioError:
        """A copy with ``file`` set and, via ``line_of(field_path) -> int | None``, lines filled."""
        problems = []
        for problem in self.problems:
            line = problem.line
            if line is None and callable(line_of):
                line = line_of(problem.field_path)
            problems.append(replace(problem, file=problem.file or file, line=line))
        return ScenarioError(problems)

    def __str__(self) -> str:
        return self._text()
