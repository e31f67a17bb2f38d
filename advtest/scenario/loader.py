"""Loading scenario YAML into a ``ScenarioSpec``, with errors located at ``file:line``.

Only ``yaml.safe_load`` semantics are used, through a ``SafeLoader`` subclass that

- records the line of every mapping key and list item, so a pydantic error location
  (``victim.distance``) maps back to the line it came from;
- rejects aliases (``*name``; anchor/alias "billion laughs" bombs cannot expand), duplicate
  keys and nesting deeper than ``MAX_DEPTH``.

Every failure (bad bytes, YAML syntax, unknown tags, wrong types, unknown keys, impossible
geometry) raises ``ScenarioError`` whose ``str()`` is one ``file:line: field.path: message``
line per problem. The loaded spec's ``source_path`` and ``sha256`` (of the file bytes) are
set; see ``ScenarioSpec``.
"""

from __future__ import annotations

import difflib
import hashlib
import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any, get_args, get_origin

import yaml
from pydantic import BaseModel, ValidationError

from advtest.fileio import NotRegularFileError, read_regular_bytes
from advtest.scenario.errors import Problem, ScenarioError, format_path
from advtest.scenario.spec import ScenarioSpec

#: Deepest nesting of mappings and lists accepted.
MAX_DEPTH = 32

#: Largest scenario file accepted, bytes.
MAX_BYTES = 1 << 20

#: Most YAML nodes (mapping keys, values, list items) accepted: the shipped scenarios have
#: about a hundred; a 1 MB list of 500k items would take seconds and hundreds of MB to build.
MAX_NODES = 20_000

SCENARIO_SUFFIXES = (".yaml", ".yml")


class _LineDict(dict):  # type: ignore[type-arg]
    """A mapping that remembers its own line and the line of each key."""

    line: int
    key_lines: dict[Any, int]


class _LineList(list):  # type: ignore[type-arg]
    """A list that remembers its own line and the line of each item."""

    line: int
    item_lines: list[int]


class _YamlProblem(Exception):
    def __init__(self, message: str, line: int | None) -> None:
        super().__init__(message)
        self.message, self.line = message, line


class _LocatingLoader(yaml.SafeLoader):
    """SafeLoader keeping line numbers; no aliases, no duplicate keys, bounded depth."""

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise _YamlProblem(
                "YAML aliases (*name) are not allowed in scenarios; write the value out",
                event.start_mark.line + 1,
            )
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise _YamlProblem(
                f"more than {MAX_NODES} YAML values (keys, items, scalars); a scenario needs "
                "far fewer", self.peek_event().start_mark.line + 1)
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _YamlProblem(
                    f"nested deeper than {MAX_DEPTH} levels",
                    self.peek_event().start_mark.line + 1,
                )
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1

    def construct_object(self, node: Any, deep: bool = False) -> Any:  # noqa: D102
        try:
            return super().construct_object(node, deep=deep)
        except (yaml.YAMLError, _YamlProblem, RecursionError):
            raise
        except (ValueError, TypeError, KeyError, AttributeError, OverflowError) as exc:
            # PyYAML's constructors fail this way on a scalar that does not fit its explicit
            # tag (``!!timestamp x``, ``!!bool x``) or on an over-long integer.
            tag = str(node.tag).replace("tag:yaml.org,2002:", "!!")
            detail = " ".join(str(exc).split())[:120]
            raise _YamlProblem(f"cannot read this {tag} value ({type(exc).__name__}: {detail})",
                               node.start_mark.line + 1) from None

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:  # noqa: D102
        if not isinstance(node, yaml.MappingNode):  # e.g. ``!!map scalar``
            raise _YamlProblem(f"tag {node.tag!r} needs a mapping", node.start_mark.line + 1)
        self.flatten_mapping(node)
        result = _LineDict()
        result.line = node.start_mark.line + 1
        result.key_lines = {}
        for key_node, value_node in node.value:
            key = self.construct_object(key_node, deep=True)
            try:
                hash(key)
            except TypeError:
                raise _YamlProblem(
                    "a mapping key must be a plain value", key_node.start_mark.line + 1
                ) from None
            if key in result:
                raise _YamlProblem(f"duplicate key {key!r}", key_node.start_mark.line + 1)
            result[key] = self.construct_object(value_node, deep=True)
            result.key_lines[key] = key_node.start_mark.line + 1
        return result

    def construct_sequence(self, node: Any, deep: bool = False) -> Any:  # noqa: D102
        if not isinstance(node, yaml.SequenceNode):  # e.g. ``!!seq scalar``
            raise _YamlProblem(f"tag {node.tag!r} needs a list", node.start_mark.line + 1)
        result = _LineList(self.construct_object(child, deep=True) for child in node.value)
        result.line = node.start_mark.line + 1
        result.item_lines = [child.start_mark.line + 1 for child in node.value]
        return result


