"""The documentation: the site builds strictly, its generated references cover everything,
the examples and the tutorial notebook run, and the code on the pages runs.

Each heavy check runs in a subprocess (mkdocs, the examples, the notebook's kernel), with
``src`` on ``PYTHONPATH`` so that it also works without an installed package, and in a
temporary working directory so that nothing is written into the repository.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import re
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))
NOTEBOOK = ROOT / "notebooks" / "tutorial.ipynb"
EXAMPLE_SECONDS = 30.0


def _env(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(
        p for p in (str(ROOT / "src"), env.get("PYTHONPATH", "")) if p
    )
    env.pop("COOPGVF_OUT", None)
    env.update(extra)
    return env


def _run(args: list[str], cwd: Path, timeout: float, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        args, cwd=cwd, env=_env(**env), capture_output=True, text=True, timeout=timeout,
        stdin=subprocess.DEVNULL,
    )


def _load(name: str):
    """A module of docs/ (the build hook), loaded from its file."""
    spec = importlib.util.spec_from_file_location(f"_docs_{name}", DOCS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def gen_pages():
    return _load("gen_pages")


# ----------------------------------------------------------------------------- the site


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The site, built by ``mkdocs build --strict`` (warnings are errors)."""
    out = tmp_path_factory.mktemp("site")
    proc = _run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", str(out)],
        cwd=ROOT, timeout=300,
    )
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return out


@pytest.mark.docs
def test_site_builds_with_every_page(site):
    for page in ("index.html", "getting-started", "theory", "scenario-reference", "cli", "api",
                 "extending", "conventions", "bad-inputs", "communication", "studies/gain-g"):
        target = site / page if page.endswith(".html") else site / page / "index.html"
        assert target.is_file(), f"{page} missing from the site"


@pytest.mark.docs
def test_generated_pages_are_in_the_site(site, gen_pages):
    reference = (site / "scenario-reference" / "index.html").read_text(encoding="utf-8")
    cli = (site / "cli" / "index.html").read_text(encoding="utf-8")
    for marker in gen_pages.GENERATED.values():
        assert marker not in reference and marker not in cli
    for key in gen_pages.field_keys():
        assert f"<code>{key.split('.', 1)[1]}</code>" in reference, key
    for command in ("run", "scenarios", "show", "validate", "plot"):
        assert f'id="coopgvf-{command}"' in cli


@pytest.mark.docs
def test_api_page_renders_docstrings(site):
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    for anchor in ("coopgvf.model.field.GuidingField", "coopgvf.model.field.inertial_command",
                   "coopgvf.model.paths.AbstractPath", "coopgvf.engine.simulate.simulate",
                   "coopgvf.engine.result.SimulationResult", "coopgvf.scenario.load_scenario"):
        assert f'id="{anchor}"' in api, anchor
    text = re.sub(r"<[^>]+>", "", api)
    # the Sphinx roles and reST tables of the docstrings are translated (docs/griffe_roles.py)
    assert not re.search(r":(class|func|meth|mod|attr|data|exc):`", text)
    assert "=====" not in text


def test_api_page_covers_every_public_module():
    api = (DOCS / "api.md").read_text(encoding="utf-8")
    package = ROOT / "src" / "coopgvf"

    def children(folder: Path, prefix: str) -> set[str]:
        return {prefix + p.stem for p in folder.glob("*.py")} | {
            prefix + p.name for p in folder.iterdir() if (p / "__init__.py").is_file()}

    # the top level (the layer folders, the CLI, the exceptions) and what each layer folder holds
    modules = children(package, "")
    for layer in ("base", "model", "engine", "outputs", "studies", "flight"):
        modules |= children(package / layer, f"{layer}.")
    public = sorted(m for m in modules if not any(part.startswith("_") for part in m.split(".")))
    missing = [m for m in public if f"::: coopgvf.{m}\n" not in api]
    assert not missing, f"docs/api.md documents no ::: coopgvf.<module> for {missing}"


# ----------------------------------------------------------------------------- generators


def test_scenario_reference_covers_every_field(gen_pages):
    import importlib
    import pkgutil

    from pydantic import BaseModel

    import coopgvf.scenario as package

    reachable = gen_pages.all_models()
    defined = []  # every public model of every module of the scenario package
    for info in pkgutil.iter_modules(package.__path__):
        module = importlib.import_module(f"{package.__name__}.{info.name}")
        defined += [
            obj for name, obj in vars(module).items()
            if isinstance(obj, type) and issubclass(obj, BaseModel) and not name.startswith("_")
            and obj.__module__ == module.__name__ and info.name != "base"  # base: the bases
        ]
    assert len(defined) > 20, "the scenario models were not found"
    assert set(defined) <= set(reachable), "models a scenario file cannot reach"
    keys = set(gen_pages.field_keys())
    described = {
        f"{m.__name__}.{f}" for m in reachable for f, info in m.model_fields.items()
        if info.description
    }
    assert keys - set(gen_pages.KEYS) - described == set(), "keys without unit and description"
    assert set(gen_pages.KEYS) - keys == set(), "stale entries in docs/gen_pages.py KEYS"

    text = gen_pages.scenario_reference()
    for model in reachable:
        rows = "\n".join(gen_pages._fields_table(model, []))
        for name in model.model_fields:
            assert f"| `{name}` |" in rows, f"{model.__name__}.{name}"
            assert f"| `{name}` |" in text


