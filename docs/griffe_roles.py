"""A griffe extension: turn the reStructuredText bits of the numpydoc docstrings into Markdown.

The docstrings of coopgvf are numpydoc and use Sphinx roles (``:class:`Formula```,
``:func:`~coopgvf.model.formula.constant```, ``:meth:`Scenario.build_system```). mkdocstrings
renders Markdown, where those roles would show as literal text, so this extension rewrites
each role into an *optional* autorefs cross-reference: a link when the target is rendered
somewhere on the site (the API page), plain code otherwise (private helpers, other
packages). It never produces a broken link, so ``mkdocs build --strict`` cannot fail on a
role, whatever a docstring names.

Two other reStructuredText constructs are translated too: a paragraph ending in ``::``
(a literal block follows; Markdown needs only the indentation) and simple tables (columns
ruled by ``====  ====`` lines), which become Markdown tables. And an untyped numpydoc entry
naming several parameters (``field, transform :``) is split into one entry per parameter,
so that each shows the type of its own annotation.

Names are resolved as Python would see them from the docstring's object (its members, then
its parents' scopes, then absolute paths), so ``:class:`Formula``` inside
:mod:`coopgvf.model.formula` links to ``coopgvf.model.formula.Formula``. A leading ``~`` shows only
the
last component, as in Sphinx. The source files are never modified.

Loaded by mkdocstrings (``extensions: [docs/griffe_roles.py]`` in ``mkdocs.yml``).
"""

from __future__ import annotations

import html
import re
from typing import Any

import griffe

ROLE = re.compile(
    r":(?:py:)?(?P<role>class|func|meth|mod|attr|data|exc|obj|const|term|ref)"
    r":`(?P<tilde>~?)(?P<target>[^`<>]+?)`"
)

#: Roles whose display gets ``()`` appended, as Sphinx does.
CALLABLE_ROLES = frozenset({"func", "meth"})


def _resolve(obj: griffe.Object, target: str) -> str:
    """The full path of ``target`` as seen from ``obj`` (``target`` itself if unknown)."""
    head, _, rest = target.partition(".")
    scope: Any = obj
    while scope is not None:
        try:
            resolved = scope.resolve(head)
        except (griffe.NameResolutionError, AttributeError, KeyError, ValueError):
            scope = scope.parent
            continue
        return f"{resolved}.{rest}" if rest else resolved
    return target


def rewrite(text: str, obj: griffe.Object) -> str:
    """``text`` with every Sphinx role replaced by an optional autorefs cross-reference.

    Examples
    --------
    >>> module = griffe.Module("m")
    >>> rewrite("see :func:`~a.b.f` and :class:`g`", module)  # doctest: +NORMALIZE_WHITESPACE
    'see <autoref identifier="a.b.f" optional><code>f()</code></autoref> and
     <autoref identifier="g" optional><code>g</code></autoref>'
    """

    def replace(match: re.Match[str]) -> str:
        target = match["target"].strip()
        if target.endswith("()"):
            target = target[:-2]
        shown = target.rsplit(".", 1)[-1] if match["tilde"] else target
        if match["role"] in CALLABLE_ROLES:
            shown += "()"
        identifier = _resolve(obj, target) if match["role"] not in ("term", "ref") else target
        return (
            f'<autoref identifier="{html.escape(identifier, quote=True)}" optional>'
            f"<code>{html.escape(shown)}</code></autoref>"
        )

    return ROLE.sub(replace, text)


BORDER = re.compile(r"^\s*=+(?:\s+=+)+\s*$")


def _cells(line: str, starts: list[int]) -> list[str]:
    bounds = [*starts[1:], None]
    return [line[a:b].strip() if a < len(line) else "" for a, b in zip(starts, bounds, strict=True)]


def _escape_pipes(cell: str) -> str:
    """Escape ``|`` outside code spans (inside them the table parser leaves it alone)."""
    parts = re.split(r"(`+[^`]*`+)", cell)
    return "".join(p if p.startswith("`") else p.replace("|", "\\|") for p in parts)


