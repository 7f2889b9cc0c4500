"""A problem file (a .py with the case contract) gets the CLI and the runner of a
built-in case: parameters with named errors, outputs, resume and sweeps."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

from sphehd.cases import get_case, load_problem
from sphehd.params import ConfigError

ROOT = Path(__file__).resolve().parents[1]
DROP = ROOT / "examples" / "problems" / "drop_at_rest.py"

COLUMN = '''
"""A water column at rest: p = rho g (H - y)."""
from dataclasses import dataclass

import numpy as np

from sphehd.boundaries import Box, ScalarBC
from sphehd.cases._common import lattice_particles
from sphehd.materials import Fluid
from sphehd.model import FieldBCs, Model
from sphehd.params import param
from sphehd.physics import Gravity, Viscosity
from sphehd.simulation import Simulation


@dataclass(frozen=True)
class Params:
    H: float = param(1.0, unit="m", low=0.0, low_open=True, doc="column height")
    resolution: int = param(12, low=4, high=400, doc="particles across")
    t_end: float = param(0.05, unit="s", low=0.0, low_open=True, doc="end time")


def build(p, numerics=None):
    dx = p.H / p.resolution
    model = Model(lattice_particles((0.0, 0.0), (p.H, p.H), dx), Box((0.0, 0.0), (p.H, p.H)),
                  dx, [Fluid(rho=1000.0, mu=10.0)], [Viscosity(), Gravity((0.0, -9.81))],
                  bcs=FieldBCs(pressure={"y+": ScalarBC("dirichlet", 0.0)}),
                  numerics=numerics)
    sim = Simulation(model, p.t_end)
    sim.params = p
    return sim


def measure(sim):
    m = sim.model
    exact = 1000.0 * 9.81 * (sim.params.H - m.particles.x[:, 1])
    return {"p_l2_error": float(np.sqrt(np.mean((m.particles.p - exact) ** 2))
                                / (1000.0 * 9.81 * sim.params.H))}
'''


@pytest.fixture
def column(tmp_path):
    f = tmp_path / "column.py"
    f.write_text(COLUMN)
    return f


def test_a_problem_file_runs_resumes_and_records_its_path(column, tmp_path):
    from sphehd.runner import resume_run, run_case
    out = tmp_path / "run"
    res = run_case(str(column), {"resolution": 10}, out=out, quiet=True)
    met = json.loads((out / "metrics.json").read_text())
    assert met["status"] == "ok" and met["case"] == str(column.resolve())
    assert met["params"]["resolution"] == 10
    assert met["metrics"]["p_l2_error"] < 0.01          # hydrostatic to within 1 %
    assert res["steps"] > 0
    t1 = met["sim_time"]
    resume_run(out, t_end=2 * t1, quiet=True)
    met2 = json.loads((out / "metrics.json").read_text())
    assert met2["status"] == "ok" and met2["sim_time"] == pytest.approx(2 * t1)


def test_the_cli_runs_a_problem_file_and_names_bad_parameters(column, tmp_path):
    cli = [sys.executable, "-m", "sphehd"]
    r = subprocess.run(cli + ["run", str(column), "--set", "resolutoin=10"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "did you mean 'resolution'" in r.stderr
    r = subprocess.run(cli + ["run", str(column), "--set", "resolution=2"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "resolution" in r.stderr and "[4, 400]" in r.stderr
    r = subprocess.run(cli + ["run", str(column), "--params"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0 and "column height" in r.stdout
    out = tmp_path / "cli"
    r = subprocess.run(cli + ["run", str(column), "--set", "resolution=8", "--out", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    assert json.loads((out / "metrics.json").read_text())["case"] == str(column.resolve())


def test_problem_file_errors_name_the_file_and_what_is_missing(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        get_case(str(tmp_path / "nothere.py"))
    bad = tmp_path / "bad.py"
    bad.write_text("x = 1\n")
    with pytest.raises(ConfigError, match="defines no Params and no build"):
        load_problem(bad)
    nodc = tmp_path / "nodc.py"
    nodc.write_text("class Params: pass\ndef build(p, numerics=None): pass\n")
    with pytest.raises(ConfigError, match="Params must be a dataclass"):
        load_problem(nodc)


def test_the_same_file_gives_the_same_module_with_the_optional_parts(column):
    a = get_case(str(column))
    assert get_case(str(column)) is a
    assert a.NAME == "column" and a.reference(None) == {} and a.TOLERANCES == ()


def test_the_example_problem_runs_small(tmp_path):
    from sphehd.runner import run_case
    out = tmp_path / "drop"
    run_case(str(DROP), {"resolution": 32, "t_end": 0.02}, out=out, quiet=True)
    met = json.loads((out / "metrics.json").read_text())
    assert met["status"] == "ok" and met["reference"] == {"dp": 2.0}
    assert 1.0 < met["metrics"]["dp"] < 3.0


def test_sphehd_run_takes_a_name_a_path_or_a_module(column, tmp_path):
    import sphehd
    mod = load_problem(column)
    a = sphehd.run(mod, out=tmp_path / "a", resolution=8)
    b = sphehd.run(str(column), out=tmp_path / "b", resolution=8)
    assert a["case"] == b["case"] == str(column.resolve())
    assert a["metrics"] == b["metrics"] and a["_sim"].model.step_count > 0
    with pytest.raises(ConfigError, match="resolution"):
        sphehd.run(column, out=tmp_path / "c", resolution=1)


def test_the_two_drops_example_runs_small_and_the_drops_approach(tmp_path):
    import numpy as np
    from sphehd.runner import run_case
    out = tmp_path / "two"
    res = run_case(str(ROOT / "examples" / "problems" / "two_drops.py"),
                   {"resolution": 24, "t_end": 1.0, "E0": 1.5}, out=out,
                   quiet=True)
    assert res["status"] == "ok"
    s = res["_sim"].series_arrays()
    assert s["drop_count"][0] == 2
    assert s["gap"][-1] < s["gap"][0] - 0.1          # the field pulls them together
    assert np.isfinite(s["max_speed"]).all()


def test_an_edited_problem_file_is_loaded_again_and_may_import_a_neighbour(tmp_path):
    import os
    (tmp_path / "helper_mod.py").write_text("H = 0.5\n")
    f = tmp_path / "col.py"
    f.write_text(COLUMN.replace('"""A water column', 'from helper_mod import H\n"""A water column'))
    a = load_problem(f)
    f.write_text(COLUMN + "\nEXTRA = 1\n")
    st = f.stat()
    os.utime(f, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    b = load_problem(f)
    assert b is not a and b.EXTRA == 1


def test_sphehd_run_takes_a_builtin_case_module(tmp_path):
    import sphehd
    from sphehd.cases import hydrostatic
    res = sphehd.run(hydrostatic, out=tmp_path / "h", resolution=8, t_end=0.01)
    assert res["case"] == "hydrostatic" and res["status"] == "ok"


def test_the_drop_in_shear_example_runs_small_and_tilts_with_the_flow(tmp_path):
    """Walls at -U (bottom) and +U (top): the drop stretches along 45 degrees (the
    first quadrant), never along 135 degrees (a shear of the other sign)."""
    from sphehd.runner import run_case
    res = run_case(str(ROOT / "examples" / "problems" / "drop_in_shear.py"),
                   {"resolution": 32, "t_end": 3.0}, out=tmp_path / "shear", quiet=True)
    assert res["status"] == "ok"
    s = res["_sim"].series_arrays()
    assert 0.04 < s["D"][-1] < 0.15
    assert 25.0 < s["tilt_deg"][-1] < 55.0


def test_the_bubble_chain_example_runs_small_and_the_trailer_catches_up(tmp_path):
    """Two bubbles in line: the lower one, in the upper one's wake, rises faster."""
    from sphehd.runner import run_case
    res = run_case(str(ROOT / "examples" / "problems" / "bubble_chain.py"),
                   {"resolution": 20, "t_end": 1.0}, out=tmp_path / "chain", quiet=True)
    assert res["status"] == "ok"
    s = res["_sim"].series_arrays()
    assert s["drop_count"][0] == 2 and s["drop_count"][-1] == 2
    assert s["drop1_vy"][-1] > 0.1 and s["drop2_vy"][-1] > s["drop1_vy"][-1]
    gap0 = s["drop1_y"][0] - s["drop2_y"][0]
    assert s["drop1_y"][-1] - s["drop2_y"][-1] < gap0 - 0.01
