"""Fast two-phase validation subset (CI sizes; tolerances 1.5x the errors measured at these
sizes, SPEC 12). Full-size runs: ``sphehd run laplace`` (resolution 100),
``sphehd run hysing`` (resolution 80), listed with their numbers in docs/status.md."""
import pytest

from sphehd.runner import run_case


def run(case, **kw):
    res = run_case(case, kw, write=False, quiet=True)
    assert res["status"] == "ok", res["reason"]
    return res


def test_laplace_40():
    # measured at resolution 40 (10 particles per radius), t_end 0.5 s, with the declared
    # slow-flow numerics (session 6): dp = 1.0076 (gamma/R = 1), dp_l2 = 0.0045, area
    # drift +2.1e-3 (default numerics: 1.0300, 0.0117, -5.8e-4)
    m = run("laplace", resolution=40, t_end=0.5)["metrics"]
    assert abs(m["dp"] - 1.0) < 0.0114
    assert m["dp_l2"] < 0.0067
    assert abs(m["area_drift"]) < 3.1e-3


def test_hysing_tc1_early_rise_against_basilisk():
    # Basilisk (shared/reference/hysing_tc1_basilisk_h128.csv) at t = 0.5:
    # rise velocity 0.19593, centroid 0.55429. Measured at resolution 32 (session 6):
    # 0.19729 (+0.69 %) and 0.55528 (+0.18 %); a run to t = 0.6 passes t = 0.5 at the
    # same values, so the landing on t_end does not change them. Earlier sessions
    # measured 0.19589 (-0.02 %): their last step was shortened to half a step, and the
    # projection's velocity after such a step is off by ~1 % (simulation._landing_dt).
    # With the Hu-Adams viscous form alone the rise velocity was 0.2249 (+15 %). Bounds
    # 1.5x the measured errors.
    m = run("hysing", resolution=32, t_end=0.5)["metrics"]
    assert abs(m["rise_velocity_max"] / 0.19593 - 1) < 0.0104
    assert abs(m["centroid_y_final"] / 0.55429 - 1) < 0.0027
    assert abs(m["area_drift"]) < 0.005


def test_hysing_tc2_density_ratio_1000_runs_to_its_end_time():
    # Issue 8: TC2 (density ratio 1000) to t = 3. Measured at resolution 32 (session 4,
    # with the declared shifting override): status ok, area drift +0.14 % at t = 3 and
    # at most 0.40 % on the way; without the override the run stopped at t = 1.50 s (a
    # particle crossed the side wall), at 40 at t = 1.28 s (blow-up guard).
    r = run("hysing", resolution=32, test_case=2)
    m = r["metrics"]
    assert abs(m["area_drift"]) < 0.0021
    assert m["area_drift_max"] < 0.006
    assert m["centroid_y_final"] > 1.0      # the bubble rose from 0.5 (1.0755 measured)


@pytest.mark.slow
def test_bubble_breakup_runs_through_breakup():
    # Measured at 120 x 200 (session 6, 1 thread: 4,364 steps, 669 s): status ok at t* =
    # 6, area drift +0.25 % (at most 0.38 %), up to 6 fragments, 4 at the end. Before the
    # adjoint wall projection it stopped at t* = 2.2 at resolution 36.
    m = run("bubble_breakup", resolution=120)["metrics"]
    assert abs(m["area_drift"]) <= 0.01
    assert m["fragments_max"] >= 2


def test_bubble_breakup_36_runs_through_breakup_and_writes_contours(tmp_path):
    # CI size. Measured at 36 (session 6): status ok at t* = 6 (425 steps, 8 s), area
    # drift +2.1 % (at most 3.5 %), up to 2 fragments.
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