_LocatingLoader.add_constructor("tag:yaml.org,2002:map", _LocatingLoader.construct_mapping)
_LocatingLoader.add_constructor("tag:yaml.org,2002:seq", _LocatingLoader.construct_sequence)


def _line_of(data: Any, path: Iterable[str | int]) -> int | None:
    """Line of the deepest key or item of ``path`` present in the parsed YAML tree."""
    line = getattr(data, "line", None)
    node = data
    for part in path:
        if isinstance(node, _LineDict) and part in node:
            line = node.key_lines.get(part, line)
            node = node[part]
        elif isinstance(node, _LineList) and isinstance(part, int) and 0 <= part < len(node):
            line = node.item_lines[part]
            node = node[part]
        else:
            break
    return line


def _parse_dotted(path: str) -> tuple[str | int, ...]:
    return tuple(int(p) if p.isdigit() else p for p in path.split(".")) if path else ()


def _model_at(path: tuple[str | int, ...]) -> type[BaseModel] | None:
    """The model class the field path points into, for key suggestions."""
    model: Any = ScenarioSpec
    for part in path:
        if isinstance(part, int):
            continue
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return None
        field = model.model_fields.get(str(part))
        if field is None:
            return None
        model = _find_model(field.annotation)
    return model if isinstance(model, type) and issubclass(model, BaseModel) else None


def _find_model(annotation: Any) -> Any:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if get_origin(annotation) is dict:
        return _find_model(get_args(annotation)[1])
    for arg in get_args(annotation):
        found = _find_model(arg)
        if found is not None:
            return found
    return None


def _message(error: Any) -> str:
    kind, message = error["type"], error["msg"]
    loc = tuple(error["loc"])
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1])
        key = str(loc[-1])
        text = f"unknown key {key!r}"
        if model is not None:
            close = difflib.get_close_matches(key, list(model.model_fields), n=1)
            if close:
                text += f"; did you mean {close[0]!r}?"
            else:
                text += f" (allowed: {', '.join(model.model_fields)})"
        return text
    if kind == "string_pattern_mismatch" and loc == ("name",):
        return (
            "must be 1 to 64 letters, digits, '_', '.' or '-', starting with a letter, digit or '_'"
        )
    if kind == "missing":
        return "required key is missing"
    if kind == "value_error" and message.startswith("Value error, "):
        return message[len("Value error, ") :]
    if kind in ("model_type", "dict_type"):
        return f"expected a mapping, got {type(error.get('input')).__name__}"
    return message


def _problems_from_validation(exc: ValidationError, data: Any, filename: str) -> list[Problem]:
    problems = []
    for error in exc.errors(include_url=False):
        loc = tuple(part for part in error["loc"] if isinstance(part, str | int))
        message = _message(error)
        if "[key]" in loc:  # pydantic marks a bad mapping key this way
            loc = loc[: loc.index("[key]")]
            message = f"bad key: {message}"
        line = _line_of(data, loc)
        # A key or message may hold newlines or control characters: keep one problem per line.
        shown = tuple(_key_text(p) if isinstance(p, str) else p for p in loc)
        problems.append(Problem(filename, line, format_path(shown), _one_line(message)))
    return problems


def _one_line(text: str) -> str:
    r"""``text`` with newlines and other non-printable characters escaped (``\n``)."""
    return text if text.isprintable() else repr(text)[1:-1]


def _key_text(key: str) -> str:
    """A key as shown in a field path: quoted if blank, padded or not printable."""
    return key if key and key == key.strip() and key.isprintable() else repr(key)


def _kind(value: Any) -> str:
    if isinstance(value, list):
        return "a list"
    if isinstance(value, str):
        return "a string"
    return type(value).__name__


def _decode(raw: bytes, filename: str) -> str:
    if len(raw) > MAX_BYTES:
        raise ScenarioError.single(f"file larger than {MAX_BYTES} bytes", file=filename, line=1)
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise ScenarioError.single(
            f"not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})",
            file=filename,
            line=line,
        ) from None
    return text


