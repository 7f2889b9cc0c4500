import json
import subprocess
import sys

import pytest

from sphehd import ConfigError
from sphehd.runner import run_case


def cli(*args):
    return subprocess.run([sys.executable, "-m", "sphehd", *args], capture_output=True,
                          text=True, timeout=600)


def test_list_prints_cases():
    r = cli("list")
    assert r.returncode == 0
    assert {"poiseuille", "couette", "taylor_green", "lid_cavity", "hydrostatic"} <= \
        set(r.stdout.split())


def test_bad_set_value_is_named_error():
    r = cli("run", "poiseuille", "--set", "resolution=-3")
    assert r.returncode == 2
    assert "resolution" in r.stderr and "allowed range" in r.stderr
    r = cli("run", "poiseuille", "--set", "resolutoin=20")
    assert r.returncode == 2 and "did you mean 'resolution'" in r.stderr
    r = cli("run", "poiseuille", "--set", "nu=abc")
    assert r.returncode == 2 and "'nu'" in r.stderr
    r = cli("run", "nosuchcase")
    assert r.returncode == 2 and "unknown case" in r.stderr


def test_config_error_from_python_before_stepping():
    with pytest.raises(ConfigError, match="h_over_dx"):
        run_case("couette", {"h_over_dx": 7}, write=False)
    with pytest.raises(ValueError):
        run_case("couette", {"t_end": 0}, write=False)


def test_run_writes_metrics_json(tmp_path):
    out = tmp_path / "run"
    r = cli("run", "hydrostatic", "--set", "resolution=12", "--set", "t_end=0.1",
            "--out", str(out))
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    for key in ("case", "version", "params", "metrics", "reference", "n_particles", "steps",
                "sim_time", "wall_s", "status", "tolerances", "numerics"):
        assert key in m
    assert m["params"]["resolution"] == 12 and m["status"] == "ok"
    assert "p_l2_error" in m["metrics"] and ("PASS" in r.stdout or "FAIL" in r.stdout)
    assert (out / "series.csv").read_text().splitlines()[0].startswith("t,")
    # an existing non-empty folder is refused without --overwrite
    r2 = cli("run", "hydrostatic", "--set", "resolution=12", "--out", str(out))
    assert r2.returncode == 2 and "--overwrite" in r2.stderr


def test_case_file_round_trip_and_validation(tmp_path):
    from sphehd.config import read_case_file, write_case_file
    f = tmp_path / "c.toml"
    write_case_file(f, "couette", {"resolution": 12, "t_end": 0.05})
    assert read_case_file(f) == ("couette", {"resolution": 12, "t_end": 0.05})
    out = tmp_path / "run"
    r = cli("run", "--config", str(f), "--out", str(out), "--quiet")
    assert r.returncode == 0, r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["params"]["resolution"] == 12
    # the run folder's case.toml reproduces the run
    assert read_case_file(out / "case.toml")[1]["resolution"] == 12
    log = (out / "run.log").read_text()
    assert "command:" in log and "numba" in log and "step 10 t" in log and "finished" in log
    bad = tmp_path / "bad.toml"
    bad.write_text('case = "couette"\n[params]\nresolutoin = 3\n')
    r = cli("run", "--config", str(bad))
    assert r.returncode == 2 and "did you mean 'resolution'" in r.stderr


def test_example_case_files_are_valid():
    from pathlib import Path
    from sphehd.cases import CASES, get_case
    from sphehd.config import read_case_file
    from sphehd.params import resolve
    files = sorted(Path(__file__).resolve().parents[1].glob("examples/cases/*.toml"))
    assert {f.stem for f in files} == set(CASES)
    for f in files:
        case, params = read_case_file(f)
        resolve(get_case(case).Params, params)


def test_validate_quick_writes_the_report(tmp_path):
    """`sphehd validate --quick` over every case: every run finishes and the report lists
    each metric with its reference and bound."""
    from sphehd.cli import main
    from sphehd.validate import PLAN
    out = tmp_path / "v"
    assert main(["validate", "--quick", "--out", str(out)]) == 0
    md = (out / "report.md").read_text()
    html_text = (out / "report.html").read_text()
    for case, *_ in PLAN:
        assert f"## {case}: ok" in md, case
    assert "data:image/png;base64," in html_text
    assert "| E_error |" in md and "| rel_error |" in md


def test_bench_quick_json_and_compare(tmp_path, capsys):
    import json
    from sphehd.cli import main
    out = tmp_path / "b.json"
    assert main(["bench", "--quick", "--cases", "ehd_drop", "--json", str(out)]) == 0
    res = json.loads(out.read_text())
    row = res["sizes"][0]
    assert row["case"] == "ehd_drop" and row["iterations_median"]["potential"] >= 0
    assert set(row["iterations_median"]) == {"potential", "ppe"}
    capsys.readouterr()
    assert main(["bench", "--quick", "--cases", "ehd_drop", "--compare", str(out)]) == 0
    assert "ehd_drop" in capsys.readouterr().out.split("# ratios")[1]
    assert row["memory_peak_bytes_per_particle"] > 0


def test_bench_scaling_plot(tmp_path):
    from sphehd.bench import machine, plot_scaling
    rows = [{"case": "taylor_green", "particles": n, "wall_s_per_step_median": 1e-6 * n}
            for n in (1e4, 4e4, 1.6e5)]
    res = {"machine": machine(), "sizes": rows,
           "scaling_exponent_by_case": {"taylor_green": 1.0}}
    plot_scaling(res, tmp_path / "s.png")
    assert (tmp_path / "s.png").stat().st_size > 5000


def test_bench_peer_missing_paths_are_named_errors(tmp_path, capsys):
    from sphehd.cli import main
    assert main(["bench", "--peer", "pysph", "--peer-dir", str(tmp_path)]) == 2
    assert "--peer-dir" in capsys.readouterr().err
    (tmp_path / "run_case.py").write_text("")
    assert main(["bench", "--peer", "pysph", "--peer-dir", str(tmp_path),
                 "--peer-python", str(tmp_path / "nope")]) == 2
    assert "--peer-python" in capsys.readouterr().err


def test_ehd_tc_takes_the_contract_name_variant():
    """The issue names V8's parameter ``variant``; ``case`` stays as the older name, and
    a disagreement between the two is a named error."""
    from sphehd.cases import ehd_tc
    from sphehd.params import resolve
    assert resolve(ehd_tc.Params, {"variant": 3}).which == 3
    assert resolve(ehd_tc.Params, {"case": 2}).which == 2
    assert resolve(ehd_tc.Params, {"variant": 2, "case": 2}).which == 2
    with pytest.raises(ConfigError, match="variant"):
        resolve(ehd_tc.Params, {"variant": 2, "case": 3})
