"""A thin walker over :mod:`xml.etree.ElementTree` that knows where it is.

Every :class:`Node` carries its element path (``cables/cable_set[original]/cable_ideal[3]``:
repeated elements numbered from 1 among their same-named siblings, a ``cable_set`` by its id)
so that every error names the file and the element, as DESIGN.md asks of bad input.
"""

from __future__ import annotations

import hashlib
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cdpr_sym.errors import InputError


@dataclass(frozen=True)
class Source:
    """A file read for an import: its path, bytes and SHA-256."""

    path: Path
    data: bytes

    @property
    def sha256(self) -> str:
        """SHA-256 of the file's bytes (hex)."""
        return hashlib.sha256(self.data).hexdigest()


def read_source(path: str | Path) -> Source:
    """Read a file, or raise an InputError naming it."""
    p = Path(path)
    if not p.is_file():
        raise InputError(f"{p}: no such file")
    try:
        return Source(p, p.read_bytes())
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror}") from None


def parse(source: Source) -> Node:
    """Parse the XML of ``source`` and return its root node."""
    try:
        root = ET.fromstring(source.data)
    except ET.ParseError as exc:
        line, col = exc.position
        raise InputError(
            f"{source.path}: not well-formed XML (line {line}, column {col})"
        ) from None
    return Node(root, root.tag, str(source.path))


@dataclass(frozen=True)
class Node:
    """An XML element with its path and the name of its file."""

    elem: ET.Element
    path: str
    source: str

    @property
    def tag(self) -> str:
        """The element's name."""
        return self.elem.tag

    def fail(self, message: str, attribute: str | None = None) -> InputError:
        """An InputError naming the file, this element (or its ``attribute``) and ``message``."""
        where = self.path if attribute is None else f"{self.path}/@{attribute}"
        return InputError(f"{self.source}: {where}: {message}")

    def _sub(self, elem: ET.Element, index: int | None) -> Node:
        label = elem.tag if index is None else f"{elem.tag}[{index}]"
        return Node(elem, f"{self.path}/{label}", self.source)

    def children(self, tag: str | None = None) -> list[Node]:
        """Child elements (named ``tag``, or all), numbered among same-named siblings."""
        counts: dict[str, int] = {}
        totals: dict[str, int] = {}
        for e in self.elem:
            if isinstance(e.tag, str):
                totals[e.tag] = totals.get(e.tag, 0) + 1
        out = []
        for e in self.elem:
            if not isinstance(e.tag, str) or (tag is not None and e.tag != tag):
                continue
            counts[e.tag] = counts.get(e.tag, 0) + 1
            out.append(self._sub(e, counts[e.tag] if totals[e.tag] > 1 else None))
        return out

    def child(self, tag: str) -> Node:
        """The one child element named ``tag``."""
        found = self.optional(tag)
        if found is None:
            raise self.fail(f"missing element <{tag}>")
        return found

    def optional(self, tag: str) -> Node | None:
        """The child element named ``tag`` if there is one (more than one is an error)."""
        found = self.children(tag)
        if len(found) > 1:
            raise self.fail(f"expected one <{tag}> element, got {len(found)}")
        return found[0] if found else None

    def allow_only(self, allowed: set[str], why: str = "") -> None:
        """Refuse child elements whose names are not in ``allowed``."""
        for node in self.children():
            if node.tag not in allowed:
                raise node.fail(f"unsupported element <{node.tag}>" + (f" ({why})" if why else ""))

    def text(self) -> str:
        """The element's text, stripped (empty text is an error)."""
        text = (self.elem.text or "").strip()
        if not text:
            raise self.fail("empty element, expected a value")
        return text

    def number(self) -> float:
        """The element's text as a finite number."""
        return _number(self.text(), self.fail)

    def vector(self, n: int) -> np.ndarray:
        """The element's text as ``n`` whitespace-separated finite numbers."""
        return _vector(self.text(), n, self.fail)

    def attr(self, name: str, default: str | None = None) -> str:
        """The attribute ``name`` (required unless a ``default`` is given)."""
        value = self.elem.get(name)
        if value is None:
            if default is None:
                raise self.fail("missing attribute", name)
            return default
        return value

    def attr_number(self, name: str, default: float | None = None) -> float:
        """The attribute ``name`` as a finite number."""
        value = self.elem.get(name)
        if value is None:
            if default is None:
                raise self.fail("missing attribute", name)
            return default
        return _number(value, lambda m: self.fail(m, name))

    def attr_vector(self, name: str, n: int) -> np.ndarray:
        """The attribute ``name`` as ``n`` whitespace-separated finite numbers."""
        return _vector(self.attr(name), n, lambda m: self.fail(m, name))


def _number(text: str, fail) -> float:  # noqa: ANN001
    try:
        value = float(text)
    except ValueError:
        raise fail(f"expected a number, got {text.strip()!r}") from None
    if not math.isfinite(value):
        raise fail(f"expected a finite number, got {text.strip()!r}")
    return value


def _vector(text: str, n: int, fail) -> np.ndarray:  # noqa: ANN001
    parts = text.split()
    if len(parts) != n:
        raise fail(f"expected {n} numbers, got {len(parts)} ({text.strip()!r})")
    return np.array([_number(p, fail) for p in parts])


def number_text(value: float) -> str:
    """A float as the shortest text that reads back to the same double."""
    return repr(float(value))


def vector_text(values: np.ndarray) -> str:
    """Numbers separated by spaces, each exact to the last bit."""
    return " ".join(number_text(v) for v in np.ravel(values))
