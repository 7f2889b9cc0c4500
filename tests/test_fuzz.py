"""Property-based input tests (SPEC 12's counting rules): for every case, values
outside a parameter's range give a ConfigError naming the parameter (before anything is
built), and random parameter sets inside the ranges either are rejected by the case's own
consistency check with a ConfigError, or run a few steps at a small size with the
particle count conserved and every field finite."""
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, assume, given, settings
from hypothesis import strategies as st

from sphehd.cases import CASES, get_case
from sphehd.params import ConfigError, resolve, specs

# the smallest sizes at which each case builds (the fuzzed runs must stay cheap)
SMALL = {"poiseuille": 10, "couette": 10, "taylor_green": 16, "lid_cavity": 16,
         "hydrostatic": 10, "laplace": 24, "hysing": 16, "bubble_breakup": 24,
         "ehd_layers": 16, "ehd_cylinder": 64, "ehd_drop": 32, "ehd_couette": 16,
         "marangoni_static": 16, "tc_migration": 24, "ehd_tc": 32}
# valid parameter sets run per case (CI: 3; SPHEHD_FUZZ_EXAMPLES=20 for a longer campaign)
EXAMPLES = int(os.environ.get("SPHEHD_FUZZ_EXAMPLES", "3"))

# tally of the configurations tried (printed at the end of the test session, conftest.py)
TALLY = {"out_of_range_tried": 0, "out_of_range_named_error": 0, "valid_tried": 0,
         "valid_rejected_named_error": 0, "valid_ran": 0, "crashed": 0}

# parameters held at their defaults: they set the size or the geometry's particle count
HELD = {"resolution", "dx", "t_end", "L_over_R", "L_over_a", "box_over_a", "seed", "D0"}


def test_every_case_has_a_small_size():
    assert set(SMALL) == set(CASES)


def _outside_values(spec):
    out = []
    if spec.low is not None:
        out.append(spec.low - (1 if spec.low == 0 else abs(spec.low)) if not spec.low_open
                   else spec.low)
    if spec.high is not None and math.isfinite(spec.high):
        out.append(spec.high + abs(spec.high) + 1 if not spec.high_open else spec.high)
    return out


@pytest.mark.parametrize("case", CASES)
def test_out_of_range_values_name_the_parameter(case):
    mod = get_case(case)
    for name, (f, spec) in specs(mod.Params).items():
        if spec.choices is not None:
            bad = ["no-such-choice"] if isinstance(f.default, str) else []
        elif f.default is None:
            bad = _outside_values(spec) + [float("nan")]
        elif isinstance(f.default, bool) or not isinstance(f.default, (int, float)):
            bad = []
        else:
            bad = _outside_values(spec) + [float("nan")]
            if isinstance(f.default, int):
                bad = [int(b) for b in bad if math.isfinite(b)]
        for value in bad:
            TALLY["out_of_range_tried"] += 1
            try:
                with pytest.raises(ConfigError, match=name):
                    resolve(mod.Params, {name: value})
            except BaseException:
                TALLY["crashed"] += 1
                raise
            TALLY["out_of_range_named_error"] += 1


def _inside(name, f, spec):
    d = f.default
    if d is None:        # unset (a preset's value) or a value of the parameter's kind
        lo = spec.low if spec.low is not None else -10.0
        lo = lo + 1e-3 if spec.low_open or lo == 0 else lo
        return st.one_of(st.none(), st.floats(min_value=lo, max_value=max(10.0, 10 * lo),
                                               allow_nan=False, allow_infinity=False))
    if spec.choices is not None:
        return st.sampled_from(spec.choices)
    if isinstance(d, bool):
        return st.booleans()
    if isinstance(d, int):
        return st.just(d)
    lo = spec.low if spec.low is not None else (d - abs(d) - 1)
    hi = spec.high if spec.high is not None and math.isfinite(spec.high) else (d + 2 * abs(d) + 1)
    if d > 0:   # physical scales: stay within a factor 3 of the default inside the range
        lo, hi = max(lo, d / 3), min(hi, 3 * d)
    if spec.low_open and lo == spec.low:
        lo = lo + 1e-6 * (abs(lo) + 1)
    return st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False)


def _strategy(case):
    mod = get_case(case)
    # each parameter either at its default or drawn: parameters that exclude each other
    # (ehd_drop's S/R_ratio against eps_d/cond_d, 0 meaning "not given") then meet in
    # valid combinations often enough (drawn all at once, 38 of 40 sets were rejected)
    parts = {name: st.one_of(st.just(f.default), _inside(name, f, spec))
             for name, (f, spec) in specs(mod.Params).items() if name not in HELD}
    return st.fixed_dictionaries(parts)


