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
    files += [root / "benchmarks" / "RESULTS.md", *(root / "benchmarks").glob("*.c")]
    outside = [f"{p.relative_to(root)}" for p in files
               if p.name != "test_generated_pages.py" and "shared/bench" in p.read_text("utf-8")]
    assert outside == [], "the C yardstick is benchmarks/limit2d.c"


@pytest.mark.slow  # griffe reads every module: about 4 s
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


def test_the_c_yardstick_is_the_projects_own_and_solves_the_problem(tmp_path):
    import shutil
    import subprocess

    gcc = shutil.which("gcc")
    if gcc is None:
        pytest.skip("no gcc to build benchmarks/limit2d.c")
    exe = tmp_path / "limit2d"
    subprocess.run([gcc, "-O2", "-Wall", "-Werror", "-o", str(exe),
                    str(DOCS.parent / "benchmarks" / "limit2d.c"), "-lm"], check=True)
    out = subprocess.run([str(exe), "6", "3000", "0.01"], capture_output=True, text=True,
                         check=True, timeout=60).stdout
    fields = dict(f.split("=") for f in out.split())
    assert fields["N"] == "6" and fields["steps"] == "3000"
    # ring-2d with 6 agents after 30 s: on the path and in formation, as coopgvf's runs are
    assert float(fields["max_path_err"]) < 1e-5 and float(fields["max_coord_err"]) < 1e-5
    bad = subprocess.run([str(exe), "1", "1", "1"], capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and bad.stderr.startswith("usage: limit2d N STEPS DT")
