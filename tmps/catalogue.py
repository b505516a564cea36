"""The packaged scenes: where they are, their names and what each shows. Imports no Taichi.

An installed tmps holds them as the subpackage ``tmps.scenes`` (the project's ``scenes/`` folder,
mapped there by setup.py, also in an editable install). Run from the root of a source checkout,
Python finds ``tmps`` in the current folder ahead of the install's mapping, and the scenes are then
the ``scenes/`` folder beside the package.
"""
import ast
import importlib.util
from pathlib import Path


def _folder() -> Path:
    try:
        spec = importlib.util.find_spec("tmps.scenes")
    except ImportError:
        spec = None
    if spec is not None and spec.origin:
        return Path(spec.origin).resolve().parent
    return Path(__file__).resolve().parent.parent / "scenes"


FOLDER = _folder()


def packaged() -> dict:
    """The packaged scenes: name -> file."""
    return {path.stem: path for path in sorted(FOLDER.glob("*.py")) if not path.name.startswith("_")}


def summary(path) -> str:
    """The first paragraph of a scene file's docstring, on one line, read without importing it."""
    try:
        doc = ast.get_docstring(ast.parse(Path(path).read_text()))
    except (OSError, SyntaxError, ValueError):
        return ""
    return " ".join(doc.split("\n\n")[0].split()) if doc else ""
