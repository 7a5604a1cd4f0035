"""Reading a scene file at bounded cost: a size limit, UTF-8 only, and YAML whose nodes are counted
as they are read (an alias counts every node it repeats) with YAML 1.2 floats, no key given twice
in a mapping, and one-line errors.
The scene package turns what this returns into a validated Scene.
"""
from __future__ import annotations

import os
import re
import stat
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.events import AliasEvent
from yaml.nodes import MappingNode, ScalarNode, SequenceNode
from yaml.parser import Parser
from yaml.reader import Reader
from yaml.resolver import Resolver
from yaml.scanner import Scanner

from .. import limits


class SceneError(ValueError):
    """A scene file or dict is malformed; the message starts with the offending key path."""


def clip(text: Any, n: int) -> str:
    """``text`` on one line, at most ``n`` characters."""
    s = " ".join(str(text).split())
    return s if len(s) <= n else s[: n - 3] + "..."


# ---- reading the file: bounded size, UTF-8 only -------------------------------------------------

def read_text(path: Path) -> str:
    """The file's text. Refuses what is not a regular file before opening it (a device reads
    forever, a FIFO blocks the open), anything over MAX_SCENE_BYTES, and text that is not UTF-8."""
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            kind = "a directory" if path.is_dir() else "not a regular file (a device, pipe or socket?)"
            raise SceneError(f"{kind}: a scene must be a YAML file")
        # O_NONBLOCK: should the path become a FIFO after the check, the open does not block
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as f:
            st = os.fstat(f.fileno())
            if not stat.S_ISREG(st.st_mode):
                raise SceneError("not a regular file: a scene must be a YAML file")
            if st.st_size > limits.MAX_SCENE_BYTES:
                raise SceneError(f"{st.st_size:,} bytes, more than the {limits.MAX_SCENE_BYTES:,} a "
                                 f"scene file may have")
            data = f.read(limits.MAX_SCENE_BYTES + 1)  # bounded even if the file grows meanwhile
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        if isinstance(exc, SceneError):
            raise
        raise SceneError(f"cannot read scene file ({getattr(exc, 'strerror', None) or exc})") from None
    if len(data) > limits.MAX_SCENE_BYTES:
        raise SceneError(f"more than the {limits.MAX_SCENE_BYTES:,} bytes a scene file may have")
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise SceneError("UTF-16/UTF-32 text (it starts with a byte-order mark): save it as UTF-8")
    nul = data.find(b"\0")
    if nul >= 0:
        raise SceneError(f"not a text file: NUL byte at offset {nul} (binary, or UTF-16/32 without "
                         "a byte-order mark?); a scene must be UTF-8 YAML")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise SceneError(f"not UTF-8 text: byte 0x{data[exc.start]:02x} at line {line} (offset "
                         f"{exc.start}) is not valid UTF-8; save the file as UTF-8") from None


# ---- YAML: floats as YAML 1.2 spells them, a node budget, one-line errors ----------------------

class _Resolver(Resolver):
    """PyYAML's resolver with YAML 1.2 floats: YAML 1.1 reads ``1e5``, ``1.0e5`` and ``.5e2`` as
    strings, so a number would be accepted or refused depending on how its exponent is spelled.
    With these resolved as numbers, every string in a number's place is refused."""


_FLOAT_TAG = "tag:yaml.org,2002:float"
_FLOAT = re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*\.[0-9_]*|\.[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)?
                    |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
                    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+\.[0-9_]*
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X)
_Resolver.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in rules if tag != _FLOAT_TAG]
    for first, rules in Resolver.yaml_implicit_resolvers.items()}
for _first in "-+.0123456789":  # first: it must win over the int rule (which never matches a '.' or 'e')
    _Resolver.yaml_implicit_resolvers.setdefault(_first, []).insert(0, (_FLOAT_TAG, _FLOAT))


class _BudgetComposer(Composer):
    """Counts nodes as they are composed, an alias counting as the whole subtree it repeats, and
    refuses past MAX_SCENE_NODES or deeper than MAX_SCENE_DEPTH: an alias bomb or a huge list
    stops after a bounded amount of work, before it is built or traversed."""

    def __init__(self):
        super().__init__()
        self._nodes = 0
        self._depth = 0
        self._sizes = {}  # anchor -> nodes in its subtree, once composed

    def compose_node(self, parent, index):
        event = self.peek_event()
        line = event.start_mark.line + 1 if event.start_mark else 0
        if isinstance(event, AliasEvent):
            if event.anchor in self.anchors and event.anchor not in self._sizes:
                raise SceneError(f"alias *{clip(event.anchor, 40)} at line {line} is used inside its "
                                 "own anchor (a recursive structure)")
            self._spend(self._sizes.get(event.anchor, 0), line)
            return super().compose_node(parent, index)
        if self._depth >= limits.MAX_SCENE_DEPTH:
            raise SceneError(f"nested deeper than {limits.MAX_SCENE_DEPTH} levels at line {line}")
        self._spend(1, line)
        start = self._nodes
        self._depth += 1
        node = super().compose_node(parent, index)
        self._depth -= 1
        if getattr(event, "anchor", None) is not None:
            self._sizes[event.anchor] = self._nodes - start
        return node

    def _spend(self, nodes: int, line: int):
        self._nodes += nodes
        if self._nodes > limits.MAX_SCENE_NODES:
            raise SceneError(f"more than {limits.MAX_SCENE_NODES:,} YAML nodes by line {line} "
                             "(an alias counts every node it repeats)")


