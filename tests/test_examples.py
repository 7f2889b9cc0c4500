"""The README's main example runs end to end at a small size (its flags as in issue 5)."""
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_droplet_ehd_example_small(tmp_path):
    out = tmp_path / "v8"
    r = subprocess.run([sys.executable, str(ROOT / "examples" / "droplet_ehd.py"),
                        "--variant", "1", "--resolution", "32", "--t-end", "0.02",
                        "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    met = json.loads((out / "metrics.json").read_text())
    assert met["status"] == "ok" and met["params"]["case"] == 1
    assert met["params"]["resolution"] == 32
    assert abs(met["sim_time"] - 0.02) < 1e-9
    assert (out / "droplet_ehd.png").stat().st_size > 10000
    assert f"figure: {out / 'droplet_ehd.png'}" in r.stdout


def test_ehd_tc_figure_rows_and_times(tmp_path):
    # the Fig. 9-like figure of issue 5 from a short run with snapshots; a time the run
    # did not reach is a blank panel, not an error
    from sphehd.runner import run_case
    sys.path.insert(0, str(ROOT / "examples"))
    import ehd_tc_figure
    rd = tmp_path / "v8"
    run_case("ehd_tc", {"resolution": 32, "t_end": 0.01}, out=rd, quiet=True,
             snapshot_dt=0.005)
    png = tmp_path / "fig.png"
    ehd_tc_figure.main([str(rd), str(rd), "--times", "0", "0.005", "0.01", "1",
                        "--out", str(png)])
    assert png.stat().st_size > 10000


def test_bubble_breakup_figure_from_a_run(tmp_path):
    from sphehd.runner import run_case
    sys.path.insert(0, str(ROOT / "examples"))
    import bubble_breakup
    rd = tmp_path / "bb"
    run_case("bubble_breakup", {"resolution": 24, "t_end_star": 3.7}, out=rd, quiet=True)
    png = tmp_path / "bb.png"
    bubble_breakup.main(["--run", str(rd), "--out", str(png)])
    assert png.stat().st_size > 10000


def test_ehd_circulation_figure_from_a_run(tmp_path):
    # SPEC V4's profile figure from a run folder: the runner wrote profiles.csv
    from sphehd.runner import run_case
    sys.path.insert(0, str(ROOT / "examples"))
    import ehd_circulation
    rd = tmp_path / "sd4"
    run_case("ehd_drop", {"preset": "sd4", "E0": 0.25, "resolution": 32, "t_end": 2.0,
                          "steady_stop": False}, out=rd, quiet=True)
    cols = (rd / "profiles.csv").read_text().splitlines()[0].split(",")
    assert {"rho", "vr_0", "vt_45", "vr_0_stokes", "vt_45_stokes"} <= set(cols)
    png = tmp_path / "circ.png"
    ehd_circulation.main([str(rd), "--out", str(png)])
    assert png.stat().st_size > 10000


def test_ehd_dcae_table_and_figure(tmp_path, capsys):
    # D / Ca_E against E0 from two short runs: the printed rows carry each run's own
    # Ca_E = eps_b E0^2 a / gamma (a quarter at half the field) and the theory column
    from sphehd.runner import run_case
    sys.path.insert(0, str(ROOT / "examples"))
    import ehd_dcae
    runs = []
    for E0 in (1.0, 0.5):
        rd = tmp_path / f"sd1-E{E0}"
        run_case("ehd_drop", {"preset": "sd1", "E0": E0, "resolution": 32, "t_end": 1.0,
                              "steady_stop": False}, out=rd, quiet=True)
        runs.append(str(rd))
    png = tmp_path / "dcae.png"
    ehd_dcae.main(runs + ["--out", str(png)])
    rows = [r for r in capsys.readouterr().out.splitlines() if r.startswith(f"| {tmp_path}")]
    assert len(rows) == 2
    ca = [float(r.split("|")[7]) for r in rows]
    assert abs(max(ca) / min(ca) - 4.0) < 1e-9
    assert all(abs(float(r.split("|")[10]) - 0.2037) < 5e-4 for r in rows)
    assert png.stat().st_size > 10000


def test_imposed_normal_traction_deforms_the_drop_not_the_gap(tmp_path):
    # examples/imposed_traction.py: A cos 2 theta in the balanced CSF form on a field-free
    # drop (mu = 10, a = 4 dx). The static balance is D = A a / (3 gamma) = 0.01527; the
    # overdamped approach reaches its maximum by t = 30 s (0.0148 measured, -3 %), and the
    # first rings of both phases move together (gap 1.018 / 1.018 dx), unlike under a
    # steady circulation
    sys.path.insert(0, str(ROOT / "examples"))
    import imposed_traction
    met, theory, rings = imposed_traction.main(
        ["--normal", "0.0916", "--resolution", "32", "--t-end", "30", "--out",
         str(tmp_path / "imp")])
    assert theory == pytest.approx(0.0916 * 0.5 / 3.0)
    Dmax = max(met["metrics"]["D_peak"], 0.0)
    assert Dmax == pytest.approx(theory, rel=0.10)
    gap = {k: b - d for k, (d, b) in rings.items()}
    assert abs(gap["equator"] - gap["pole"]) < 0.05


def test_ehd_drop_3d_example_small(tmp_path):
    """The 3D example runs its two drops (3D octant and 2D) at a small size and draws
    the figure."""
    sys.path.insert(0, str(ROOT / "examples"))
    import ehd_drop_3d
    png = tmp_path / "d3.png"
    ehd_drop_3d.main(["--resolution", "32", "--t-end", "3", "--runs-dir",
                      str(tmp_path / "runs"), "--out", str(png)])
    assert png.stat().st_size > 10000
    met = json.loads((tmp_path / "runs" / "ehd_drop_3d-32" / "metrics.json").read_text())
    assert met["params"]["dim"] == 3 and met["status"] == "ok"


def test_user_problems_figure_small(tmp_path):
    """The three problem files run at small sizes and the figure is drawn."""
    sys.path.insert(0, str(ROOT / "examples"))
    import user_problems
    png = tmp_path / "up.png"
    user_problems.main(["--small", "--runs-dir", str(tmp_path / "runs"), "--out", str(png)])
    assert png.stat().st_size > 10000
    for name in user_problems.NAMES:
        met = json.loads((tmp_path / "runs" / name / "metrics.json").read_text())
        assert met["status"] == "ok"
