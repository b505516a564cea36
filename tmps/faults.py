"""Fault injection, for the tests that kill runs at chosen moments (tests/test_faults.py).

``TMPS_KILL_AT=WHAT:K`` in the environment makes the process kill itself with SIGKILL, as a power
cut would, the K-th time (from 1) it reaches the moment WHAT:

- ``write:NAME``: in the middle of writing a file whose name matches the glob NAME (the file's
  temporary copy holds half its bytes and is not renamed): ``write:checkpoint.npz``,
  ``write:particles_*.vtu``, ``write:summary.json``;
- ``frame``: just after a video frame went to the encoder (the MP4 is not finished);
- ``step:N``: at the loop's first check at or after step N.

Unset (a user's run) it costs one lookup per file written.
"""
import fnmatch
import os
import signal

_SPEC = os.environ.get("TMPS_KILL_AT", "")
_WHAT, _, _COUNT = _SPEC.rpartition(":")
_COUNT = int(_COUNT) if _COUNT.isdigit() else 0
_seen = [0]


def armed() -> bool:
    return bool(_WHAT) and _COUNT > 0


def _kill() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def reach(what: str, partial=None) -> None:
    """Count a moment; at the chosen one, cut ``partial`` (a file) to half and kill the process."""
    if not armed():
        return
    if _WHAT.startswith("write:"):
        if not (what.startswith("write:") and fnmatch.fnmatch(what[len("write:"):], _WHAT[len("write:"):])):
            return
    elif _WHAT != what:
        return
    _seen[0] += 1
    if _seen[0] == _COUNT:
        if partial is not None and os.path.exists(partial):
            os.truncate(partial, os.path.getsize(partial) // 2)
        _kill()


def reach_step(steps: int) -> None:
    """The loop's check after ``steps`` steps: kills at the first check at or after step N."""
    if armed() and _WHAT.startswith("step") and steps >= _COUNT:
        _kill()
