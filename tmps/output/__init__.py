"""Every file a run writes, in one place.

``files``: files written whole (JSON, CSV, NPZ, text, figures, images), each to a temporary name
renamed when complete. Streams, written as the run goes, to a temporary name renamed at their end:
``video`` (the MP4 of the rendered frames and the last frame as PNG), ``vtk`` (ParaView snapshots
and their ``.pvd`` series). ``checkpoint``: the whole state of a run (``.npz``), on a schedule, at
the end and after a blow-up. The outputs are callbacks of the simulation loop
(``tmps.simulation``): ``initialize(sim)`` before the first step, ``__call__(sim)`` on their
schedule, ``finish(sim) -> figures`` after the last step.
"""
