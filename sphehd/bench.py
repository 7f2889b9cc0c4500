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

from .cases import get_case
from .output import atomic_write_bytes
from .params import ConfigError, resolve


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
    "tc_migration": {},                   # heat + Marangoni + PPE per step
    # SD1 as a sphere on an octant of its box (3D): n particles at resolution 2 n^(1/3)
    "ehd_drop_3d": {"case": "ehd_drop", "dim": 3, "symmetry": "octant"},
}


def _rss_bytes():
    """Current resident set size (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError):
        return 0


def _peak_rss_bytes():
    import resource
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def time_size(n_target, steps, repeats, case="taylor_green"):
    params = dict(BENCH_CASES[case])
    mod = get_case(params.pop("case", case))
    if params.get("dim", 2) == 3:
        res = max(16, 2 * int(round(n_target ** (1 / 3))))
    else:
        res = max(16, int(round(np.sqrt(n_target))))
    rss0 = _rss_bytes()
    sim = mod.build(resolve(mod.Params, {"resolution": res, **params}))
    m = sim.model
    first = m.step()               # warm-up (compilation, AMG setup)
    per_step, stages, iters = [], [], []
    rebuilds = 0
    for _ in range(repeats):
        before = dict(m.timings)
        t0 = time.perf_counter()
        for _ in range(steps):
            info = m.step()
            iters.append({si.name: si.iterations for si in info.solves})
            rebuilds += sum(si.rebuilt for si in info.solves)
        wall = (time.perf_counter() - t0) / steps
        per_step.append(wall)
        st = {k: (m.timings[k] - before.get(k, 0.0)) / steps for k in m.timings}
        st["python_other"] = wall - sum(st.values())
        stages.append(st)
    # Rebuilds of the AMG hierarchies are rare (SPEC 4 rule in sphehd.linalg); the
    # median hides them, the mean over all timed steps does not.
    setup_first = sum(si.setup_s for si in first.solves)
    med = statistics.median(per_step)
    k = per_step.index(sorted(per_step)[len(per_step) // 2])
    peak = _peak_rss_bytes()
    return {"particles": m.particles.n, "resolution": res, "steps": steps * repeats,
            "wall_s_per_step_median": med, "wall_s_per_step_all": per_step,
            "wall_s_per_step_mean": statistics.fmean(per_step),
            "amg_setup_s_first_step": setup_first,
            "amg_rebuilds_in_timed_steps": rebuilds,
            "memory_peak_bytes_per_particle": (peak - rss0) / m.particles.n if peak else None,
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


def time_size_process(n_target, steps, repeats, case, threads=None):
    """:func:`time_size` in a fresh process, so that the memory peak belongs to this size
    alone (peak RSS minus the RSS after the imports)."""
    env = dict(os.environ)
    if threads:
        env["NUMBA_NUM_THREADS"] = str(int(threads))
    out = subprocess.run([sys.executable, "-m", "sphehd.bench", "--one", case, str(n_target),
                          str(steps), str(repeats)], env=env, capture_output=True, text=True)
    if out.returncode != 0:
        raise RuntimeError(f"bench of {case} at {n_target} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


PEER_NOTE = (
    "Both codes run the Taylor-Green vortex at Re = 100 in a periodic unit box with the "
    "same particle count, step count and thread count, one PPE solve per step. "
    "PySPH (its own example, pysph.examples.taylor_green): quintic spline with h = dx "
    "(support 3 dx, about 25 neighbours); 'isph' assembles the PPE in compiled code and "
    "solves it with SciPy's BiCGSTAB on one thread; 'sisph' runs "
    "Jacobi-type sweeps to a loose tolerance (0.05) inside its compiled kernels; both "
    "take dt = 0.125 h^2/nu. sphehd: Wendland C2 with h = 1.5 dx (support 3 dx, about 25 "
    "neighbours: the same support), periodic images, PPE by CG with an AMG V-cycle to rtol "
    "1e-5, particle shifting; its dt comes from its own CFL/viscous bounds. Rates are "
    "real particles x steps / time-stepping seconds (no set-up, no compile, no output); "
    "sphehd's include the AMG rebuild that falls inside the 20 steps. PySPH runs with "
    "OMP_WAIT_POLICY=passive and OPENBLAS_NUM_THREADS=1 (its README's advice).")


def _default_peer_dir():
    from pathlib import Path
    env = os.environ.get("SPHEHD_PYSPH_DIR")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "shared" / "peers" / "pysph"


def _pysph_run(python, peer_dir, workdir, scheme, nx, steps, threads):
    jpath = os.path.join(workdir, f"tg_{scheme}_{nx}_{threads}.json")
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), OMP_WAIT_POLICY="passive",
               OPENBLAS_NUM_THREADS="1", HOME=os.path.join(workdir, "home"))
    os.makedirs(env["HOME"], exist_ok=True)
    cmd = [str(python), os.path.join(str(peer_dir), "run_case.py"), "--module",
           "pysph.examples.taylor_green", "--app", "TaylorGreen", "--json", jpath, "--",
           "--scheme", scheme, "--nx", str(nx), "--max-steps", str(steps), "--openmp",
           "--pfreq", "1000000", "-d", os.path.join(workdir, f"out_{scheme}_{nx}")]
    out = subprocess.run(cmd, cwd=workdir, env=env, capture_output=True, text=True)
    if out.returncode != 0 or not os.path.exists(jpath):
        raise RuntimeError(f"PySPH {scheme} nx={nx} failed:\n{(out.stdout + out.stderr)[-1500:]}")
    with open(jpath) as f:
        r = json.load(f)
    n = sum(r["n_real"].values())
    return {"particles": n, "steps": r["steps"], "loop_s": r["loop_s"], "dt": r["dt"],
            "particle_steps_per_s": n * r["steps"] / r["loop_s"]}


def peer_pysph(sizes=(10000, 40000), steps=20, repeats=3, threads=(1, 2), python=None,
               peer_dir=None, schemes=("isph", "sisph")):
    """Side-by-side Taylor-Green throughput of sphehd and PySPH, runs interleaved so
    that machine load hits both alike. Returns the result dict (also printed)."""
    peer_dir = _default_peer_dir() if peer_dir is None else peer_dir
    python = python or os.environ.get("SPHEHD_PYSPH_PYTHON") or \
        os.path.join(str(peer_dir), ".venv", "bin", "python")
    if not os.path.exists(os.path.join(str(peer_dir), "run_case.py")):
        raise ConfigError(f"--peer-dir: PySPH peer scripts (run_case.py) not found in "
                          f"{peer_dir} (set --peer-dir or SPHEHD_PYSPH_DIR)")
    if not os.path.exists(str(python)):
        raise ConfigError(f"--peer-python: no PySPH python at {python}: run the peer's "
                          "setup.sh, then pass --peer-python or set SPHEHD_PYSPH_PYTHON")
    rows = []
    with tempfile.TemporaryDirectory() as work:
        # compile PySPH's generated code once per scheme (not timed)
        for sch in schemes:
            _pysph_run(python, peer_dir, work, sch, 20, 1, 1)
        for n in sizes:
            nx = int(round(np.sqrt(n)))
            for t in threads:
                runs = {sch: [] for sch in ("sphehd",) + tuple(schemes)}
                for _ in range(repeats):
                    r = time_size_process(nx * nx, steps, 1, "taylor_green", threads=t)
                    runs["sphehd"].append({"particles": r["particles"], "steps": steps,
                                           "particle_steps_per_s": r["particle_steps_per_s"]})
                    for sch in schemes:
                        runs[sch].append(_pysph_run(python, peer_dir, work, sch, nx, steps, t))
                row = {"nx": nx, "threads": t}
                for code, rs in runs.items():
                    row[code] = {"particles": rs[0]["particles"],
                                 "particle_steps_per_s_median": statistics.median(
                                     x["particle_steps_per_s"] for x in rs),
                                 "all": [x["particle_steps_per_s"] for x in rs]}
                    if "dt" in rs[0]:
                        row[code]["dt"] = rs[0]["dt"]
                best = max(schemes, key=lambda k: row[k]["particle_steps_per_s_median"])
                row["pysph_fastest"] = best
                row["ratio_vs_fastest_pysph"] = (row["sphehd"]["particle_steps_per_s_median"]
                                                 / row[best]["particle_steps_per_s_median"])
                rows.append(row)
                print(f"# N={nx * nx} threads={t}: sphehd "
                      f"{row['sphehd']['particle_steps_per_s_median']:.3g} p-steps/s, " +
                      ", ".join(f"pysph {k} {row[k]['particle_steps_per_s_median']:.3g}"
                                for k in schemes) +
                      f"; ratio to {best}: {row['ratio_vs_fastest_pysph']:.2f}",
                      file=sys.stderr, flush=True)
    # SPEC 12: each code in its best configuration (thread count) at each size
    best = []
    for nx in sorted({r["nx"] for r in rows}):
        rs = [r for r in rows if r["nx"] == nx]
        ours = max(rs, key=lambda r: r["sphehd"]["particle_steps_per_s_median"])
        theirs = max(((r, k) for r in rs for k in schemes),
                     key=lambda rk: rk[0][rk[1]]["particle_steps_per_s_median"])
        a = ours["sphehd"]["particle_steps_per_s_median"]
        b = theirs[0][theirs[1]]["particle_steps_per_s_median"]
        best.append({"particles": nx * nx, "sphehd_threads": ours["threads"],
                     "sphehd_particle_steps_per_s": a, "pysph_scheme": theirs[1],
                     "pysph_threads": theirs[0]["threads"], "pysph_particle_steps_per_s": b,
                     "ratio": a / b})
        print(f"# best configurations, N={nx * nx}: sphehd ({ours['threads']} threads) "
              f"{a:.3g} / PySPH {theirs[1]} ({theirs[0]['threads']} threads) {b:.3g} "
              f"= {a / b:.2f}x", file=sys.stderr, flush=True)
    return {"machine": machine(), "steps": steps, "repeats": repeats, "fairness": PEER_NOTE,
            "rows": rows, "best": best}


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


def plot_scaling(result, path):
    """Log-log time per step against particle count per case, with the N^1 line through
    each case's smallest size (issue 7's scaling plot)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    for case in dict.fromkeys(r["case"] for r in result["sizes"]):
        rows = sorted((r for r in result["sizes"] if r["case"] == case),
                      key=lambda r: r["particles"])
        n = np.array([r["particles"] for r in rows], float)
        t = np.array([r["wall_s_per_step_median"] for r in rows])
        expo = result.get("scaling_exponent_by_case", {}).get(case)
        lab = case + (f" (N^{expo:.2f})" if expo is not None else "")
        line, = ax.loglog(n, t * 1e3, "o-", label=lab)
        ax.loglog(n, t[0] * 1e3 * n / n[0], ":", color=line.get_color(), lw=1)
    ax.set_xlabel("particles N")
    ax.set_ylabel("wall time per step [ms]")
    m = result["machine"]
    ax.set_title(f"{m['cores']} cores, {m['numba_threads']} Numba threads; dotted: N^1",
                 fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(sizes=(10000, 40000, 160000), steps=5, repeats=3, json_path=None,
         cases=("taylor_green",), compare_path=None, threads=None, startup_times=True,
         plot_path=None):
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
            rows.append(dict(time_size_process(n, steps, repeats, case, threads), case=case))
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
        atomic_write_bytes(json_path, (text + "\n").encode())
    if plot_path:
        plot_scaling(result, plot_path)
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 6 and sys.argv[1] == "--one":
        import importlib
        importlib.import_module("sphehd.cases")   # imports belong to the baseline
        _r = time_size(int(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5]), sys.argv[2])
        print(json.dumps(_r))
        sys.exit(0)
    sys.exit(main())
