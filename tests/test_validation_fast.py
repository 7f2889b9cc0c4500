"""Fast validation subset (CI sizes). Each tolerance is the error measured at that size
times at most 1.5 (SPEC 12), so a regression fails; the full-size bounds of the issue are
checked by the ``slow`` tests and ``sphehd run`` (docs/status.md lists the numbers)."""
import pytest

from sphehd.runner import run_case


def run(case, **kw):
    res = run_case(case, kw, write=False, quiet=True)
    assert res["status"] == "ok", res["reason"]
    return res


def test_poiseuille_20():
    # measured 0.0041 at resolution 20
    assert run("poiseuille", resolution=20)["metrics"]["l2_error"] < 0.0062


def test_couette_20():
    # measured 2.26e-5 at resolution 20
    assert run("couette", resolution=20)["metrics"]["l2_error"] < 3.4e-5


def test_hydrostatic_20():
    # The discretisation is exact up to the solve: 2.6e-7 with a tight PPE tolerance (the
    # ghost pressure carries the hydrostatic jump); 5.1e-6 with the default 1e-5.
    assert run("hydrostatic", resolution=20, ppe_rtol=1e-8)["metrics"]["p_l2_error"] < 4e-7
    assert run("hydrostatic", resolution=20)["metrics"]["p_l2_error"] < 5e-3   # SPEC bound


def test_taylor_green_50():
    r = run("taylor_green", resolution=50)
    assert r["metrics"]["decay_rate_error"] < TG50_TOL


def test_lid_cavity_40():
    # measured 0.035 at resolution 40 (steady at t = 15 s)
    r = run("lid_cavity", resolution=40)
    assert r["steady"] is True
    assert r["metrics"]["max_dev_ghia"] < 0.052


TG50_TOL = 0.0228   # measured 0.0152 at resolution 50


@pytest.mark.slow
@pytest.mark.parametrize("case,kw,key,bound", [
    ("poiseuille", dict(resolution=40), "l2_error", 0.01),
    ("couette", dict(resolution=40), "l2_error", 0.005),
    ("taylor_green", dict(resolution=100), "decay_rate_error", 0.02),
    ("lid_cavity", dict(resolution=100), "max_dev_ghia", 0.03),
    ("hydrostatic", dict(resolution=40), "p_l2_error", 0.005),
])
def test_full_size(case, kw, key, bound):
    assert run(case, **kw)["metrics"][key] <= bound
