"""Single-phase checks. The CI sizes of every case are judged by ``sphehd validate
--quick`` (tests/test_cli.py), whose regression checks carry the commit and noise of their
values (sphehd/data/regression.json); the bounds at the sizes SPEC states them are the
``slow`` tests here and ``sphehd validate --full``."""
import pytest

from sphehd.runner import run_case


def run(case, **kw):
    res = run_case(case, kw, write=False, quiet=True)
    assert res["status"] == "ok", res["reason"]
    return res


def test_hydrostatic_20():
    """The discretisation of the hydrostatic column is exact up to the solve: 2.6e-7 with
    a tight PPE tolerance (the ghost pressure carries the hydrostatic jump); 5.1e-6 with the
    default 1e-5."""
    assert run("hydrostatic", resolution=20, ppe_rtol=1e-8)["metrics"]["p_l2_error"] < 4e-7
    assert run("hydrostatic", resolution=20)["metrics"]["p_l2_error"] < 5e-3   # SPEC bound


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
