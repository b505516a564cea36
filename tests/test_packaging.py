"""The package as a user installs it: the wheel holds every module of the source tree and the
scenes, a scene is found by its name from any folder, and ``--list`` names the packaged scenes."""
import json
import os
import shutil
import subprocess
import sys
import zipfile

from conftest import ROOT, SCENES, run_cli


def source_modules() -> set:
    """The files the wheel must hold under tmps/: every module and data file of the package, and the
    scenes as tmps/scenes."""
    package = {str(p.relative_to(ROOT)) for p in (ROOT / "tmps").rglob("*") if p.suffix in (".py", ".csv")
               and "__pycache__" not in p.parts}
    scenes = {f"tmps/scenes/{p.name}" for p in SCENES.glob("*.py")}
    return package | scenes


def test_the_wheel_holds_every_module_of_the_source_tree_and_the_scenes(tmp_path):
    tree = tmp_path / "tree"  # a copy, so that the build leaves nothing in the checkout
    ignore = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in ("tmps", "scenes"):
        shutil.copytree(ROOT / name, tree / name, ignore=ignore)
    for name in ("pyproject.toml", "setup.py", "README.md", "LICENSE"):
        shutil.copy(ROOT / name, tree / name)
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                           str(tmp_path / "dist"), str(tree)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    (wheel,) = (tmp_path / "dist").glob("tmps-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        held = {name for name in archive.namelist() if name.startswith("tmps/")}
    assert held == source_modules()
    assert "tmps/output/checkpoint.py" in held and "tmps/flume/monitor.py" in held and "tmps/scenes/plunging.py" in held


def test_list_names_each_packaged_scene_on_one_line():
    done = run_cli("--list")
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stdout.splitlines() if line.strip() and not line.startswith("[Taichi]")]
    names = sorted(p.stem for p in SCENES.glob("*.py") if not p.name.startswith("_"))
    assert [line.split()[0] for line in lines] == names
    assert all(len(line.split()) > 3 for line in lines)  # each with what it shows


def test_a_packaged_scene_runs_by_name_from_another_folder(tmp_path):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    done = subprocess.run([sys.executable, "-m", "tmps", "dam_break", "--t-end", "0.002", "--no-video", "--set", "l0=0.02",
                           "--out", "out"], cwd=tmp_path, capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["scene"] == "dam_break" and summary["status"] == "finished"


def test_an_unknown_scene_name_is_refused_with_the_packaged_names(tmp_path):
    done = subprocess.run([sys.executable, "-m", "tmps", "no_such_scene"], cwd=tmp_path, capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    assert "no_such_scene" in done.stderr and "plunging" in done.stderr and "Traceback" not in done.stderr
