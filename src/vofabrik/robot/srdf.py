"""SRDF files (MoveIt's semantic robot description): the allowed collisions, read and written.

Read: ``<disable_collisions link1="A" link2="B" reason="..."/>``, and MoveIt 2's
``<disable_default_collisions link="A"/>`` (A against every other link) with
``<enable_collisions link1="A" link2="B"/>`` taking a pair back. Everything else (groups, states,
end effectors) is ignored. Written: the file :func:`srdf_text` makes for ``vofabrik srdf``.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from xml.sax.saxutils import quoteattr

from vofabrik.errors import SrdfError
from vofabrik.robot.allowed import AllowedCollision


def read_srdf(path: Path, links: Iterable[str]) -> tuple[AllowedCollision, ...]:
    """The allowed pairs of the SRDF file ``path`` for a URDF with link names ``links``.

    Raises:
        SrdfError: The file cannot be read, is not XML with a ``<robot>`` root, an element
            lacks a link attribute, or names a link the URDF does not have.
    """
    from lxml import etree

    src = str(path)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise SrdfError(f"cannot read file: {exc.strerror}", source=src) from None
    try:
        root = etree.fromstring(data)
    except etree.XMLSyntaxError as exc:
        raise SrdfError(f"malformed XML: {exc}", source=src) from None
    if root.tag != "robot":
        raise SrdfError(f"root element is <{root.tag}>, expected <robot>", source=src)
    names = set(links)
    ordered = list(dict.fromkeys(links))

    def link(el, attr: str) -> str:
        value = el.get(attr)
        if not value:
            raise SrdfError(
                f"<{el.tag}> on line {el.sourceline} has no {attr}= attribute", source=src
            )
        if value not in names:
            raise SrdfError(
                f"<{el.tag}> on line {el.sourceline} names link {value!r}, which the URDF does "
                f"not have",
                source=src,
                element=value,
            )
        return value

    out: dict[frozenset[str], AllowedCollision] = {}
    enabled: set[frozenset[str]] = set()
    for el in root:
        if not isinstance(el.tag, str):
            continue  # comments
        if el.tag == "disable_collisions":
            a, b = link(el, "link1"), link(el, "link2")
            pair = AllowedCollision(a, b, el.get("reason", ""))
            out.setdefault(pair.key, pair)
        elif el.tag == "disable_default_collisions":
            a = link(el, "link")
            for b in ordered:
                if b != a:
                    pair = AllowedCollision(a, b, "Default")
                    out.setdefault(pair.key, pair)
        elif el.tag == "enable_collisions":
            enabled.add(frozenset((link(el, "link1"), link(el, "link2"))))
    return tuple(p for k, p in out.items() if k not in enabled)


def srdf_text(
    robot: str,
    sections: Iterable[tuple[str, str, Iterable[tuple[str, str]]]],
) -> str:
    """An SRDF with one ``<disable_collisions>`` per pair, by section.

    Args:
        robot: The robot's name.
        sections: ``(reason, comment, pairs)``: each pair gets ``reason=`` and the section
            starts with the comment.
    """
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', f"<robot name={quoteattr(robot)}>"]
    for reason, comment, pairs in sections:
        rows = list(pairs)
        lines.append(f"  <!-- {comment} ({len(rows)}) -->")
        for a, b in rows:
            lines.append(
                f"  <disable_collisions link1={quoteattr(a)} link2={quoteattr(b)} "
                f"reason={quoteattr(reason)}/>"
            )
    lines.append("</robot>")
    return "\n".join(lines) + "\n"
