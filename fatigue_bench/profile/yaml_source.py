"""Read a YAML file into plain data plus the file position of every key, within bounds.

PyYAML's composer keeps a mark on every node; walking the node tree ourselves
gives, for each key path, the line and column where it was written, and lets us
refuse duplicate keys (which plain ``yaml.safe_load`` silently overwrites).

Every input is bounded, so that a small file cannot take the machine: only regular
files of at most :data:`MAX_FILE_BYTES` are read (never a device, a FIFO or a
directory), composing stops at :data:`MAX_WRITTEN` values, and the walk at
:data:`MAX_NODES` values (aliases count each time they are used: a "billion laughs"
file stops there) or :data:`MAX_DEPTH` levels (a
recursive alias stops there). Merge keys (``<<``) are refused: ``extends`` is the
profile's way to share settings.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import Any

import yaml

from .errors import InputError, Problem

#: the largest profile or study file read
MAX_FILE_BYTES = 256 * 1024
#: the most values written in one file (mapping keys, values and list items)
MAX_WRITTEN = 20_000
#: the most values once aliases are expanded
MAX_NODES = 50_000
#: the deepest nesting of mappings and lists
MAX_DEPTH = 32
_MERGE = "tag:yaml.org,2002:merge"

Key = tuple[str | int, ...]
#: key path -> (file, line, column), 1-based
Marks = dict[Key, tuple[str, int, int]]


def _mark(file: str, node: yaml.Node) -> tuple[str, int, int]:
    return (file, node.start_mark.line + 1, node.start_mark.column + 1)


def read_bytes(path: Path, label: str, limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, or an :class:`InputError`
    that says why not (opening never blocks: a FIFO or a device is refused, not read)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise InputError.single(label, "no such file") from None
    except OSError as exc:
        if exc.errno == errno.EISDIR:
            raise InputError.single(
                label, "is a directory, not a file (give a .yaml file)"
            ) from None
        raise InputError.single(label, f"cannot be read: {exc.strerror}") from None
    mode = os.fstat(fd).st_mode
    if not stat.S_ISREG(mode):
        os.close(fd)
        if stat.S_ISDIR(mode):
            raise InputError.single(label, "is a directory, not a file (give a .yaml file)")
        raise InputError.single(
            label, "is not a regular file (a device, a pipe or a socket): give a file"
        )
    with os.fdopen(fd, "rb") as f:
        try:
            raw = f.read(limit + 1)
        except OSError as exc:
            raise InputError.single(label, f"cannot be read: {exc.strerror}") from None
    if len(raw) > limit:
        raise InputError([_oversize(label, raw[:limit], limit)])
    return raw


def _oversize(label: str, head: bytes, limit: int) -> Problem:
    """The problem of a file over ``limit`` bytes: where it crosses the limit, and in which
    field, when its first ``limit`` bytes read as YAML (a list typed far too long)."""
    text = head.decode("utf-8", errors="ignore")
    message = f"is larger than {limit // 1024} KiB: not a file of this kind, or far too long"
    path = path_at(text) if b"\x00" not in head else ""
    if not path:
        return Problem(label, message)
    line, column = text.count("\n") + 1, len(text) - text.rfind("\n")
    return Problem(label, f"{message}: the limit falls inside this field; no profile is that "
                   "long (a list of this length is refused whatever its size)", path, line,
                   column)  # fmt: skip


def path_at(text: str) -> str:
    """The key path (``campaign.trace_cycles``) of the last value in the YAML ``text``,
    from its events (the text may stop anywhere: a file cut at a limit); '' at the top."""
    stack: list[list] = []  # [is_mapping, key or index, expecting a key]
    last = ""

    def value_done() -> None:
        if stack and stack[-1][0]:
            stack[-1][1], stack[-1][2] = None, True
        elif stack:
            stack[-1][1] += 1

    try:
        for ev in yaml.parse(text, Loader=yaml.SafeLoader):
            if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                mapping = isinstance(ev, yaml.MappingStartEvent)
                stack.append([True, None, True] if mapping else [False, 0, False])
            elif isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                stack.pop()
                value_done()
            elif isinstance(ev, (yaml.ScalarEvent, yaml.AliasEvent)):
                if stack and stack[-1][0] and stack[-1][2]:
                    stack[-1][1], stack[-1][2] = getattr(ev, "value", "*"), False
                else:
                    last = ".".join(str(k) for is_map, k, _ in stack if is_map and k is not None)
                    value_done()
    except yaml.YAMLError:
        pass  # the text stops here: the path is where it stopped
    return last


def read_text(path: Path, label: str, limit: int = MAX_FILE_BYTES) -> str:
    """The file's text, or an :class:`InputError` that says why it cannot be read."""
    raw = read_bytes(path, label, limit)
    if b"\x00" in raw:
        raise InputError.single(label, "is a binary file, not YAML text (it contains NUL bytes)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError.single(
            label, f"is not UTF-8 text (byte {exc.start} cannot be decoded); save it as UTF-8"
        ) from None


