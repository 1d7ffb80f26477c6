"""docs/api.md readable in the repository: each module's public names and their summaries.

The site renders the Python API with mkdocstrings from ``::: module`` directives. Read in the
repository those directives are empty, so ``api.md`` holds each directive inside an HTML
comment (which the repository's renderer hides), followed by a generated block: the module's
one-line summary and a table of its public names with theirs::

    <!-- ::: coopgvf.outputs.view
        options:
          heading_level: 4
    -->
    <!-- generated: api -->
    ... the summary and the table ...
    <!-- end of generated api -->

:func:`fill_api` writes the blocks anew (``make pages``, through docs/gen_pages.py);
:func:`site_api` gives the site its Markdown: the directives out of their comments, the
blocks left out, so that mkdocstrings renders the page as before. The docstrings are read by
griffe, statically (what mkdocstrings reads; nothing is imported).

The public names of a module are its ``__all__`` (or, without one, the names it defines and
does not start with ``_``), or the ``members:`` listed by the directive; ``members: false``
lists none. A summary is the first sentence of the docstring.
"""

from __future__ import annotations

import re
from pathlib import Path

__all__ = ["BEGIN", "END", "fill_api", "site_api"]

BEGIN = "<!-- generated: api -->"
END = "<!-- end of generated api -->"
_DIRECTIVE = re.compile(r"<!-- ::: (?P<name>[\w.]+)\n(?P<options>(?:.*\n)*?)-->\n")
_BLOCK = re.compile(re.escape(BEGIN) + r"\n(?:.*\n)*?" + re.escape(END) + r"\n")
_SRC = Path(__file__).resolve().parents[1] / "src"


def _summary(text: str | None) -> str:
    """The first sentence of a docstring, on one line, ready for a table cell."""
    if not text:
        return ""
    para = " ".join(text.strip().split("\n\n", 1)[0].split())
    para = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", para)  # numpydoc roles as code
    match = re.match(r"(.+?[.:;])(\s+[A-Z]|$)", para)
    sentence = match.group(1) if match else para
    return sentence.rstrip(":;").replace("|", "\\|")


def _kind(obj) -> str:
    kind = str(getattr(obj.kind, "value", obj.kind))
    return {"attribute": "constant" if obj.name.isupper() else "attribute"}.get(kind, kind)


def _members(module, options: str) -> list[str]:
    if re.search(r"^\s*members:\s*false\s*$", options, re.M):
        return []
    listed = re.findall(r"^\s*-\s*(\w+)\s*$", options.split("members:", 1)[1], re.M) if (
        "members:" in options) else []
    if listed:
        return listed
    exports = getattr(module, "exports", None)
    if exports:
        return [str(getattr(e, "name", e)) for e in exports]
    return [n for n, o in module.members.items() if not n.startswith("_") and not o.is_alias]


def _lookup(package, module, member: str):
    """The object ``member`` of ``module``; for the package itself, whose names are
    re-exported lazily (``coopgvf._EXPORTS``, which griffe cannot follow), where it is
    defined."""
    if module is package:
        import coopgvf

        where = getattr(coopgvf, "_EXPORTS", {}).get(member)
        if where is not None:
            inner = where.removeprefix("coopgvf").lstrip(".")
            return package[f"{inner}.{member}" if inner else member]
    return module[member]


def _block(package, name: str, options: str) -> str:
    module = package[name.split(".", 1)[1]] if "." in name else package
    lines = [BEGIN, "", f"`{name}`: {_summary(module.docstring and module.docstring.value)}", ""]
    rows = []
    members = _members(module, options)
    if module is package and "members:" not in options:
        import coopgvf

        members = [n for n in coopgvf.__all__ if not n.startswith("_")]
    for member in members:
        try:
            obj = _lookup(package, module, member)
            target = obj.final_target if obj.is_alias else obj
            doc = target.docstring.value if target.docstring else ""
            kind = _kind(target)
        except Exception:  # a name griffe cannot resolve statically: listed without summary
            doc, kind = "", ""
        rows.append(f"| `{member}` | {kind} | {_summary(doc)} |")
    if rows:
        lines += ["| name | kind | summary |", "| --- | --- | --- |", *rows, ""]
    return "\n".join([*lines, END]) + "\n"


def fill_api(markdown: str) -> str:
    """``api.md`` with each directive's generated block anew (inserted after it if missing)."""
    import griffe

    package = griffe.load("coopgvf", search_paths=[str(_SRC)], allow_inspection=False)
    out, pos = [], 0
    for match in _DIRECTIVE.finditer(markdown):
        out.append(markdown[pos : match.end()])
        pos = match.end()
        old = _BLOCK.match(markdown, pos)
        if old is not None:
            pos = old.end()
        out.append(_block(package, match["name"], match["options"]))
    out.append(markdown[pos:])
    return "".join(out)


def site_api(markdown: str) -> str:
    """The Markdown the site renders: directives out of their comments, no generated blocks."""
    text = _BLOCK.sub("", markdown)
    return _DIRECTIVE.sub(lambda m: f"::: {m['name']}\n{m['options']}\n", text)
