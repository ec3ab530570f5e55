"""Dependencies point down: the library packages import nothing of the command layer above them.

Imports are read from the source (module level and inside functions alike), so an import that
only a rarely taken branch makes is caught too.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[2]
PACKAGES = {"sphdem": "sphdem", "adapters": "sphdem.adapters", "couplers": "sphdem.couplers",
            "validation": "sphdem.validation"}
#: the command layer: sub-commands of `sphdem` and the runner behind `sphdem run`
COMMANDS = ("sphdem.cli", "sphdem.runner", "sphdem.crosscheck", "sphdem.bench", "sphdem.benches",
            "sphdem.validation.harness")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    parts[0] = PACKAGES[parts[0]]
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(path: Path) -> set[str]:
    """Every sphdem module ``path`` imports (a name imported from a package counts as its module too)."""
    package = module_name(path).split(".")
    if path.name != "__init__.py":
        package = package[:-1]
    out = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = ".".join(package[:len(package) - node.level + 1] + [node.module or ""]).strip(".") \
                if node.level else node.module
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)
    return {m for m in out if m.split(".")[0] == "sphdem"}


def under(names: set[str], prefixes) -> list[str]:
    return sorted(n for n in names if any(n == p or n.startswith(p + ".") for p in prefixes))


def library_files():
    for folder in ("adapters", "couplers"):
        yield from sorted((ROOT / folder).rglob("*.py"))


def test_the_coupler_reaches_the_fluid_through_its_interface():
    # the fluid solver's own modules are not the coupler's business (only the simulation that
    # builds both names the solver class)
    for path in sorted((ROOT / "couplers").glob("*.py")):
        allowed = {"simulation.py", "case.py"}  # case.py: the case checks derive c0 from [sph]
        if path.name not in allowed:
            assert under(imported(path), ("sphdem.adapters.warp_sph",)) == [], path.name


@pytest.mark.parametrize("path", list(library_files()), ids=lambda p: str(p.relative_to(ROOT)))
def test_engines_and_couplers_import_no_command_nor_validation(path):
    assert under(imported(path), COMMANDS + ("sphdem.validation", "sphdem.case")) == []


def test_the_dem_case_section_imports_no_engine():
    names = imported(ROOT / "adapters" / "dem_case.py")
    assert "sphdem.adapters.dem_engine" in names  # the engines come through the registry
    assert under(names, ("sphdem.adapters.liggghts", "sphdem.adapters.warp_dem")) == []


def test_the_crosscheck_machinery_imports_no_case_and_no_command():
    names = imported(ROOT / "validation" / "crosscheck.py")
    assert "sphdem.validation.metrics" in names
    assert under(names, COMMANDS + ("sphdem.validation.cases",)) == []


@pytest.mark.parametrize("path", sorted((ROOT / "validation" / "cases").glob("dem_*/__init__.py")),
                         ids=lambda p: p.parent.name)
def test_the_crosscheck_cases_import_the_machinery_not_the_command(path):
    names = imported(path)
    assert "sphdem.validation.crosscheck" in names and under(names, COMMANDS) == []