def simple_tables(text: str) -> str:
    r"""Rewrite reStructuredText simple tables (``===`` rules) as Markdown tables.

    Examples
    --------
    >>> print(simple_tables("===  ===\nkey  use\n===  ===\n``t``  time\n===  ==="))
    | key | use |
    | --- | --- |
    | ``t`` | time |
    """
    lines = text.split("\n")
    out: list[str] = []
    i = 0
    while i < len(lines):
        if BORDER.match(lines[i]) and i + 2 < len(lines) and BORDER.match(lines[i + 2]):
            rule = lines[i]
            starts = [m.start() for m in re.finditer(r"=+", rule)]
            end = i + 3
            while end < len(lines) and not BORDER.match(lines[end]):
                end += 1
            if end == len(lines):  # no closing rule: not a table
                out.append(lines[i])
                i += 1
                continue
            indent = rule[: len(rule) - len(rule.lstrip())]
            rows = [_cells(lines[i + 1], starts)]
            rows += [_cells(line, starts) for line in lines[i + 3 : end] if line.strip()]
            out.append(indent + "| " + " | ".join(rows[0]) + " |")
            out.append(indent + "|" + " --- |" * len(starts))
            for row in rows[1:]:
                out.append(indent + "| " + " | ".join(_escape_pipes(c) for c in row) + " |")
            i = end + 1
            continue
        out.append(lines[i])
        i += 1
    return "\n".join(out)


def literal_blocks(text: str) -> str:
    """Drop the ``::`` that introduces a literal block (Markdown needs only the indent)."""
    text = re.sub(r"(?m)^[ \t]*::[ \t]*$\n?", "", text)  # a lone "::" line
    text = re.sub(r"(?m) ::[ \t]*$", "", text)  # "text ::" -> "text"
    return re.sub(r"(?m)(\S)::[ \t]*$", r"\1:", text)  # "text::" -> "text:"


COMBINED = re.compile(r"^(?P<names>\w+(?:\s*,\s*\w+)+)\s*:\s*$")
SECTION = re.compile(r"^(?P<title>[A-Z][A-Za-z ]+)\n-+$", re.M)


def split_combined(text: str) -> str:
    r"""Give each name of an untyped ``a, b :`` parameter entry an entry of its own.

    numpydoc allows ``field, transform :`` for parameters sharing a description; griffe would
    then show the first parameter's annotation for all of them. With one entry each, every
    parameter gets the type of its own annotation. Only the Parameters sections are touched.

    Examples
    --------
    >>> print(split_combined("Parameters\n----------\na, b :\n    Two things."))
    Parameters
    ----------
    a :
        Two things.
    b :
        Two things.
    """
    lines = text.split("\n")
    out: list[str] = []
    section = ""
    i = 0
    while i < len(lines):
        line = lines[i]
        if i + 1 < len(lines) and re.fullmatch(r"-{3,}", lines[i + 1].strip()) and line.strip():
            section = line.strip().lower()
        match = COMBINED.match(line) if section.endswith("parameters") else None
        if match is None:
            out.append(line)
            i += 1
            continue
        j = i + 1
        while j < len(lines) and (lines[j].startswith((" ", "\t")) or not lines[j].strip()):
            if not lines[j].strip() and (j + 1 >= len(lines) or not lines[j + 1].startswith(" ")):
                break
            j += 1
        body = lines[i + 1 : j]
        for name in re.split(r"\s*,\s*", match["names"]):
            out.append(f"{name} :")
            out.extend(body)
        i = j
    return "\n".join(out)


def translate(text: str, obj: griffe.Object) -> str:
    """All the rewrites of this extension, in order."""
    return rewrite(literal_blocks(simple_tables(split_combined(text))), obj)


class SphinxRoles(griffe.Extension):
    """Translate every docstring of a loaded package to Markdown (in memory only)."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        seen: set[int] = set()
        stack: list[griffe.Object] = [pkg]
        while stack:
            obj = stack.pop()
            if id(obj) in seen:
                continue
            seen.add(id(obj))
            if obj.docstring is not None:
                obj.docstring.value = translate(obj.docstring.value, obj)
            for member in obj.members.values():
                if not member.is_alias:
                    stack.append(member)