def test_scenario_reference_shows_types_defaults_and_units(gen_pages):
    text = gen_pages.scenario_reference()
    assert "| `t_end` | number > 0 | s | **required** |" in text
    assert "| `method` | " in text and '`"DOP853"`' in text
    assert "| `turn_rate` | number or formula in `t` | rad/s | `0.0` |" in text
    assert "### `kind = \"ellipse\"` (2-D only)" in text
    assert "`\"lemniscate\"` or `\"figure-eight\"`" in text


def test_cli_reference_covers_every_argument(gen_pages):
    from coopgvf.cli import build_parser

    parser = build_parser()
    text = gen_pages.cli_reference()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    sections = re.split(r"^## ", text, flags=re.M)
    for name, command in sub.choices.items():
        section = next(s for s in sections if s.startswith(f"`coopgvf {name}`"))
        for action in command._actions:
            if isinstance(action, argparse._HelpAction):
                continue
            label = action.option_strings[0] if action.option_strings else action.metavar
            assert f"`{label}`" in section, f"coopgvf {name}: {label}"
    for (name, dest), _ in gen_pages.FALLBACK_HELP.items():
        action = next(a for a in sub.choices[name]._actions if a.dest == dest)
        assert not action.help, f"remove FALLBACK_HELP[{(name, dest)}]: the parser has help now"


# ----------------------------------------------------------------------------- examples


@pytest.mark.parametrize("script", EXAMPLES, ids=[p.name for p in EXAMPLES])
@pytest.mark.docs
def test_example_runs(script, tmp_path):
    before = sorted(p.name for p in (ROOT / "examples").iterdir())
    out = tmp_path / "out"
    start = time.perf_counter()
    proc = _run([sys.executable, str(script), str(out)], cwd=tmp_path, timeout=120)
    elapsed = time.perf_counter() - start
    assert proc.returncode == 0, f"{script.name} failed:\n{proc.stdout}\n{proc.stderr}"
    assert elapsed < EXAMPLE_SECONDS, f"{script.name} took {elapsed:.1f} s"
    lines = proc.stdout.strip().splitlines()
    assert lines, f"{script.name} printed nothing"
    assert any(out.rglob("*")), f"{script.name} wrote nothing to the directory it was given"
    assert sorted(p.name for p in (ROOT / "examples").iterdir()) == before


def test_every_idea_has_an_example():
    names = {p.name for p in EXAMPLES}
    assert {"custom_path_formulas.py", "spline_waypoints.py", "deforming_frame.py",
            "large_ring.py", "control_loop.py"} <= names


# ----------------------------------------------------------------------------- the notebook


def test_notebook_is_committed_without_outputs():
    nb = json.loads(NOTEBOOK.read_text(encoding="utf-8"))
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert cell["outputs"] == [] and cell["execution_count"] is None
    assert nb["metadata"]["kernelspec"]["name"] == "python3"


_EXECUTE = textwrap.dedent(
    """
    import sys
    import nbclient, nbformat
    nb = nbformat.read(sys.argv[1], as_version=4)
    nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": sys.argv[2]}}).execute()
    errors = [o for c in nb.cells for o in c.get("outputs", []) if o.output_type == "error"]
    print(f"{len(nb.cells)} cells executed, {len(errors)} errors")
    """
)


@pytest.mark.docs
def test_notebook_executes(tmp_path):
    # a kernel spec named python3 that runs this very interpreter, found first on JUPYTER_PATH
    prefix = tmp_path / "kernel"
    proc = _run(
        [sys.executable, "-m", "ipykernel", "install", "--prefix", str(prefix), "--name",
         "python3"], cwd=tmp_path, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    proc = _run(
        [sys.executable, "-c", _EXECUTE, str(NOTEBOOK), str(tmp_path)], cwd=tmp_path,
        timeout=400, JUPYTER_PATH=str(prefix / "share" / "jupyter"),
        JUPYTER_PLATFORM_DIRS="1", JUPYTER_RUNTIME_DIR=str(tmp_path / "runtime"),
        IPYTHONDIR=str(tmp_path / "ipython"),
    )
    assert proc.returncode == 0, f"the notebook failed:\n{proc.stdout}\n{proc.stderr}"
    assert "0 errors" in proc.stdout


# ----------------------------------------------------------------------------- page code


@pytest.mark.parametrize("page", ["getting-started.md", "extending.md"])
@pytest.mark.docs
def test_python_code_on_the_page_runs(page, tmp_path):
    text = (DOCS / page).read_text(encoding="utf-8")
    blocks = re.findall(r"^```python\n(.*?)^```", text, flags=re.M | re.S)
    assert blocks, f"no python code on {page}"
    script = tmp_path / "page.py"
    script.write_text("\n\n".join(blocks), encoding="utf-8")
    proc = _run([sys.executable, str(script)], cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, f"the code of {page} failed:\n{proc.stdout}\n{proc.stderr}"
