"""Tools that drive runs: ``python -m tmps.tools.NAME``."""
