"""Command line: the only place that parses command lines.

    sphehd list
    sphehd run CASE [--set KEY=VALUE ...] [--out DIR] [--overwrite] [--quiet]
               [--checkpoint-every N] [--snapshot-every N | --snapshot-dt T] [--no-vtk]
    sphehd resume RUN_DIR [--t-end T]
    sphehd bench [--sizes N,N,...] [--steps N] [--json FILE]

Exit status: 0 ok, 1 run failed (status "failed" in metrics.json), 2 invalid input,
130 interrupted by Ctrl-C (a checkpoint is written; ``sphehd resume`` continues).
"""
from __future__ import annotations

import argparse
import sys

from .params import ConfigError


def _parse_sets(items):
    out = {}
    for it in items or ():
        if "=" not in it:
            raise ConfigError(f"--set {it!r}: expected KEY=VALUE")
        k, v = it.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _code(res):
    if res.get("interrupted"):
        return 130
    return 0 if res["status"] == "ok" else 1


def main(argv=None):
    ap = argparse.ArgumentParser(prog="sphehd", description="ISPH for two-phase EHD flows")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="print the case names, one a line")
    r = sub.add_parser("run", help="run a case and write DIR/metrics.json")
    r.add_argument("case", nargs="?", default=None,
                   help="case name (or given by --config)")
    r.add_argument("--config", default=None, metavar="FILE",
                   help="TOML case file: case = NAME and a [params] table (--set overrides)")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", default=[],
                   help="set a case or numerics parameter (repeatable)")
    r.add_argument("--out", default=None, help="run folder (default runs/CASE-TIMESTAMP)")
    r.add_argument("--overwrite", action="store_true", help="allow a non-empty --out")
    r.add_argument("--quiet", action="store_true")
    r.add_argument("--params", action="store_true", help="print the case parameters and exit")
    r.add_argument("--checkpoint-every", type=int, default=0, metavar="N",
                   help="write DIR/checkpoint.npz every N steps")
    r.add_argument("--snapshot-every", type=int, default=0, metavar="N",
                   help="write a snapshot (npz + VTK) every N steps")
    r.add_argument("--snapshot-dt", type=float, default=0.0, metavar="T",
                   help="write a snapshot every T seconds of simulated time")
    r.add_argument("--no-vtk", action="store_true", help="snapshots as npz only")
    r.add_argument("--log-every", type=int, default=10, metavar="N",
                   help="write a run.log line every N steps (default 10)")
    rs = sub.add_parser("resume", help="continue a run from its checkpoint")
    rs.add_argument("run_dir")
    rs.add_argument("--t-end", type=float, default=None)
    rs.add_argument("--quiet", action="store_true")
    b = sub.add_parser("bench", help="time steps of taylor_green at several sizes (JSON)")
    b.add_argument("--sizes", default="10000,40000,160000")
    b.add_argument("--steps", type=int, default=5)
    b.add_argument("--repeats", type=int, default=3)
    b.add_argument("--json", default=None, help="also write the JSON here")
    b.add_argument("--cases", default="taylor_green",
                   help="comma-separated: taylor_green, laplace (density ratio 10)")
    args = ap.parse_args(argv)
    try:
        if args.cmd == "list":
            from .cases import CASES
            print("\n".join(CASES))
            return 0
        if args.cmd == "run":
            from .runner import run_case
            case, overrides = args.case, {}
            if args.config:
                from .config import read_case_file
                cfg_case, overrides = read_case_file(args.config)
                if case is not None and cfg_case is not None and case != cfg_case:
                    raise ConfigError(f"--config {args.config!r} is for case {cfg_case!r}, "
                                      f"not {case!r}")
                case = case or cfg_case
            if case is None:
                raise ConfigError("no case given (name it, or use --config FILE)")
            overrides.update(_parse_sets(args.set))
            args.case = case
            if args.params:
                from .cases import get_case
                from .params import specs
                for name, (f, spec) in specs(get_case(args.case).Params).items():
                    print(f"{name:<14} = {f.default!r:<12} {spec.unit:<8} "
                          f"{spec.describe():<20} {spec.doc}")
                return 0
            res = run_case(args.case, overrides, out=args.out,
                           overwrite=args.overwrite, quiet=args.quiet,
                           checkpoint_every=args.checkpoint_every,
                           snapshot_every=args.snapshot_every, snapshot_dt=args.snapshot_dt,
                           vtk=not args.no_vtk, log_every=args.log_every)
            return _code(res)
        if args.cmd == "resume":
            from .runner import resume_run
            return _code(resume_run(args.run_dir, t_end=args.t_end, quiet=args.quiet))
        if args.cmd == "bench":
            from .bench import main as bench_main
            cases = tuple(c.strip() for c in args.cases.split(","))
            from .bench import BENCH_CASES
            for c in cases:
                if c not in BENCH_CASES:
                    raise ConfigError(f"--cases: {c!r} not in {sorted(BENCH_CASES)}")
            return bench_main([int(s) for s in args.sizes.split(",")], args.steps,
                              args.repeats, args.json, cases)
    except ConfigError as e:
        print(f"sphehd: error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
