"""Two-phase runs that CI can afford beyond ``sphehd validate --quick`` (whose regression
checks cover laplace and hysing at their CI sizes), and the slow runs at the sizes where
the validation bounds are stated."""
import pytest

from sphehd.runner import run_case


def run(case, **kw):
    res = run_case(case, kw, write=False, quiet=True)
    assert res["status"] == "ok", res["reason"]
    return res


def test_hysing_tc2_density_ratio_1000_runs_to_its_end_time():
    """Hysing test case 2 (density ratio 1000) at resolution 32 runs to t = 3 with the area
    drift within the 1 % its validation row states; the bubble rises from y = 0.5."""
    r = run("hysing", resolution=32, test_case=2)
    m = r["metrics"]
    assert abs(m["area_drift"]) <= 0.01
    assert m["area_drift_max"] <= 0.01
    assert m["centroid_y_final"] > 1.0


@pytest.mark.slow
def test_bubble_breakup_runs_through_breakup():
    # Measured at 120 x 200 (1 thread: 4,364 steps, 669 s): status ok at t* = 6, area
    # drift +0.25 % (at most 0.38 %), up to 6 fragments, 4 at the end.
    m = run("bubble_breakup", resolution=120)["metrics"]
    assert abs(m["area_drift"]) <= 0.01
    assert m["fragments_max"] >= 2


def test_bubble_breakup_36_runs_through_breakup_and_writes_contours(tmp_path):
    # CI size. Measured at 36: status ok at t* = 6 (425 steps, 8 s), area drift +2.1 % (at
    # most 3.5 %), up to 2 fragments.
    import numpy as np

    from sphehd.output import read_contours
    res = run_case("bubble_breakup", {"resolution": 36}, out=tmp_path / "bb", quiet=True)
    assert res["status"] == "ok", res["reason"]
    m = res["metrics"]
    assert m["t_star_final"] == 6.0 and m["fragments_max"] >= 2
    assert m["area_drift_max"] < 0.05
    # the area guard (issue 8) warns once in the log when the drift passes 1 %
    log = (tmp_path / "bb" / "run.log").read_text()
    assert log.count("drop area drift") == 1 and "beyond 1 %" in log
    c = read_contours(tmp_path / "bb" / "contours.npz")
    assert sorted(c) == [3.2, 3.6, 4.0, 4.4, 4.8, 5.2, 5.6]
    for lines in c.values():
        pts = np.vstack(lines)
        assert pts.shape[1] == 2 and (pts[:, 0] > 0).all() and (pts[:, 0] < 6).all()
        assert (pts[:, 1] > 0).all() and (pts[:, 1] < 10).all()


@pytest.mark.slow
def test_laplace_100():
    m = run("laplace", resolution=100)["metrics"]
    assert abs(m["dp"] - 1.0) <= 0.02 and m["dp_l2"] <= 0.03


@pytest.mark.slow
def test_hysing_tc1_80():
    m = run("hysing", resolution=80)["metrics"]
    assert abs(m["rise_velocity_max"] / 0.2417 - 1) <= 0.015
    assert abs(m["circularity_min"] / 0.9013 - 1) <= 0.01
    assert abs(m["centroid_y_final"] / 1.0813 - 1) <= 0.01
