"""Read a YAML file into plain data plus the file position of every key.

PyYAML's composer keeps a mark on every node; walking the node tree ourselves
gives, for each key path, the line and column where it was written, and lets us
refuse duplicate keys (which plain ``yaml.safe_load`` silently overwrites).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .errors import InputError, Problem

Key = tuple[str | int, ...]
#: key path -> (file, line, column), 1-based
Marks = dict[Key, tuple[str, int, int]]


def _mark(file: str, node: yaml.Node) -> tuple[str, int, int]:
    return (file, node.start_mark.line + 1, node.start_mark.column + 1)


def read_text(path: Path, label: str) -> str:
    """The file's text, or an :class:`InputError` that says why it cannot be read."""
    if not path.exists():
        raise InputError.single(label, "no such file")
    if path.is_dir():
        raise InputError.single(label, "is a directory, not a profile file (give a .yaml file)")
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError.single(label, f"cannot be read: {exc.strerror}") from None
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
    text = read_text(path, label)
    loader = yaml.SafeLoader(text)
    problems: list[Problem] = []
    marks: Marks = {}
    try:
        node = loader.get_single_node()
        if node is None:
            raise InputError.single(
                label,
                "is empty; a profile is a YAML mapping with at least 'name' and 'extends' "
                "or the sections bench, references and campaign",
            )

        def build(node: yaml.Node, key: Key) -> Any:
            if isinstance(node, yaml.MappingNode):
                loader.flatten_mapping(node)
                out: dict[Any, Any] = {}
                for k_node, v_node in node.value:
                    k = loader.construct_object(k_node, deep=True)
                    if not isinstance(k, str):
                        problems.append(
                            Problem(
                                label,
                                f"keys must be text, got {k!r}",
                                ".".join(map(str, key)),
                                *_mark(label, k_node)[1:],
                            )
                        )
                        continue
                    if k in out:
                        first = marks[key + (k,)]
                        problems.append(
                            Problem(
                                label,
                                f"duplicate key (first given at line {first[1]})",
                                ".".join(map(str, key + (k,))),
                                *_mark(label, k_node)[1:],
                            )
                        )
                        continue
                    marks[key + (k,)] = _mark(label, k_node)
                    out[k] = build(v_node, key + (k,))
                return out
            if isinstance(node, yaml.SequenceNode):
                items = []
                for i, item in enumerate(node.value):
                    marks[key + (i,)] = _mark(label, item)
                    items.append(build(item, key + (i,)))
                return items
            return loader.construct_object(node, deep=True)

        marks[()] = _mark(label, node)
        data = build(node, ())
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
    if problems:
        raise InputError(problems)
    if not isinstance(data, dict):
        kind = type(data).__name__
        raise InputError.single(
            label,
            f"the top level is a {kind} ({data!r:.40}), but a profile must be a mapping "
            "of keys such as name, extends, bench, references, control, campaign",
            line=1,
            column=1,
        )
    return data, marks
