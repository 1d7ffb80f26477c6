"""The generated reference pages are committed with their content, and up to date."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.fixture(scope="module")
def gen_pages():
    spec = importlib.util.spec_from_file_location("gen_pages_committed", DOCS / "gen_pages.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_committed_pages_hold_the_generated_content(gen_pages):
    stale = gen_pages.write_pages(str(DOCS), check=True)
    assert stale == [], f"run `make pages` (python docs/gen_pages.py): {stale} are out of date"
    for src in gen_pages.GENERATED:
        text = (DOCS / src).read_text(encoding="utf-8")
        assert text.count(gen_pages.END) == 1 and len(text.split(gen_pages.END)[0]) > 2000


def test_a_stale_page_is_found_and_rewritten(gen_pages, tmp_path):
    (tmp_path / "api.md").write_text((DOCS / "api.md").read_text("utf-8"), encoding="utf-8")
    for src in gen_pages.GENERATED:
        text = (DOCS / src).read_text(encoding="utf-8")
        marker = gen_pages.GENERATED[src]
        head, rest = text.split(marker, 1)
        body, tail = rest.split(gen_pages.END, 1)
        (tmp_path / src).write_text(head + marker + body.replace("|", "!", 3) + gen_pages.END
                                    + tail, encoding="utf-8")
    assert sorted(gen_pages.write_pages(str(tmp_path), check=True)) == sorted(gen_pages.GENERATED)
    assert sorted(gen_pages.write_pages(str(tmp_path))) == sorted(gen_pages.GENERATED)
    for src in gen_pages.GENERATED:  # rewritten exactly as committed
        assert (tmp_path / src).read_text(encoding="utf-8") == (DOCS / src).read_text("utf-8")
    assert gen_pages.write_pages(str(tmp_path), check=True) == []


def test_no_reference_to_the_notes_outside_the_repository():
    root = DOCS.parent
    files = [root / "README.md", *DOCS.rglob("*.md"), *(root / "src").rglob("*.py"),
             *(root / "tests").rglob("*.py"), *(root / "benchmarks").glob("*.py")]
    found = [f"{p.relative_to(root)}" for p in files
             if p.name != "test_generated_pages.py" and "math.md" in p.read_text("utf-8")]
    assert found == [], "cite docs/theory.md's sections instead"


def test_the_api_page_reads_in_the_repository_and_renders_on_the_site(gen_pages, tmp_path):
    api = gen_pages.gen_api()
    text = (DOCS / "api.md").read_text(encoding="utf-8")
    directives = api._DIRECTIVE.findall(text)
    assert len(directives) > 50 and text.count(api.BEGIN) == text.count(api.END) == len(
        directives)  # one generated block after each directive
    assert "\n::: " not in text  # no bare directive, which the repository would show as text
    assert "| `write_view` | function | Write the interactive view of ``result`` to the HTML " \
           "file ``out``. |" in text
    site = api.site_api(text)
    assert api.BEGIN not in site and "<!-- :::" not in site
    assert site.count("\n::: coopgvf") == len(directives)
    assert "::: coopgvf.outputs.view\n    options:\n" in site
    # a stale block (a summary changed by hand) and a missing one are found and written anew
    stale = text.replace("| `write_view` | function | Write", "| `write_view` | function | W", 1)
    stale = api._BLOCK.sub("", stale, count=3)
    (tmp_path / "api.md").write_text(stale, encoding="utf-8")
    for src in gen_pages.GENERATED:
        (tmp_path / src).write_text((DOCS / src).read_text("utf-8"), encoding="utf-8")
    assert gen_pages.write_pages(str(tmp_path), check=True) == ["api.md"]
    assert gen_pages.write_pages(str(tmp_path)) == ["api.md"]
    assert (tmp_path / "api.md").read_text(encoding="utf-8") == text
