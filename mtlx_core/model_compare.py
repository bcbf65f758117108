"""Structural comparison of two model trees: what ``Element.__eq__`` and the round-trip checks ask.

``model.py`` imports this module (``Element.__eq__`` is ``first_difference(...) is None``, and ``first_difference``
is importable from ``model`` as before), so the model classes are imported inside the functions that use them,
when the model module is complete.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .model import Comment, Element


def first_difference(a: Element | Comment, b: Element | Comment) -> str | None:
    """Describe the first structural difference between two trees, or None when they are equal.

    Equality covers tags, attributes (values and order), namespace declarations, text, and children in
    order, comments included. Source lines and whitespace are not part of a document's meaning.
    """
    from .model import Comment, Document  # model.py imports this module: a module-level import would be circular

    if isinstance(a, Document) and isinstance(b, Document) and (a.prolog, a.epilog) != (b.prolog, b.epilog):
        return "comments outside the <materialx> element differ"
    stack = [(a, b)]
    while stack:
        x, y = stack.pop()
        if isinstance(x, Comment) or isinstance(y, Comment):
            if x != y:
                return f"comment differs near {_where(x)}: {_short(x)} vs {_short(y)}"
            continue
        if x.tag != y.tag:
            return f"{_where(x)}: tag {x.tag!r} vs {y.tag!r}"
        if list(x.attrs.items()) != list(y.attrs.items()):
            return f"{_where(x)}: attributes {_attr_diff(x.attrs, y.attrs)}"
        if x.nsdecls != y.nsdecls:
            return f"{_where(x)}: namespace declarations {x.nsdecls} vs {y.nsdecls}"
        if (x.text or None) != (y.text or None):
            return f"{_where(x)}: text {x.text!r} vs {y.text!r}"
        if len(x.children) != len(y.children):
            return f"{_where(x)}: {len(x.children)} children vs {len(y.children)}"
        stack.extend(reversed(list(zip(x.children, y.children, strict=True))))
    return None


def _where(el: Element | Comment) -> str:
    from .model import Comment

    if isinstance(el, Comment):
        return el.parent.name_path if el.parent is not None else "<comment>"
    return el.name_path or el.tag


def _short(el: Element | Comment) -> str:
    from .model import Comment

    return repr(el.text[:40]) if isinstance(el, Comment) else f"<{el.tag}>"


def _attr_diff(a: dict[str, str], b: dict[str, str]) -> str:
    for key in dict.fromkeys([*a, *b]):
        if a.get(key) != b.get(key):
            return f"{key}={a.get(key)!r} vs {b.get(key)!r}"
    return f"order {list(a)} vs {list(b)}"
