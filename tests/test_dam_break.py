"""Dam break: the surge front against Koshizuka & Oka (1996), tmps/data: their experiment and
their own MPS computation of it.

The front (leading edge of the water body, see SurgeFront) leads the experiment more as T grows:
at l0 = 5 mm it is +8% at T = 1.15, +12% at T = 1.94, +13 to +16% at T = 2.32 (round-off-level
changes, such as the order of neighbour sums, move it by 3 points) and +19% at T = 2.72; neither
l0 = 2.5 mm nor c = 30 m/s (dt = 5e-5 s) changes that by more than 2 points (docs/validation.md). Koshizuka
& Oka's MPS leads their experiment in the same way (+17% at T = 2.32, +22% at T = 2.72), so the
front is held to the experiment within 15% up to T = 2 and to their MPS within 8% up to T = 2.72.
"""
import numpy as np
import pytest

from tmps.probes import load_reference
from tmps.runner import run_scene
from tmps.scene import load_scene

from conftest import SCENES


@pytest.fixture(scope="module")
def dam_break(tmp_path_factory):
    out = tmp_path_factory.mktemp("dam_break")
    scene = load_scene(SCENES / "dam_break.py", ["l0=0.005", "t_end=0.27"])
    summary = run_scene(scene, out, video=False)
    return scene, summary, out


def test_run_is_clean(dam_break):
    _, summary, _ = dam_break
    assert summary["status"] == "finished"
    assert summary["particles_final"]["left_domain"] == 0
    assert summary["probes"]["front_T_max"] > 3.0


def simulated_at(out, T_ref):
    table = np.genfromtxt(out / "front.csv", delimiter=",", names=True)
    return np.interp(T_ref, table["T"], table["Z"])


def front_error(out, t_max):
    ref = load_reference("dam_break_front_koshizuka_oka_1996.csv")
    ref = ref[ref[:, 0] <= t_max]
    err = simulated_at(out, ref[:, 0]) / ref[:, 1] - 1.0
    return ref[:, 0], err


def test_front_within_15_percent_of_the_experiment_up_to_T_2(dam_break):
    _, _, out = dam_break
    T, err = front_error(out, 2.0)
    assert len(T) == 6
    assert np.all(np.abs(err) < 0.15), dict(zip(T, np.round(err, 3)))


def test_front_within_8_percent_of_koshizuka_okas_mps_up_to_T_2_72(dam_break):
    _, summary, out = dam_break
    experiment = load_reference("dam_break_front_koshizuka_oka_1996.csv")
    times = experiment[(experiment[:, 0] > 0) & (experiment[:, 0] <= 2.72), 0]
    mps = load_reference("dam_break_front_koshizuka_oka_1996_mps.csv")
    difference = simulated_at(out, times) / np.interp(times, mps[:, 0], mps[:, 1]) - 1.0
    assert len(times) == 7
    assert np.all(np.abs(difference) < 0.08), dict(zip(times, np.round(difference, 3)))
    probe = summary["probes"]
    assert probe["front_max_abs_rel_difference_to_mps"] == pytest.approx(np.abs(difference).max(), abs=1e-4)  # front.csv: 5 digits


def test_front_moves_forward_and_never_outruns_the_inviscid_front(dam_break):
    _, _, out = dam_break
    scene = dam_break[0]
    table = np.genfromtxt(out / "front.csv", delimiter=",", names=True)
    table = table[table["T"] <= 3.0]  # before the far wall
    # the front particle changes as particles join and leave the body: allow a step back of 2 l0
    assert np.all(np.diff(table["Z"]) >= -2 * scene.params.l0 / scene.params.column_width)
    # Ritter's dry-bed solution, front speed 2 sqrt(g H) with H = 2L: Z = 1 + 2 T
    assert np.all(table["Z"] <= 1.0 + 2.0 * table["T"] + 0.05)


def test_summary_compares_with_the_reference(dam_break):
    _, summary, _ = dam_break
    probe = summary["probes"]
    assert probe["front_reference_T"][-1] <= 3.0
    assert len(probe["front_simulated_Z"]) == len(probe["front_reference_Z"]) == 8
    assert probe["front_max_abs_rel_error"] == pytest.approx(
        max(abs(s / r - 1) for s, r in zip(probe["front_simulated_Z"], probe["front_reference_Z"])))
