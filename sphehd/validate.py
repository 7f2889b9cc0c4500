"""Validation report: run the validation cases and write ``report.md`` and a
self-contained ``report.html`` (figures embedded as base64 PNG; standard-library
templating).

    sphehd validate --quick --out runs/validate          # the CI sizes, a few minutes
    sphehd validate --cases laplace,ehd_drop --out DIR    # the issues' sizes (hours)

Per case: the setup in one line (its docstring's first line), every metric of its
tolerance table beside the reference and the bound with pass/fail, run time, version, and
a figure of its main series when it has one. The quick sizes are those of the fast tests;
their tolerances are the issue's full-size bounds, so a quick run may show FAIL where the
size is too coarse for the bound: the report says at which size each bound applies.
"""
from __future__ import annotations

import base64
import datetime
import html
import io
import time
from pathlib import Path

from . import __version__

# (case, quick overrides, full overrides, series column to plot)
PLAN = [
    ("poiseuille", {"resolution": 20}, {"resolution": 40}, None),
    ("couette", {"resolution": 20}, {"resolution": 40}, "u_mid"),
    ("taylor_green", {"resolution": 50}, {"resolution": 100}, "kinetic_energy"),
    ("lid_cavity", {"resolution": 40}, {"resolution": 100}, None),
    ("hydrostatic", {"resolution": 20}, {"resolution": 40}, "p_l2_error"),
    ("laplace", {"resolution": 40, "t_end": 0.5}, {"resolution": 100}, "dp"),
    ("hysing", {"resolution": 32, "t_end": 0.5}, {"resolution": 80}, "rise_velocity"),
    ("ehd_layers", {"resolution": 40}, {"resolution": 100}, None),
    ("ehd_cylinder", {"resolution": 128}, {"resolution": 512}, None),
    ("ehd_drop", {"resolution": 40, "t_end": 20.0, "steady_stop": False},
     {"resolution": 240}, "D"),
    ("ehd_couette", {"resolution": 24, "t_end": 0.5}, {"resolution": 100}, "D"),
    ("marangoni_static", {"resolution": 32}, {"resolution": 128}, None),
    ("tc_migration", {"resolution": 32, "t_end": 0.03}, {"resolution": 96}, "U_over_Ur"),
    ("ehd_tc", {"resolution": 32, "t_end": 0.05}, {"resolution": 120}, "D_field"),
]


def _figure(series, key):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    x = "t_over_tr" if "t_over_tr" in series else "t"
    if key not in series or x not in series or len(series[key]) < 2:
        return None
    fig, ax = plt.subplots(figsize=(4.5, 2.6))
    ax.plot(series[x], series[key])
    ax.set_xlabel(x)
    ax.set_ylabel(key)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=80)
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def run_validation(out, quick=True, cases=None):
    from .cases import get_case
    from .runner import run_case
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for case, q, full, key in PLAN:
        if cases and case not in cases:
            continue
        over = q if quick else full
        t0 = time.perf_counter()
        res = run_case(case, over, out=out / case, overwrite=True, quiet=True)
        sim = res.pop("_sim")
        doc = (get_case(case).__doc__ or "").strip().splitlines()[0]
        rows.append({"case": case, "setup": doc, "params": over, "status": res["status"],
                     "reason": res["reason"], "checks": res["tolerances"],
                     "wall_s": time.perf_counter() - t0, "n": res["n_particles"],
                     "figure": _figure(sim.series, key) if key else None})
    write_report(out, rows, quick)
    return rows


def _fmt(v):
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def write_report(out, rows, quick):
    from .output import atomic_write_bytes
    stamp = datetime.datetime.now().strftime("%Y-%m-%d %H:%M")
    head = (f"sphehd {__version__} validation report ({'quick: CI sizes' if quick else 'full'}"
            f"), {stamp}")
    md = [f"# {head}", ""]
    h = [f"<html><head><meta charset='utf-8'><title>{html.escape(head)}</title>"
         "<style>body{font-family:sans-serif;max-width:60em;margin:auto}"
         "td,th{padding:2px 8px;border-bottom:1px solid #ddd}.PASS{color:green}"
         ".FAIL{color:#b00}</style></head><body>", f"<h1>{html.escape(head)}</h1>"]
    npass = sum(c["passed"] for r in rows for c in r["checks"])
    ntot = sum(len(r["checks"]) for r in rows)
    note = (" The quick sizes are below the sizes at which the bounds apply (column 'at'), so"
            " a FAIL here says the bound is not met at the CI size, not that the case fails at"
            " its validation size; docs/status.md has the full-size numbers." if quick else "")
    md.append(f"{npass} of {ntot} checks pass.{note}\n")
    h.append(f"<p>{npass} of {ntot} checks pass.{html.escape(note)}</p>")
    for r in rows:
        title = f"{r['case']}: {r['status']}"
        md += [f"## {title}", "", r["setup"], "",
               f"{r['n']} particles, {r['wall_s']:.1f} s, overrides {_fmt(r['params'])}"
               + (f"; {r['reason']}" if r["reason"] else ""), "",
               "| metric | value | reference | bound | at | result |",
               "|---|---|---|---|---|---|"]
        h += [f"<h2>{html.escape(title)}</h2><p>{html.escape(r['setup'])}</p>",
              f"<p>{r['n']} particles, {r['wall_s']:.1f} s, overrides "
              f"{html.escape(_fmt(r['params']))}{html.escape('; ' + r['reason']) if r['reason'] else ''}</p>",
              "<table><tr><th>metric</th><th>value</th><th>reference</th><th>bound</th>"
              "<th>at</th><th>result</th></tr>"]
        for c in r["checks"]:
            res = "PASS" if c["passed"] else "FAIL"
            bound = f"{c['kind']} {_fmt(c['bound'])}" if c["bound"] is not None else c["kind"]
            md.append(f"| {c['metric']} | {_fmt(c['value'])} | {_fmt(c['reference'])} | "
                      f"{bound} | {c['at']} | {res} |")
            h.append(f"<tr><td>{c['metric']}</td><td>{_fmt(c['value'])}</td>"
                     f"<td>{html.escape(_fmt(c['reference']))}</td><td>{html.escape(bound)}</td>"
                     f"<td>{html.escape(c['at'])}</td><td class='{res}'>{res}</td></tr>")
        h.append("</table>")
        md.append("")
        if r["figure"]:
            h.append(f"<img src='data:image/png;base64,{r['figure']}'/>")
    h.append("</body></html>")
    atomic_write_bytes(Path(out) / "report.md", "\n".join(md).encode())
    atomic_write_bytes(Path(out) / "report.html", "\n".join(h).encode())
