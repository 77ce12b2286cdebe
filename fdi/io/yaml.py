"""Reading YAML strictly and within limits: every problem is one ``ConfigError`` line that
names the file.

Limits on what is read (docs/config.md, "Limits"): a file of at most ``MAX_BYTES``, nested
at most ``MAX_DEPTH`` levels, and at most ``MAX_NODES`` values once aliases are expanded
(a small file of nested aliases can otherwise stand for billions of values). Duplicate
keys are refused instead of silently keeping the last.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from ..core.errors import ConfigError

__all__ = [
    "MAX_BYTES",
    "MAX_DEPTH",
    "MAX_NODES",
    "apply_override",
    "read_mapping_file",
    "read_yaml",
    "read_yaml_file",
    "set_key",
]

MAX_BYTES = 1_000_000
MAX_DEPTH = 64
MAX_NODES = 100_000


class _StrictLoader(yaml.SafeLoader):
    """SafeLoader that refuses duplicate keys instead of keeping the last one."""


def _mapping(loader: _StrictLoader, node: yaml.MappingNode) -> dict[Any, Any]:
    seen: dict[Any, Any] = {}
    for key_node, value_node in node.value:
        key = loader.construct_object(key_node)
        if not isinstance(key, (str, int, float, bool)) and key is not None:
            line = key_node.start_mark.line + 1
            raise ConfigError(f"key at line {line}: got a {type(key).__name__}, expected a name")
        if key in seen:
            line = key_node.start_mark.line + 1
            raise ConfigError(f"duplicate key {key!r} at line {line}: each key may appear once")
        seen[key] = loader.construct_object(value_node, deep=True)
    return seen


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _mapping)


def _check_size(root: yaml.Node, where: str) -> None:
    """Refuse a document deeper than MAX_DEPTH or larger than MAX_NODES once expanded.

    Aliases make the composed document a graph; its expanded size is counted per distinct
    node (memoised), so the check is linear in the file even when the value is not.
    """
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    order: list[yaml.Node] = []
    stack: list[tuple[yaml.Node, int]] = [(root, 1)]
    seen: set[int] = set()
    while stack:  # iterative: a deep document must not exhaust Python's recursion
        node, level = stack.pop()
        if level > MAX_DEPTH:
            raise ConfigError(f"{where}: nested more than {MAX_DEPTH} levels deep")
        if id(node) in seen:
            continue
        seen.add(id(node))
        order.append(node)
        for child in _children(node):
            stack.append((child, level + 1))
    for node in reversed(order):  # children before parents
        kids = _children(node)
        size[id(node)] = 1 + sum(size.get(id(c), 1) for c in kids)
        depth[id(node)] = 1 + max((depth.get(id(c), 1) for c in kids), default=0)
        if size[id(node)] > MAX_NODES:
            raise ConfigError(
                f"{where}: expands to more than {MAX_NODES} values (aliases included); "
                "a config is a few hundred"
            )
        if depth[id(node)] > MAX_DEPTH:
            raise ConfigError(f"{where}: nested more than {MAX_DEPTH} levels deep")


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


def read_yaml(text: str, where: str) -> Any:
    """Parse YAML text strictly; ``where`` names the source in errors."""
    loader = _StrictLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_size(node, where)
        return loader.construct_document(node)
    except RecursionError:
        raise ConfigError(f"{where}: nested more than {MAX_DEPTH} levels deep") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: not valid YAML: {exc}".replace("\n", " ")) from None
    except ConfigError as exc:
        text_ = str(exc)
        raise ConfigError(text_ if text_.startswith(where) else f"{where}: {text_}") from None
    finally:
        loader.dispose()


def read_yaml_file(path: str | os.PathLike[str]) -> Any:
    """Read and parse a YAML file; a missing, unreadable, oversized or non-text file is a
    ConfigError naming it."""
    p = Path(path)
    try:
        if not p.exists():
            raise ConfigError(f"config file not found: {str(p)!r}")
        if not p.is_file():
            raise ConfigError(f"{p}: not a regular file")
        if p.stat().st_size > MAX_BYTES:
            raise ConfigError(
                f"{p}: {p.stat().st_size} bytes, expected a config of at most {MAX_BYTES}"
            )
        raw = p.read_bytes()
    except OSError as exc:  # permission denied, a symlink loop, a name too long, ...
        raise ConfigError(f"{p}: cannot be read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{p}: not UTF-8 text (byte {exc.start} is {raw[exc.start]:#04x}); a config is "
            "a YAML text file"
        ) from None
    if "\x00" in text:
        raise ConfigError(f"{p}: holds NUL bytes; a config is a YAML text file")
    return read_yaml(text, str(p))


def read_mapping_file(
    path: str | os.PathLike[str], overrides: Sequence[str] = ()
) -> dict[str, Any]:
    """A config file as its raw mapping of sections, with ``key.path=value`` overrides
    (``apply_override``) applied."""
    p = Path(path)
    data = read_yaml_file(p)
    if not isinstance(data, dict):
        raise ConfigError(f"{p}: got {type(data).__name__}, expected a mapping of sections")
    for item in overrides:
        apply_override(data, item)
    return data


def apply_override(data: dict[str, Any], assignment: str) -> None:
    """Apply ``key.path=value`` (value in YAML) to a raw config mapping, in place."""
    key, sep, text = assignment.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"--set: got {assignment!r}, expected key.path=value")
    value = read_yaml(text, f"--set {key}")
    set_key(data, key.strip(), value)


def set_key(data: dict[str, Any], key: str, value: Any) -> None:
    """Set the dotted ``key`` of a raw config mapping to ``value``, making sections as needed."""
    parts = key.split(".")
    node: Any = data
    for i, part in enumerate(parts[:-1]):
        child = node.get(part) if isinstance(node, dict) else None
        if child is None:
            child = node[part] = {}
        if not isinstance(child, dict):
            raise ConfigError(f"--set: {'.'.join(parts[: i + 1])} is not a section")
        node = child
    node[parts[-1]] = value
