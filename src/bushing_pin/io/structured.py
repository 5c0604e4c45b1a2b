"""YAML and JSON input files read within bounds: the one loader of every structured file the tool reads.

A YAML file is read as the text of a checked input file (:func:`~bushing_pin.io.read_text_file`:
size checked before anything is read, UTF-8, no NUL) and composed by a ``SafeLoader`` that counts
while it composes, so a hostile file fails fast with one line instead of filling the memory:

* **depth**: at most :data:`MAX_YAML_DEPTH` nested collections (PyYAML's composer recurses);
* **aliases**: at most :data:`MAX_YAML_ALIASES` ``*alias`` references, and the document *as
  expanded* (every alias counted as a copy of what it names) at most :data:`MAX_YAML_NODES` nodes:
  a 400-byte "billion laughs" is refused before anything is constructed or printed;
* **tags**: only the plain types (null, bool, int, float, str, sequence, mapping, merge key); a
  ``!!python/...`` or any other explicit tag is refused; dates stay strings;
* **keys**: mapping keys are scalars (a sequence as a key is refused);
* **integers**: at most :data:`MAX_INT_DIGITS` digits (Python refuses to convert 4300 and more;
  no quantity of the tool needs more than a few);
* floats in any YAML 1.2 notation (``1e-1``, ``5E3``, ``.5``) are numbers (PyYAML follows YAML 1.1,
  where ``1e-1`` is a string).

Every refusal is a :class:`~bushing_pin.errors.MalformedFile` naming the file, the line and at most
:data:`~bushing_pin.errors.EXCERPT_CHARS` characters of the offending value. JSON files
(:func:`load_json_file`) get the same bounds on size, depth and integers.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import yaml

from bushing_pin.errors import InvalidParameter, MalformedFile, excerpt
from bushing_pin.io.paths import PathLike, read_text_file

#: Largest YAML or JSON file read (bytes); the packaged scene is about 2 kB.
MAX_YAML_BYTES = 1_000_000
#: Deepest nesting of collections (a scene needs 3).
MAX_YAML_DEPTH = 32
#: Most ``*alias`` references in one file.
MAX_YAML_ALIASES = 100
#: Most nodes of the document with every alias expanded (a scene has about 100).
MAX_YAML_NODES = 100_000
#: Most digits of an integer (Python's int-str conversion stops at 4300).
MAX_INT_DIGITS = 30

_PLAIN_TAGS = frozenset(
    "tag:yaml.org,2002:" + t for t in ("null", "bool", "int", "float", "str", "seq", "map", "merge")
)


class _Loader(yaml.SafeLoader):
    """SafeLoader with YAML 1.2 floats, no timestamps, and bounds counted while composing."""

    def __init__(self, stream: str, source: str = "<yaml>") -> None:
        super().__init__(stream)
        self.source = source
        self.depth = 0
        self.aliases = 0

    def refuse(self, mark: Any, message: str) -> MalformedFile:
        """A :class:`MalformedFile` naming the source and the line of ``mark`` (a ``yaml.Mark`` or ``None``)."""
        where = f" line {mark.line + 1}:" if mark is not None else ""
        return MalformedFile(f"{self.source}:{where} {message}")

    def compose_node(self, parent: yaml.Node | None, index: int) -> yaml.Node | None:
        if self.check_event(yaml.AliasEvent):
            self.aliases += 1
            if self.aliases > MAX_YAML_ALIASES:
                raise self.refuse(
                    self.peek_event().start_mark, f"more than {MAX_YAML_ALIASES} aliases (*name); at most that many"
                )
            return super().compose_node(parent, index)
        event = self.peek_event()
        if isinstance(event, (yaml.SequenceStartEvent, yaml.MappingStartEvent)):
            if self.depth >= MAX_YAML_DEPTH:
                raise self.refuse(event.start_mark, f"nested too deeply (more than {MAX_YAML_DEPTH} levels)")
            self.depth += 1
            try:
                node = super().compose_node(parent, index)
            finally:
                self.depth -= 1
        else:
            node = super().compose_node(parent, index)
        if node is not None:
            self._check(node)
        return node

    def _check(self, node: yaml.Node) -> None:
        """Plain tags, scalar keys, short integers."""
        if node.tag not in _PLAIN_TAGS:
            tag = node.tag.replace("tag:yaml.org,2002:", "!!")
            raise self.refuse(node.start_mark, f"tag {excerpt(tag)} is not read (plain values only)")
        if isinstance(node, yaml.MappingNode):
            for key, _ in node.value:
                if not isinstance(key, yaml.ScalarNode):
                    raise self.refuse(key.start_mark, "a mapping key must be a plain value, not a list or mapping")
        elif node.tag == "tag:yaml.org,2002:int":
            digits = sum(c.isdigit() for c in node.value)
            if digits > MAX_INT_DIGITS:
                raise self.refuse(
                    node.start_mark,
                    f"integer {excerpt(node.value)} has {digits} digits; at most {MAX_INT_DIGITS} are read",
                )


_Loader.yaml_implicit_resolvers = {
    first: [item for item in resolvers if item[0] != "tag:yaml.org,2002:timestamp"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?$"),
    list("-+0123456789."),
)
for _first in list("-+0123456789."):  # the YAML 1.1 int resolver must not win over "1e3" (it does not match it)
    _Loader.yaml_implicit_resolvers[_first].sort(key=lambda item: item[0] != "tag:yaml.org,2002:int")


def _cut(text: str, limit: int = 120) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _expanded_size(root: yaml.Node, source: str) -> int:
    """Nodes of the document with every alias expanded, counting stops past :data:`MAX_YAML_NODES`."""
    sizes: dict[int, int] = {}
    open_nodes: set[int] = set()

    def size(node: yaml.Node) -> int:
        key = id(node)
        if key in sizes:
            return sizes[key]
        if key in open_nodes:
            raise MalformedFile(f"{source}: line {node.start_mark.line + 1}: an alias refers to itself (recursive)")
        if isinstance(node, yaml.ScalarNode):
            return 1
        open_nodes.add(key)
        children = node.value if isinstance(node, yaml.SequenceNode) else [n for kv in node.value for n in kv]
        total = 1
        for child in children:
            total += size(child)
            if total > MAX_YAML_NODES:
                break
        open_nodes.discard(key)
        sizes[key] = total
        return total

    return size(root)


def compose_yaml(text: str, source: str = "<yaml>") -> yaml.Node | None:
    """The node tree of YAML ``text`` (with lines), within the bounds of the module docstring.

    Args:
        text: the document.
        source: the file name (and role) for messages.

    Returns:
        The root node, ``None`` for an empty document.

    Raises:
        MalformedFile: not YAML, or beyond a bound; naming ``source`` and the line.
    """
    loader = _Loader(text, source)
    try:
        root = loader.get_single_node()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        where = f": line {mark.line + 1}" if mark is not None else ""
        raise MalformedFile(f"{source}{where} is not valid YAML: {_cut(problem)}") from None
    finally:
        loader.dispose()
    if root is not None and _expanded_size(root, source) > MAX_YAML_NODES:
        raise MalformedFile(
            f"{source}: with its aliases expanded the document has more than {MAX_YAML_NODES:,} values "
            "(a 'billion laughs'?); at most that many are read"
        )
    return root


def construct(node: yaml.Node, source: str = "<yaml>") -> Any:
    """Plain Python values (dict, list, str, int, float, bool, None) of a node of :func:`compose_yaml`."""
    loader = _Loader("", source)
    try:
        return loader.construct_object(node, deep=True)
    except (yaml.YAMLError, ValueError, TypeError) as exc:
        mark = getattr(exc, "problem_mark", None) or node.start_mark
        problem = " ".join(str(getattr(exc, "problem", None) or exc).split())
        raise loader.refuse(mark, _cut(problem)) from None
    finally:
        loader.dispose()


def load_yaml_text(text: str, source: str = "<yaml>") -> Any:
    """Plain Python values of YAML ``text``, within the bounds of the module docstring (``None``: empty)."""
    root = compose_yaml(text, source)
    return None if root is None else construct(root, source)


def load_yaml_file(path: PathLike, what: str = "YAML file", max_bytes: int = MAX_YAML_BYTES) -> Any:
    """Plain Python values of a YAML file, size checked before it is read.

    Args:
        path: the file.
        what: its role for messages (``"scene file"``, ``"--fixed-joints"``).
        max_bytes: the largest file read (bytes).

    Raises:
        MalformedFile: see :func:`~bushing_pin.io.read_text_file` and :func:`compose_yaml`.
    """
    return load_yaml_text(read_text_file(path, what, max_bytes), f"{what} {path}")


def load_json_file(path: PathLike, what: str = "JSON file", max_bytes: int = MAX_YAML_BYTES) -> Any:
    """Plain Python values of a JSON file: size, nesting (:data:`MAX_YAML_DEPTH`) and integers bounded.

    ``NaN`` and ``Infinity`` (which JSON does not have) are refused.

    Raises:
        MalformedFile: naming the file, the line and the reason.
    """
    source = f"{what} {path}"
    text = read_text_file(path, what, max_bytes)
    depth = max_depth = 0
    in_string = escaped = False
    for ch in text:  # nesting, before json recurses into it
        if in_string:
            escaped = not escaped and ch == "\\"
            in_string = escaped or ch != '"'
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            max_depth = max(max_depth, depth)
        elif ch in "]}":
            depth -= 1
    if max_depth > MAX_YAML_DEPTH:
        raise MalformedFile(f"{source}: nested too deeply (more than {MAX_YAML_DEPTH} levels)")

    def integer(word: str) -> int:
        if len(word.lstrip("-")) > MAX_INT_DIGITS:
            raise MalformedFile(f"{source}: integer {excerpt(word)} has more than {MAX_INT_DIGITS} digits")
        return int(word)

    def constant(word: str) -> float:
        raise MalformedFile(f"{source}: {word} is not a JSON number")

    try:
        return json.loads(text, parse_int=integer, parse_constant=constant)
    except json.JSONDecodeError as exc:
        raise MalformedFile(f"{source}: line {exc.lineno}: not valid JSON: {_cut(exc.msg)}") from None


def parse_fixed_joints(text: str | None, option: str = "--fixed-joints") -> dict[str, float]:
    """Fixed joint values ``{joint: value}`` (m, rad) from ``J=V,J=V`` or a YAML file holding that mapping.

    Args:
        text: ``"hook_telescope=0.5,turntable=0.1"`` or the path of a YAML file ``{joint: value}``; empty or
            None: no fixed joints.
        option: the option named in error messages.

    Raises:
        InvalidParameter: a part without ``=``, a file that is not a mapping, or a value that is not a finite
            number of magnitude at most 1e6.
    """
    if not text:
        return {}
    target = Path(text)
    if target.is_file():
        data = load_yaml_file(target, option)
        if not isinstance(data, dict):
            raise InvalidParameter(f"{option} {target}: expected a mapping joint: value")
        items = list(data.items())
    else:
        items = []
        for part in text.split(","):
            name, sep, value = part.partition("=")
            if not sep:
                raise InvalidParameter(
                    f"{option}: expected JOINT=VALUE[,JOINT=VALUE] or a YAML file, got {excerpt(part)}"
                )
            items.append((name.strip(), value.strip()))
    out = {}
    for name, value in items:
        try:
            number = float(value)
        except (TypeError, ValueError, OverflowError):
            number = float("nan")
        if not (math.isfinite(number) and abs(number) <= 1e6):
            raise InvalidParameter(
                f"{option}: {excerpt(name)} = {excerpt(value)} is not a number of magnitude <= 1e6 (m or rad)"
            )
        out[str(name)] = number
    return out