@pytest.mark.parametrize("case", CASES)
def test_random_valid_inputs_run_a_few_steps(case):
    """Random valid parameter sets of ``case`` run 3 steps with the particle count kept and
    every field finite; at least one draw of the case must get past its consistency check
    and run, so the test cannot pass having run nothing."""
    mod = get_case(case)
    ran = []

    # no shrinking/explain phases: their tracer makes each stepped run ~100x slower
    @settings(max_examples=EXAMPLES, deadline=None, derandomize=True, database=None,
              phases=[Phase.explicit, Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(_strategy(case))
    def check(values):
        values = dict(values, resolution=SMALL[case])
        TALLY["valid_tried"] += 1
        try:
            params = resolve(mod.Params, values)
        except ConfigError:
            TALLY["valid_rejected_named_error"] += 1
            assume(False)        # an inconsistent combination, rejected with a named error
        try:
            n0, n, steps, bad = _run_small(mod, params)
        except BaseException:
            TALLY["crashed"] += 1
            raise
        assert n == n0 and not bad
        assert steps == (3 if mod.TIME_DEPENDENT else 0)
        TALLY["valid_ran"] += 1
        ran.append(values)
    check()
    assert ran, f"{case}: every drawn parameter set was rejected; nothing ran"


def _run_small(mod, params):
    """Build and run 3 steps; (particles before, after, steps, names of non-finite fields)."""
    sim = mod.build(params)
    n0 = sim.model.particles.n
    if mod.TIME_DEPENDENT:
        sim.max_steps = 3
        sim.run()
    p = sim.model.particles
    bad = [name for name, a in [("x", p.x), ("v", p.v), ("p", p.p)] + list(p.fields.items())
           if not np.all(np.isfinite(a))]
    return n0, p.n, sim.model.step_count, bad


def test_extreme_property_ratio_is_a_named_error():
    """Found by the fuzzing: cond_b = 2e-232 against cond_d = 0.46 made the potential's
    AMG hierarchy lose its coarse diagonals; such ratios are rejected up front."""
    mod = get_case("ehd_drop")
    with pytest.raises(ConfigError, match="cond_d.*cond_b.*outside"):
        resolve(mod.Params, {"preset": "sd2", "cond_b": 2e-232, "cond_d": 0.46,
                             "eps_d": 0.99})
    with pytest.raises(ConfigError, match="eps_d.*eps_b"):
        resolve(mod.Params, {"S": 1e7, "R_ratio": 1.0})


def test_column_height_off_the_lattice_is_a_named_error():
    """Found by the fuzzing: a hydrostatic column whose height is not a whole number of
    spacings put a row of particles beyond the top wall, and the PPE's CG diverged."""
    mod = get_case("hydrostatic")
    with pytest.raises(ConfigError, match="'H'.*'width'.*whole number"):
        resolve(mod.Params, {"width": 4 / 3, "resolution": 10})
    resolve(mod.Params, {"width": 0.5, "H": 1.0, "resolution": 10})


def test_unset_material_values_fall_back_to_the_preset_and_zero_is_honoured():
    """ehd_drop's material values are unset (None) by default and take the preset's; a
    value given, zero included, is used or rejected with a named error, never replaced."""
    from sphehd.cases import ehd_drop
    mod = get_case("ehd_drop")
    p = resolve(mod.Params, {})
    assert p.cond_b is None and ehd_drop.materials(p)[3] == 20.0
    assert resolve(mod.Params, {"cond_b": "preset"}).cond_b is None
    with pytest.raises(ConfigError, match="'cond_b' = 0.0 S/m.*mode=perfect"):
        resolve(mod.Params, {"cond_b": 0})
    perfect = resolve(mod.Params, {"cond_b": 0, "cond_d": 0, "mode": "perfect"})
    assert ehd_drop.materials(perfect)[1:4:2] == (0.0, 0.0)
    with pytest.raises(ConfigError, match="'eps_b'"):
        resolve(mod.Params, {"eps_b": 0})
    # no circulation direction is judged where theory gives none (R = S)
    assert "circulation" not in [t.metric for t in ehd_drop.tolerances(perfect)]
    assert "circulation" in [t.metric for t in ehd_drop.tolerances(p)]
