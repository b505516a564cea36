"""The drop-structure flume of the source paper (§3.1), one module per part:

- ``build``: its parameters (``FlumeParams``), geometry and particles (``build_flume``);
- ``tailwater``: the weir crest's controller and the plate it rebuilds;
- ``measurements``: what each snapshot measures (a ``Sample``) and the windows that average it;
- ``monitor``: the probe that runs the phases (spin-up, settling, observation) and writes the files;
- ``regime``: the verdict on the flow below the drop, from the averaged fields;
- ``approach``: the approach flow's velocity profile at the inlet and the step edge;
- ``gauges``: water-level gauges and point probes (also used by the tank scenes);
- ``figure``: the paper-style figure of the averaged surface and velocity field.
"""
from tmps.flume.build import FlumeParams, build_flume

__all__ = ["FlumeParams", "build_flume"]
