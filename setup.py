"""Package discovery, which pyproject.toml cannot express alone: every package under tmps/ (found,
not listed), and the project's top-level scenes/ folder installed as the subpackage tmps.scenes."""
from setuptools import find_packages, setup

setup(packages=find_packages(include=["tmps", "tmps.*"]) + ["tmps.scenes"], package_dir={"tmps.scenes": "scenes"})
