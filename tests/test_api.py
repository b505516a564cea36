"""The Python API (tmps.run, tmps.load): two runs in a row in one process, their summaries, tables
and final particle arrays; bad input named before anything runs."""
import json
import subprocess
import sys
import textwrap

from conftest import ROOT, SCENES

TWO_RUNS = textwrap.dedent("""
    import json, sys
    import numpy as np
    import tmps
    from tmps.kinds import Kind
    from dataclasses import replace
    tank = tmps.run(sys.argv[1], l0=0.02, t_end=0.05)
    scene = tmps.load(sys.argv[2], ["l0=0.02"], t_end=0.02)
    dam = tmps.run(replace(scene, name="dam_f64"), fp64=True)
    pressure = tank.table("pressure.csv")
    out = {
        "tank": [tank.status, len(tank.particles["x"]), tank.summary["particles_final"]["live"],
                 str(tank.particles["x"].dtype), len(pressure), float(pressure["p_exact_Pa"][0])],
        "dam": [dam.status, len(dam.particles["x"]), dam.summary["particles_final"]["live"],
                str(dam.particles["x"].dtype), dam.summary["precision"], dam.summary["scene"],
                float(np.max(dam.particles["x"][dam.particles["kind"] == Kind.FLUID, 0]))],
    }
    try:
        tmps.run(sys.argv[1], l0=-1.0)
    except tmps.api.InputError as exc:
        out["bad"] = str(exc)
    print("RESULT " + json.dumps(out))
""")


def test_two_runs_in_a_row_give_their_summaries_tables_and_arrays():
    proc = subprocess.run([sys.executable, "-c", TWO_RUNS, str(SCENES / "hydrostatic.py"), str(SCENES / "dam_break.py")],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(next(ln for ln in proc.stdout.splitlines() if ln.startswith("RESULT "))[7:])
    status, n, live, dtype, layers, p_bottom = result["tank"]
    assert status == "finished" and n == live and dtype == "float32"
    assert layers == round(0.2 / 0.02) and p_bottom > 0  # the still tank's default depth, 0.2 m
    status, n, live, dtype, precision, name, x_max = result["dam"]
    assert status == "finished" and n == live and dtype == "float64" and precision == "f64" and name == "dam_f64"
    assert 0.1 < x_max < 0.584  # the water column, inside the tank
    assert "l0 = -1.0" in result["bad"]
