"""Hard cases for stability, and a command that runs them and prints the table of docs/validation.md.

    python -m tmps.tools.hardcases [--l0 0.01] [--out renders/hardcases]

Each case is an existing scene with parameters (``--set`` values). For each the table gives the
effects it runs with, whether it finished, the largest speed against its bound (twice the case's
characteristic speed: splash sheets and run-up jets outrun the impact speed), lost particles, the
ledger, and for closed tanks the largest energy over its initial value (KE + PE from a lattice at
rest; with the elastic energy of eq. (9) counted where particles start closer than 0.5 l0).
"""
import argparse
from dataclasses import dataclass, replace
import math
from pathlib import Path

G = 9.81


@dataclass(frozen=True)
class HardCase:
    scene: str
    sets: tuple
    closed: bool
    speed_bound: float  # [m/s]
    bound_reason: str
    starts_compressed: bool = False

    @property
    def energy_key(self) -> str:
        return "energy_with_elastic_max_over_initial" if self.starts_compressed else "energy_max_over_initial"


CASES = {
    "tall_dam_break": HardCase(
        "dam_break.py", ("column_height=0.6", "wall_height=1.2", "lid=true", "t_end=1.2", "collision=true",
                         "time_step_guard=adapt"), True, 2 * 2 * math.sqrt(G * 0.6),
        "2 x Ritter's front speed 2 sqrt(g H)"),
    "fast_jet_on_a_wall": HardCase(
        "jet_impact.py", ("t_end=0.6",), False, 2 * math.sqrt(3.0**2 + 2 * G * 0.17),
        "2 x the 3 m/s jet after its fall"),
    "blocks_under_a_fast_jet": HardCase(
        "jet_impact.py", ("t_end=0.6", "blocks=4"), False, 2 * math.sqrt(3.0**2 + 2 * G * 0.17),
        "2 x the 3 m/s jet after its fall"),
    # the tank's walls above the highest point a particle under the speed bound can reach (the pool's
    # 0.1 m + (2 sqrt(2 g 0.4))^2 / 2 g = 1.7 m): a splash drop over the default 0.7 m walls (one, on an
    # Intel Xeon, rose to 1.02 m and left over the left wall) is not lost through a wall, and one that
    # leaves this tank has gone through one
    "block_dropped_on_a_pool": HardCase(
        "block_drop.py", ("t_end=1.0", "wall_height=1.8"), True, 2 * math.sqrt(2 * G * 0.4),
        "2 x free fall from the block top"),
    "particles_closer_than_half_l0": HardCase(
        "hydrostatic.py", ("close_pairs=4", "t_end=0.5", "collision=true", "time_step_guard=adapt"), True,
        0.5 * 15.0, "half the sound speed", starts_compressed=True),
    # the wall behind the inflow as high as the side walls: at 1.6 m/s the splash off the step throws
    # drops back over the default one (h_step + 2 h_in = 0.2 m) and out of the flume
    "inflow_at_twice_the_paper_velocity": HardCase(
        "plunging.py", ("v_in=1.6", "h_out=none", "h_weir=0.05", "t_end=1.5", "collision=true",
                        "time_step_guard=adapt", "back_wall_top=0.3"), False, 2 * math.sqrt(1.6**2 + 2 * G * 0.15),
        "2 x the inflow after the drop"),
    "long_plunging_run": HardCase(
        "plunging.py", ("t_end=30", "average_time=60"), False, 2 * math.sqrt(0.8**2 + 2 * G * 0.15),
        "2 x the inflow after the drop"),
}


def run_case(name: str, out_dir: Path, l0: float = 0.01) -> dict:
    """Run one hard case with an energy-and-ledger probe; returns its summary."""
    from tmps.probes import EnergyBudget
    from tmps.runner import run_scene
    from tmps.scene import SCENES_DIR, load_scene

    case = CASES[name]
    scene = load_scene(SCENES_DIR / case.scene, [f"l0={l0}", *case.sets])
    energy = EnergyBudget(scene.params.rho, scene.params.g, scene.params.l0, scene.physics.c, interval=0.005)
    return run_scene(replace(scene, probes=scene.probes + (energy,)), out_dir, video=False)


def row(name: str, summary: dict) -> str:
    case = CASES[name]
    probe = summary["probes"]
    energy = f"{probe[case.energy_key]:.4f}" if case.closed else "open"
    return (f"| {name.replace('_', ' ')} | `{case.scene} --set {' --set '.join(case.sets)}` | "
            f"{', '.join(summary['effects'])} | {summary['status']} | {summary['max_speed_m_per_s']:.2f} "
            f"(bound {case.speed_bound:.2f}: {case.bound_reason}) | {summary['particles_final']['left_domain']} | "
            f"{'exact' if probe.get('ledger_balanced_at_every_sample') else 'NOT balanced'} | {energy} | "
            f"{summary['wall_time_s']:.0f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tmps.tools.hardcases", description=__doc__.splitlines()[0])
    ap.add_argument("--l0", type=float, default=0.01)
    ap.add_argument("--out", type=Path, default=Path("renders") / "hardcases")
    ap.add_argument("--cases", nargs="*", default=sorted(CASES), choices=sorted(CASES))
    args = ap.parse_args(argv)
    from tmps import runtime

    runtime.init("cpu")
    print("| case | scene and settings | effects | status | max speed [m/s] | lost | ledger | max E / E0 | wall [s] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in args.cases:
        print(row(name, run_case(name, args.out / name, args.l0)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
