"""The import-linter contracts of pyproject.toml (the package's layers, the engine's layers, and no
import cycles) hold, and they refuse an import against them (so the check can fail)."""

from __future__ import annotations

import copy
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

grimp = pytest.importorskip("grimp")
layers_module = pytest.importorskip("importlinter.contracts.layers")
acyclic_module = pytest.importorskip("importlinter.contracts.acyclic_siblings")
pytest.importorskip("importlinter.configuration").configure()  # as lint-imports does

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
CONFIG = PYPROJECT["tool"]["importlinter"]


def _contract(contract_id: str):
    (options,) = [c for c in CONFIG["contracts"] if c["id"] == contract_id]
    cls = {"layers": layers_module.LayersContract,
           "acyclic_siblings": acyclic_module.AcyclicSiblingsContract}[options["type"]]
    # as import-linter's TOML reader gives them: booleans as text
    raw = {k: str(v) if isinstance(v, bool) else v
           for k, v in options.items() if k not in ("id", "name", "type")}
    return cls(name=options["name"], session_options={"root_packages": ["coopgvf"]},
               contract_options=raw)


@pytest.fixture(scope="module")
def graph():
    return grimp.build_graph("coopgvf", exclude_type_checking_imports=True, cache_dir=None)


@pytest.mark.slow  # a subprocess (make test-fast runs lint-imports itself)
def test_lint_imports_passes():
    """``lint-imports`` (what ``make test`` runs) keeps every contract."""
    out = subprocess.run([str(Path(sys.executable).with_name("lint-imports")), "--no-cache"],
                         cwd=ROOT, capture_output=True, text=True, check=False)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Contracts: 3 kept, 0 broken." in out.stdout


@pytest.mark.parametrize(("contract_id", "importer", "imported"), [
    ("layers", "coopgvf.errors", "coopgvf.cli"),  # the base imports the CLI
    ("layers", "coopgvf.model.field", "coopgvf.engine.simulate"),  # the model imports the engine
    ("layers", "coopgvf.engine.simulate", "coopgvf.outputs.run_data"),  # engine -> outputs
    ("layers", "coopgvf.engine.communication.run", "coopgvf.scenario.scenario"),  # -> configuration
    ("layers", "coopgvf.engine.jsbsim_flight", "coopgvf.scenario"),  # the flight takes a Scenario
    ("layers", "coopgvf.scenario.runner", "coopgvf.studies.sweep"),  # configuration runs a study
    ("layers", "coopgvf.studies.sweep.run", "coopgvf.flight.fly"),  # independent commands
    ("engine", "coopgvf.engine.communication.run", "coopgvf.engine.simulate"),  # two entry points
])
def test_an_upward_import_breaks_the_layers(graph, contract_id, importer, imported):
    contract = _contract(contract_id)
    assert contract.check(copy.deepcopy(graph), verbose=False).kept
    bad = copy.deepcopy(graph)
    bad.add_import(importer=importer, imported=imported, line_number=1, line_contents="import")
    assert not contract.check(bad, verbose=False).kept


@pytest.mark.parametrize(("importer", "imported"), [
    ("coopgvf.engine.simulate", "coopgvf.scenario.runner"),  # up the layers, hence a cycle
    ("coopgvf.scenario.base", "coopgvf.scenario.loader"),  # inside a package
    ("coopgvf.model.paths", "coopgvf.model.field"),  # two modules of one layer
])
def test_an_import_cycle_breaks_the_acyclic_contract(graph, importer, imported):
    contract = _contract("acyclic")
    assert contract.check(copy.deepcopy(graph), verbose=False).kept
    bad = copy.deepcopy(graph)
    bad.add_import(importer=importer, imported=imported, line_number=1, line_contents="import")
    assert not contract.check(bad, verbose=False).kept


def test_every_folder_of_the_package_is_a_layer(graph):
    """``exhaustive`` with no exceptions: each top-level entry of the package (a layer folder, the
    CLI, the exceptions) is one layer of the contract, and a new one must be given a layer."""
    contract = _contract("layers")
    bad = copy.deepcopy(graph)
    bad.add_module("coopgvf.newcomer")
    assert not contract.check(bad, verbose=False).kept
    placed = {m.strip() for layer in contract.contract_options["layers"]
              for m in layer.replace("|", ":").split(":")}
    top = {m.removeprefix("coopgvf.") for m in graph.find_children("coopgvf")}
    assert top == placed
    layers = next(c for c in CONFIG["contracts"] if c["id"] == "layers")
    assert "exhaustive_ignores" not in layers and "ignore_imports" not in layers


def _cycles(adjacency: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for root in sorted(adjacency):
        if root in index:
            continue
        work = [(root, iter(sorted(adjacency[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            for w in children:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(adjacency[w]))))
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            else:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    component = []
                    while True:
                        w = stack.pop()
                        on_stack.discard(w)
                        component.append(w)
                        if w == v:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
    return found


def _adjacency(graph) -> dict[str, set[str]]:
    ignored = {tuple(part.strip() for part in line.split("->"))
               for line in _contract("acyclic").contract_options.get("ignore_imports", [])}
    return {m: {i for i in graph.find_modules_directly_imported_by(m) if (m, i) not in ignored}
            for m in graph.modules}


def test_no_module_imports_itself_through_others(graph):
    """No cycle between any modules, a package and its own modules included (which
    ``acyclic_siblings`` does not look at: ``coopgvf.studies.portraits`` <-> ``portraits.cli`` was
    one)."""
    assert _cycles(_adjacency(graph)) == []
    bad = copy.deepcopy(graph)
    bad.add_import(importer="coopgvf.scenario.base", imported="coopgvf.scenario",
                   line_number=1, line_contents="import")
    (cycle,) = _cycles(_adjacency(bad))
    assert {"coopgvf.scenario", "coopgvf.scenario.base"} <= set(cycle)