def _parse_yaml(text: str, filename: str) -> Any:
    loader = None
    try:
        loader = _LocatingLoader(text)
        return loader.get_single_data()
    except _YamlProblem as exc:
        raise ScenarioError.single(exc.message, file=filename, line=exc.line) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        message = " ".join(str(part) for part in (exc.context, exc.problem) if part)
        message = message.replace("\n", " ") or "invalid YAML"
        raise ScenarioError.single(f"YAML error: {message}", file=filename, line=line) from None
    except yaml.YAMLError as exc:
        line = None
        position = getattr(exc, "position", None)
        if isinstance(position, int):
            line = text[:position].count("\n") + 1
        if isinstance(exc, yaml.reader.ReaderError):
            message = f"unacceptable character #x{exc.character:04x}: {exc.reason}"
        else:
            message = str(exc).replace("\n", " ")
        raise ScenarioError.single(f"YAML error: {message}", file=filename, line=line) from None
    except (ValueError, RecursionError, OverflowError) as exc:
        # e.g. an integer literal longer than Python's int conversion limit
        message = str(exc).replace("\n", " ")[:200]
        long_number = re.search(r"[0-9_]{1000,}", text)
        line = text[: long_number.start()].count("\n") + 1 if long_number else None
        raise ScenarioError.single(f"YAML error: {message}", file=filename, line=line) from None
    finally:
        if loader is not None:
            loader.dispose()


def load_scenario_text(
    text: str | bytes,
    filename: str = "<string>",
    *,
    source_path: Path | None = None,
) -> ScenarioSpec:
    """Parse and validate scenario YAML given as text or bytes.

    Args:
        text: The YAML document (bytes are decoded as UTF-8).
        filename: Name used in error messages.
        source_path: Recorded as the spec's ``source_path``.

    Raises:
        ScenarioError: anything wrong, every problem located at ``filename:line``.
    """
    raw = text if isinstance(text, bytes) else text.encode("utf-8")
    sha256 = hashlib.sha256(raw).hexdigest()
    decoded = _decode(raw, filename) if isinstance(text, bytes) else text
    if len(raw) > MAX_BYTES:
        raise ScenarioError.single(f"file larger than {MAX_BYTES} bytes", file=filename, line=1)
    if not decoded.strip():
        raise ScenarioError.single("empty scenario file", file=filename, line=1)
    data = _parse_yaml(decoded, filename)
    if data is None:
        raise ScenarioError.single("empty scenario file (no YAML document)", file=filename, line=1)
    if not isinstance(data, dict):
        raise ScenarioError.single(
            f"the top level must be a mapping of keys (name, lot, target, ...), got {_kind(data)}",
            file=filename,
            line=getattr(data, "line", 1),
        )
    try:
        spec = ScenarioSpec.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_problems_from_validation(exc, data, filename)) from None
    except ScenarioError as exc:
        raise exc.located(filename, lambda p: _line_of(data, _parse_dotted(p))) from None
    except RecursionError:
        raise ScenarioError.single("nested too deeply", file=filename, line=1) from None
    return spec.with_source(source_path, sha256)


def load_scenario(path: str | Path) -> ScenarioSpec:
    """Load and validate one scenario file.

    The result's ``source_path`` is ``path`` and ``sha256`` the hex digest of its bytes.

    Raises:
        ScenarioError: the file is missing, unreadable or invalid (located problems).
    """
    path = Path(path)
    try:
        if path.is_dir():
            raise ScenarioError.single("is a folder, not a scenario file", file=str(path))
        # Regular files only, opened without blocking: a FIFO would wait for a writer forever.
        raw = read_regular_bytes(path, MAX_BYTES + 1)
    except FileNotFoundError:
        raise ScenarioError.single("no such file", file=str(path)) from None
    except NotRegularFileError as exc:
        raise ScenarioError.single(str(exc).split(": ", 1)[-1], file=str(path)) from None
    except OSError as exc:
        raise ScenarioError.single(f"cannot read: {exc.strerror or exc}",
                                   file=str(path)) from None
    return load_scenario_text(raw, str(path), source_path=path)


def find_scenarios(paths: Iterable[str | Path]) -> list[Path]:
    """Files among ``paths``, folders expanded (recursively, sorted) to ``*.yaml``/``*.yml``.

    Paths that do not exist are returned as they are, so the caller reports them.
    """
    found: list[Path] = []
    for entry in paths:
        path = Path(entry)
        if path.is_dir():
            found.extend(
                sorted(p for p in path.rglob("*") if p.suffix in SCENARIO_SUFFIXES and p.is_file())
            )
        else:
            found.append(path)
    return found