def load(path: Path, label: str | None = None) -> tuple[dict[str, Any], Marks]:
    """Parse ``path`` into a mapping and the marks of its keys.

    Raises :class:`InputError` for unreadable files, YAML syntax errors,
    duplicate keys, an empty document or a top level that is not a mapping.
    """
    label = label or str(path)
    return parse(read_text(path, label), label)


def parse(text: str, label: str) -> tuple[dict[str, Any], Marks]:
    """:func:`load` of a text already read."""
    data, marks = _walk(text, label)
    if not isinstance(data, dict):
        kind = {list: "list", str: "text", int: "number", float: "number"}.get(type(data), "value")
        raise InputError.single(
            label,
            f"the top level is a {kind}, not a mapping: a profile is a YAML mapping of keys "
            "such as name, extends, bench, references, control, campaign",
            line=1,
            column=1,
        )
    return data, marks


def scalar(label: str, key: str, text: str):
    """One value written on a command line (``--set KEY=VALUE``), read as a YAML scalar."""
    value, _ = _walk(text, label)
    if isinstance(value, (dict, list)):
        raise InputError.single(
            label, f"'{key}={text}': the value is not a YAML scalar (a number, true/false, text)"
        )
    return value


class _TooLarge(Exception):
    def __init__(self, mark):
        self.mark = mark


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader, counting the nodes it composes (before any is expanded)."""

    def __init__(self, stream):
        super().__init__(stream)
        self.composed = 0

    def compose_node(self, parent, index):
        self.composed += 1
        if self.composed > MAX_WRITTEN:
            raise _TooLarge(self.peek_event().start_mark)
        return super().compose_node(parent, index)


class _Walker:
    """Builds plain data from the composed node tree, with the mark of every key, counting
    what it builds (aliases count each time they are used) and how deep it goes."""

    def __init__(self, loader: _BoundedLoader, label: str):
        self.loader, self.label = loader, label
        self.marks: Marks = {}
        self.problems: list[Problem] = []
        self.count = 0

    def _problem(self, message: str, key: Key, node: yaml.Node) -> None:
        self.problems.append(
            Problem(self.label, message, ".".join(map(str, key)), *_mark(self.label, node)[1:])
        )

    def build(self, node: yaml.Node, key: Key) -> Any:
        self.count += 1
        if self.count > MAX_NODES or len(key) > MAX_DEPTH:
            what = (
                f"more than {MAX_NODES} values (aliases expanded)"
                if self.count > MAX_NODES
                else f"values nested deeper than {MAX_DEPTH} levels (a recursive alias?)"
            )
            line, col = _mark(self.label, node)[1:]
            message = f"holds {what}: no profile is that large"
            raise InputError([Problem(self.label, message, "", line, col)])
        if isinstance(node, yaml.MappingNode):
            return self.mapping(node, key)
        if isinstance(node, yaml.SequenceNode):
            items = []
            for i, item in enumerate(node.value):
                self.marks[key + (i,)] = _mark(self.label, item)
                items.append(self.build(item, key + (i,)))
            return items
        return self.loader.construct_object(node, deep=True)

    def mapping(self, node: yaml.MappingNode, key: Key) -> dict:
        out: dict[Any, Any] = {}
        for k_node, v_node in node.value:
            if k_node.tag == _MERGE:
                self._problem(
                    "YAML merge keys (<<) are not read in profiles: use "
                    "'extends: OTHER_PROFILE' to share settings",
                    key,
                    k_node,
                )
                continue
            if not isinstance(k_node, yaml.ScalarNode):
                self._problem("keys must be text, not a list or a mapping", key, k_node)
                continue
            k = self.loader.construct_object(k_node, deep=True)
            if not isinstance(k, str):
                self._problem(f"keys must be text, got {k!r}", key, k_node)
                continue
            if k in out:
                first = self.marks[key + (k,)]
                self._problem(f"duplicate key (first given at line {first[1]})", key + (k,), k_node)
                continue
            self.marks[key + (k,)] = _mark(self.label, k_node)
            out[k] = self.build(v_node, key + (k,))
        return out


def _walk(text: str, label: str) -> tuple[Any, Marks]:
    loader = _BoundedLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise InputError.single(
                label,
                "is empty; a profile is a YAML mapping with at least 'name' and 'extends' "
                "or the sections bench, references and campaign",
            )
        walker = _Walker(loader, label)
        walker.marks[()] = _mark(label, node)
        data = walker.build(node, ())
    except _TooLarge as exc:
        line, col = exc.mark.line + 1, exc.mark.column + 1
        message = f"holds more than {MAX_WRITTEN} values: no profile is that large"
        where = path_at(text[: exc.mark.index])
        raise InputError([Problem(label, message, where, line, col)]) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        what = exc.problem or "YAML syntax error"
        if exc.context:
            what = f"{exc.context}, {what}"
        line, col = (mark.line + 1, mark.column + 1) if mark else (0, 0)
        raise InputError([Problem(label, f"YAML syntax error: {what}", "", line, col)]) from None
    except yaml.YAMLError as exc:
        raise InputError.single(label, f"YAML error: {exc}") from None
    finally:
        loader.dispose()
    if walker.problems:
        raise InputError(walker.problems)
    return data, walker.marks