_MERGE_TAG = "tag:yaml.org,2002:merge"


class _UniqueKeyConstructor(SafeConstructor):
    """SafeConstructor refusing a key given twice in one mapping (PyYAML keeps the last silently,
    so a repeated key would replace a value unseen), naming the key path and the line. Keys merged
    in with ``<<`` may be overridden, as YAML intends; the merged mappings' own keys are checked."""

    def __init__(self):
        super().__init__()
        self._root = None  # the document's node: where key paths start
        self._checked = set()  # ids of the mappings checked already

    def construct_document(self, node):
        self._root = node
        return super().construct_document(node)

    def construct_mapping(self, node, deep=False):
        if isinstance(node, MappingNode):
            self._refuse_duplicate_keys(node)
        return super().construct_mapping(node, deep=deep)

    def _refuse_duplicate_keys(self, node: MappingNode):
        if id(node) in self._checked:  # merged again through another alias: once is enough
            return
        self._checked.add(id(node))
        first: dict = {}
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                merged = value_node.value if isinstance(value_node, SequenceNode) else [value_node]
                for m in merged:
                    if isinstance(m, MappingNode):
                        self._refuse_duplicate_keys(m)
                continue
            if not isinstance(key_node, ScalarNode):
                continue  # a mapping or list as a key: SafeConstructor refuses it (unhashable)
            key = self.construct_object(key_node)
            line = key_node.start_mark.line + 1
            try:
                if key not in first:
                    first[key] = line
                    continue
            except TypeError:  # unhashable: SafeConstructor says so
                continue
            where = _key_path(self._root, node)
            path = f"{clip(f'{where}.' if where else '', 120)}{clip(key_node.value, 60)}: " if where is not None else ""
            raise SceneError(f"{path}duplicate key {clip(repr(key), 60)} at line {line} "
                             f"(first at line {first[key]})")


def _key_path(root, target) -> str | None:
    """The key path from ``root`` to the node ``target`` ('' for the root itself; None where it
    is reached through no chain of scalar keys and list items)."""
    stack, seen = [(root, "")], set()
    while stack:
        node, path = stack.pop()
        if node is target:
            return path
        if node is None or id(node) in seen:
            continue
        seen.add(id(node))
        if isinstance(node, MappingNode):
            stack.extend((v, f"{path}.{k.value}" if path else str(k.value))
                         for k, v in node.value if isinstance(k, ScalarNode))
        elif isinstance(node, SequenceNode):
            stack.extend((v, f"{path}[{i}]") for i, v in enumerate(node.value))
    return None


class PyLoader(_BudgetComposer, Reader, Scanner, Parser, _UniqueKeyConstructor, _Resolver):
    def __init__(self, text: str):
        Reader.__init__(self, text)
        Scanner.__init__(self)
        Parser.__init__(self)
        _BudgetComposer.__init__(self)
        _UniqueKeyConstructor.__init__(self)
        _Resolver.__init__(self)


try:  # libyaml's scanner and parser (C) under the same composer: several times faster
    from yaml.cyaml import CParser

    class CLoader(_BudgetComposer, CParser, _UniqueKeyConstructor, _Resolver):
        def __init__(self, text: str):
            CParser.__init__(self, text)
            _BudgetComposer.__init__(self)
            _UniqueKeyConstructor.__init__(self)
            _Resolver.__init__(self)
    Loader = CLoader
except ImportError:  # PyYAML built without libyaml
    Loader = PyLoader


def load_yaml(text: str, loader_class=None) -> Any:
    try:
        loader = (loader_class or Loader)(text)  # the pure-Python reader already checks the characters here
        try:
            node = loader.get_single_node()
            raw = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark else ""
        what = ", ".join(x for x in (exc.context, exc.problem) if x) or "unreadable"  # PyYAML's order
        raise SceneError(f"not valid YAML{where}: {clip(what, 160)}") from None
    except yaml.YAMLError as exc:
        raise SceneError(f"not valid YAML: {clip(exc, 160)}") from None
    except RecursionError:  # the pure-Python parser recurses per level; the depth limit is lower
        raise SceneError("not valid YAML: nested too deeply") from None
    except SceneError:
        raise
    except (ValueError, TypeError, OverflowError) as exc:  # a tagged or implicit value Python refuses
        raise SceneError(f"not valid YAML: cannot read a value ({clip(exc, 120)})") from None
    return {} if raw is None else raw
