"""The package's layers: every import of tmps/ and scenes/ (at the top of a module or inside a
function) goes to the importer's own layer or one below it, never back up. Read from the source
with ast, so that a lazy import inside a function counts as much as one at the top."""
import ast
from pathlib import Path

from conftest import ROOT

# lowest first; a module belongs to the layer of the longest name here that it starts with
LAYERS = (
    ("foundations", ("tmps", "tmps.errors", "tmps.kinds", "tmps.timers", "tmps.rows", "tmps.runtime", "tmps.faults",
                     "tmps.catalogue", "tmps.weights")),
    ("geometry and shapes", ("tmps.geometry", "tmps.shapes")),
    ("particles and files", ("tmps.state", "tmps.neighbours", "tmps.output.files")),
    ("contact", ("tmps.contact",)),
    ("effects", ("tmps.effects",)),
    ("solver", ("tmps.solver",)),
    ("scene", ("tmps.scene",)),
    ("probes and outputs", ("tmps.probes", "tmps.output", "tmps.render", "tmps.diagnostics", "tmps.simulation")),
    ("flume", ("tmps.flume",)),
    ("runner", ("tmps.runner",)),
    ("front", ("tmps.api", "tmps.cli", "tmps.__main__", "tmps.tools", "tmps.scenes")),
)


def layer_of(module: str) -> int:
    best, rank = "", None
    for k, (_, names) in enumerate(LAYERS):
        for name in names:
            if (module == name or module.startswith(name + ".")) and len(name) > len(best):
                best, rank = name, k
    assert rank is not None, f"{module} is in no layer: add it to LAYERS"
    return rank


def modules() -> dict:
    """Module name -> source file, for tmps/ and scenes/ (installed as tmps.scenes)."""
    out = {}
    for path in sorted((ROOT / "tmps").rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        out[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    for path in sorted((ROOT / "scenes").glob("*.py")):
        out["tmps.scenes" + ("" if path.stem == "__init__" else "." + path.stem)] = path
    return out


def imports_of(path: Path, known: dict) -> set:
    """The tmps modules a file imports (``from tmps import faults`` is the module tmps.faults)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names if alias.name.split(".")[0] == "tmps")
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "tmps" and not node.level:
            for alias in node.names:
                sub = f"{node.module}.{alias.name}"
                found.add(sub if sub in known else node.module)
    return found


def test_no_import_climbs_back_up():
    known = modules()
    climbs = []
    for module, path in known.items():
        if module == "tmps":  # the package's front door: light at import (its version), its API loaded on first use
            continue
        for target in imports_of(path, known):
            if layer_of(target) > layer_of(module):
                climbs.append(f"{module} ({LAYERS[layer_of(module)][0]}) imports {target} ({LAYERS[layer_of(target)][0]})")
    assert not climbs, "\n".join(climbs)


def test_the_check_sees_a_climbing_import(tmp_path):
    """The check itself: an effect that imports the probes, as the bodies once did, is caught."""
    path = tmp_path / "climbing.py"
    path.write_text("def f():\n    from tmps.probes import Probe\n")
    targets = imports_of(path, modules())
    assert targets == {"tmps.probes"} and layer_of("tmps.probes") > layer_of("tmps.effects.bodies")
