"""tmps: 2D free-surface flow with the explicit Moving Particle Semi-implicit method (E-MPS).

``tmps.run(scene_file, **params)`` runs a scene and returns its results (tmps/api.py);
``tmps.load(scene_file, **params)`` gives the Scene to change first. Importing tmps never
initialises Taichi: the command line (``python -m tmps``), ``tmps.run`` or the caller does, with
``tmps.runtime.init``.
"""

__version__ = "0.1.0"


def __getattr__(name):  # the API on first use, so that "import tmps" stays light
    if name in ("run", "load", "RunResult"):
        from tmps import api

        return getattr(api, name)
    raise AttributeError(f"module 'tmps' has no attribute {name!r}")
