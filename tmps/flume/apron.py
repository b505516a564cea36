"""The apron's verdict: whether the blocks laid on the bed below the drop held, which moved first
and when, and which would move next at its creep (scenes/bed_protection.py).

``ApronLog`` is the bodies' log (tmps/probes/bodies.py) with the apron's rule added to its summary:
a block has moved once its centre went more than MOVED of its size from where it was released; it
began to move once it went FIRST_MOTION of its size, or turned by FIRST_MOTION rad; the apron held
if no block moved, failed if half of them or more did. The verdict covers the observation only: a
row of blocks still creeping is on its way, so the summary also names the unmoved block that at its
creep would move soonest.
"""
import numpy as np

from tmps.probes.bodies import CREEP_WINDOW, BodyLog

FIRST_MOTION = 0.1  # a block has begun to move once its centre is this fraction of its size from its start
MOVED = 0.5  # a block has moved once its centre is this fraction of its size from its start
NOT_OBSERVED = "not observed: the blocks were held to the end"
RULE = (f"moved: centre more than {MOVED:g} of the block's size from where it was released; first motion: "
        f"{FIRST_MOTION:g} of its size or {FIRST_MOTION:g} rad; failed: half the blocks or more moved; creep: the "
        f"rate over the last {CREEP_WINDOW:g} s, and next_to_move the unmoved block that at its creep would move soonest")


def verdict(moved: int, count: int, released: bool = True) -> str:
    """The apron's verdict: "apron held" if no block moved, "apron failed" if half of them or more
    moved, else "N of M blocks moved"; NOT_OBSERVED if the blocks were never released."""
    if not released:
        return NOT_OBSERVED
    if moved == 0:
        return "apron held"
    if 2 * moved >= count:
        return "apron failed"
    return f"{moved} of {count} blocks moved"


def time_to_move(per_body: list):
    """At each unmoved block's creep, the soonest one of them would reach MOVED of its size: (id,
    seconds), or (None, None) if none creeps away."""
    soon = [((MOVED * b["size_m"] - b["displacement_m"]) / b["creep_m_per_s"], b["id"]) for b in per_body
            if not b["moved"] and b["creep_m_per_s"] is not None and b["creep_m_per_s"] > 0]
    if not soon:
        return None, None
    seconds, body = min(soon)
    return body, max(seconds, 0.0)


class ApronLog(BodyLog):
    """The bodies' log of an apron, judged by the rule of this module."""

    def judge(self, rows: np.ndarray, per_body: list) -> dict:
        for b in per_body:
            after, start, away, turn = self.since_release(rows, b["id"])
            began = np.nonzero((after[:, 0] >= 0) & ((away > FIRST_MOTION * b["size_m"]) | (turn > FIRST_MOTION)))[0]
            b["moved"] = bool(b["largest_displacement_m"] > MOVED * b["size_m"])
            b["t_first_motion_s"] = float(after[began[0], 0] - self.released_at) if len(began) else None
        moved = sum(b["moved"] for b in per_body)
        first = [b for b in per_body if b["t_first_motion_s"] is not None]
        first = min(first, key=lambda b: b["t_first_motion_s"]) if first else None
        next_id, next_s = time_to_move(per_body)
        return {"moved": moved, "verdict": verdict(moved, len(per_body), self.released_at is not None),
                "next_to_move": next_id, "next_to_move_in_s": next_s,
                "first_to_move": first["id"] if first else None,
                "t_first_motion_s": first["t_first_motion_s"] if first else None, "rule": RULE}

    def thresholds(self) -> list:
        size = min(body.size for body in self.shapes)
        return [(MOVED * size, f"moved: {MOVED:g} of its size", {"color": "0.3", "ls": "--"}),
                (FIRST_MOTION * size, f"first motion: {FIRST_MOTION:g} of its size", {"color": "0.6", "ls": ":"})]
