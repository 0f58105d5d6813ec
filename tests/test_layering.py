"""The data flows one way: a lower layer never imports a higher one.

Static check over the source tree (AST imports, including function-local ones).
"""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1] / "spectraltraj"

# rank of each layer; a module may import only layers of lower or equal rank
RANK = {
    "basis": 0,
    "kinematics": 1,
    "interpolation": 2,
    "ocp": 3,
    "periodic": 4,
    "compare": 5,
}
TOP_LEVEL = {"cli"}  # the CLI package (main + one module per sub-command) may import anything


def _layer_of(module: str):
    parts = module.split(".")
    if parts[0] != "spectraltraj" or len(parts) < 2:
        return None
    return parts[1]


def _imports(path: pathlib.Path, root: pathlib.Path = ROOT):
    """Absolute names of every module imported by ``path`` (relative imports resolved)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    package = list(path.relative_to(root.parent).parent.parts)  # e.g. ["spectraltraj", "ocp"]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            yield mod
            for a in node.names:  # `from spectraltraj import ocp` imports a layer too
                yield f"{mod}.{a.name}"


def _violations(layer, path, root=ROOT):
    bad = []
    for mod in _imports(path, root):
        other = _layer_of(mod)
        if other in RANK and RANK[other] > RANK[layer]:
            bad.append(mod)
        elif other in TOP_LEVEL:
            bad.append(mod)
        elif mod.split(".")[0] == "problems" and RANK[layer] < RANK["compare"]:
            bad.append(mod)
    return sorted(set(bad))


def _layer_files():
    for layer in RANK:
        for path in sorted((ROOT / layer).rglob("*.py")):
            yield layer, path


@pytest.mark.parametrize("layer,path", list(_layer_files()), ids=lambda v: str(v).split("spectraltraj/")[-1])
def test_no_upward_imports(layer, path):
    bad = _violations(layer, path)
    assert not bad, f"{path.name} ({layer}) imports higher layers: {bad}"


def test_detector_catches_upward_imports(tmp_path):
    pkg = tmp_path / "spectraltraj" / "basis"
    pkg.mkdir(parents=True)
    f = pkg / "bad.py"
    f.write_text("import numpy\nfrom ..ocp import solve\ndef g():\n    from spectraltraj import periodic\n"
                 "    import problems.slew\nfrom . import chebyshev\n")
    bad = _violations("basis", f, root=tmp_path / "spectraltraj")
    assert bad == ["problems.slew", "spectraltraj.ocp", "spectraltraj.ocp.solve", "spectraltraj.periodic"]


def test_layer_table_covers_every_package():
    packages = {p.name for p in ROOT.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    assert packages == set(RANK) | TOP_LEVEL


def test_no_loose_modules():
    # all code lives in a layer or in the cli package (no spectraltraj/_cli_*.py side modules)
    loose = {p.name for p in ROOT.glob("*.py")} - {"__init__.py", "__main__.py"}
    assert not loose


def test_cli_registry_lists_every_subcommand_module():
    from spectraltraj.cli import _commands

    modules = {p.stem for p in (ROOT / "cli").glob("*.py") if not p.stem.startswith("_")}
    assert {m.__name__.rsplit(".", 1)[-1] for m in _commands()} == modules
