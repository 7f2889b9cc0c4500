"""Benchmark: step time of ``taylor_green`` (and ``laplace``, ``ehd_drop``) at several sizes, per stage, as JSON.

    sphehd bench [--sizes 10000,40000,160000] [--steps 5] [--repeats 3] [--json FILE]
                 [--cases taylor_green,laplace,ehd_drop]
    python -m sphehd.bench

For each size: median wall seconds per step over ``repeats`` timed blocks of ``steps``
steps after one warm-up step, seconds per stage per step, Krylov iterations of each
solve per step; and
the start-up time (process start to the first completed step) with a cold Numba cache
(a fresh cache folder) and with a warm one, each measured in a new process.
Timings use the same numerics as validation runs (SPEC 12).
"""
from __future__ import annotations

import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np


def machine():
    import numba
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "numba_threads": numba.get_num_threads(),
            "python": platform.python_version(), "numba": numba.__version__}


BENCH_CASES = {
    "taylor_green": {},
    "laplace": {"rho_d": 100.0},          # two phases, density ratio 10
    "ehd_drop": {},                       # SD1: potential solve + PPE per step
}


def time_size(n_target, steps, repeats, case="taylor_green"):
    from .cases import get_case
    from .params import resolve
    mod = get_case(case)
    res = max(16, int(round(np.sqrt(n_target))))
    sim = mod.build(resolve(mod.Params, {"resolution": res, **BENCH_CASES[case]}))
    m = sim.model
    m.step()                       # warm-up (compilation, AMG setup)
    per_step, stages, iters = [], [], []
    for _ in range(repeats):
        before = dict(m.timings)
        t0 = time.perf_counter()
        for _ in range(steps):
            info = m.step()
            iters.append({si.name: si.iterations for si in info.solves})
        wall = (time.perf_counter() - t0) / steps
        per_step.append(wall)
        st = {k: (m.timings[k] - before.get(k, 0.0)) / steps for k in m.timings}
        st["python_other"] = wall - sum(st.values())
        stages.append(st)
    med = statistics.median(per_step)
    k = per_step.index(sorted(per_step)[len(per_step) // 2])
    return {"particles": m.particles.n, "resolution": res, "steps": steps * repeats,
            "wall_s_per_step_median": med, "wall_s_per_step_all": per_step,
            "stage_s_per_step": {k2: round(v, 6) for k2, v in stages[k].items()},
            "ppe_iterations_median": statistics.median(it["ppe"] for it in iters),
            "iterations_median": {name: statistics.median(it[name] for it in iters)
                                  for name in iters[0]},
            "particle_steps_per_s": m.particles.n / med}


_START = r"""
import time, sys
t0 = float(sys.argv[1])
from sphehd.cases import taylor_green as tg
from sphehd.params import resolve
sim = tg.build(resolve(tg.Params, {"resolution": 40}))
sim.model.step()
print(time.time() - t0)
"""


def startup(cache_dir):
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    out = subprocess.run([sys.executable, "-c", _START, repr(time.time())], env=env,
                         capture_output=True, text=True, check=True)
    return float(out.stdout.strip().splitlines()[-1])


def compare(new: dict, old: dict) -> str:
    """Lines of new/old ratios of the median step time (and per stage) for the rows that
    both results have (same case and particle count within 2 %)."""
    lines = ["# ratios new/old of the median wall time per step (< 1: faster)"]
    for r in new["sizes"]:
        for o in old.get("sizes", []):
            if o.get("case", "taylor_green") == r["case"] and \
                    abs(o["particles"] - r["particles"]) <= 0.02 * r["particles"]:
                ratio = r["wall_s_per_step_median"] / o["wall_s_per_step_median"]
                st = ", ".join(
                    f"{k} {r['stage_s_per_step'][k] / o['stage_s_per_step'][k]:.2f}"
                    for k in r["stage_s_per_step"]
                    if o["stage_s_per_step"].get(k, 0) > 1e-6 and k in o["stage_s_per_step"])
                lines.append(f"{r['case']} {r['particles']}: {ratio:.2f} ({st})")
    return "\n".join(lines)


def main(sizes=(10000, 40000, 160000), steps=5, repeats=3, json_path=None,
         cases=("taylor_green",), compare_path=None, threads=None, startup_times=True):
    if threads:
        import numba
        numba.set_num_threads(int(threads))
    startup_s = None
    if startup_times:
        with tempfile.TemporaryDirectory() as cache:
            cold = startup(cache)
            warm = [startup(cache) for _ in range(3)]
        startup_s = {"cold_cache": cold, "warm_cache_median": statistics.median(warm)}
    result = {"machine": machine(), "case": cases[0], "startup_s": startup_s, "sizes": []}
    for case in cases:
        rows = []
        for n in sizes:
            rows.append(dict(time_size(n, steps, repeats, case), case=case))
            print(f"# {case}: {rows[-1]['particles']} particles: "
                  f"{1e3 * rows[-1]['wall_s_per_step_median']:.1f} ms/step", file=sys.stderr)
        result["sizes"].extend(rows)
        if len(rows) >= 2:
            result.setdefault("scaling_exponent_by_case", {})[case] = float(np.polyfit(
                np.log([r["particles"] for r in rows]),
                np.log([r["wall_s_per_step_median"] for r in rows]), 1)[0])
    if "scaling_exponent_by_case" in result:
        result["scaling_exponent"] = result["scaling_exponent_by_case"][cases[0]]
    text = json.dumps(result, indent=2)
    print(text)
    if compare_path:
        with open(compare_path) as f:
            print(compare(result, json.load(f)))
    if json_path:
        from .output import atomic_write_bytes
        atomic_write_bytes(json_path, (text + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
