"""A field-free drop (ehd_drop's geometry and SD1 materials, E0 = 0) driven by an imposed
interface traction, to separate the flow solver's part of the EHD deformation from the
electric force's.

    python examples/imposed_traction.py --normal 0.0916 --out runs/imp-normal
    python examples/imposed_traction.py --tangential 0.05 --out runs/imp-tangential

The traction on the interface (theta from the x axis, the field axis of ehd_drop is y):

* normal, A cos 2 theta, in the balanced CSF form (:func:`surface_tension.csf_balanced`
  with A cos 2 theta in place of gamma kappa): inward at the equator, outward at the poles.
  No flow at steady state; the static normal balance on r = a (1 - D cos 2 theta) gives
  D = A a / (3 gamma).
* tangential, T sin 2 theta |grad C| e_theta (the Marangoni form): a steady Stokes
  circulation whose normal stresses deform the drop by D = T a / (6 gamma), the
  flow-driven part of SPEC V3's D_2D (Ca_E (R - S) / (3 (1 + R)^2) with
  T = 2 eps_b E0^2 (S - R) / (1 + R)^2).

Prints the final-period D (contour extents and second moments) against the theory, and
the radii of the first ring of drop and bulk particles at the equator and the poles:
a steady circulation squeezes the gap between them at its inflow
stagnation points (0.86 / 1.11 dx at T = 0.05, resolution 80, mu = 10) while the normal
traction leaves it uniform. Defaults: resolution 80, mu = 10 (Stokes), t_end 150 s.
"""
import argparse
import contextlib

import numpy as np

import sphehd
from sphehd import diagnostics as dg
from sphehd.cases import ehd_drop
from sphehd.physics.base import Term
from sphehd.physics.surface_tension import csf_balanced
from sphehd.cli import _parse_sets
from sphehd.runner import run_case, split_overrides


class ImposedTraction(Term):
    """Interface force of an imposed normal (A cos 2 theta) and tangential
    (T sin 2 theta) traction about the centre ``c``."""
    name = "imposed_traction"

    def __init__(self, A, T, c):
        self.A, self.T, self.c = float(A), float(T), np.asarray(c, dtype=float)

    def acceleration(self, model, ctx):
        nl = ctx.nl
        n = nl.n
        rel = nl.x_all - self.c
        th = np.arctan2(rel[:, 1], rel[:, 0])
        out = np.zeros((n, model.dim))
        if self.A != 0.0:
            out += csf_balanced(nl.ptr, nl.col, nl.x_all, nl.Fij, ctx.C_all,
                                self.A * np.cos(2 * th), np.ones(len(th), dtype=np.bool_),
                                ctx.vol_all, ctx.rho_all, np.ones(len(th)), n, ctx.Linv)
        if self.T != 0.0:
            t = np.stack([-np.sin(th[:n]), np.cos(th[:n])], axis=1)
            mag = np.sqrt((ctx.gradC ** 2).sum(axis=1))
            out += (self.T * np.sin(2 * th[:n]) * mag)[:, None] * t \
                / model.particles.rho[:, None]
        return out


@contextlib.contextmanager
def _with_traction(A, T):
    """ehd_drop.build with the imposed traction appended to the model's terms."""
    orig = ehd_drop.build

    def build(p, numerics=None):
        sim = orig(p, numerics)
        sim.model.terms.append(ImposedTraction(A, T, sim.case_data["center"]))
        return sim
    ehd_drop.build = build
    try:
        yield
    finally:
        ehd_drop.build = orig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0].replace("\n", " "))
    ap.add_argument("--normal", type=float, default=0.0, help="A of A cos 2 theta (N/m^2)")
    ap.add_argument("--tangential", type=float, default=0.0, help="T of T sin 2 theta (N/m^2)")
    ap.add_argument("--resolution", type=int, default=80)
    ap.add_argument("--mu", type=float, default=10.0, help="mu_d = mu_b (Pa s)")
    ap.add_argument("--t-end", type=float, default=150.0)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="further ehd_drop parameters or numerics")
    ap.add_argument("--out", default="runs/imposed-traction")
    args = ap.parse_args(argv)
    over = {"preset": "sd1", "E0": 0.0, "resolution": args.resolution, "mu_d": args.mu,
            "mu_b": args.mu, "steady_stop": False, "t_end": args.t_end}
    over.update(_parse_sets(args.set))
    params, _ = split_overrides(ehd_drop, over)
    with _with_traction(args.normal, args.tangential):
        met = run_case("ehd_drop", over, out=args.out, overwrite=True, quiet=True)
    run = sphehd.load(args.out)
    gamma = ehd_drop.materials(params)[4]
    a = params.R_drop
    theory = (args.normal * a / 3.0 + args.tangential * a / 6.0) / gamma
    m = met["metrics"]
    rings = dg.first_rows(run["final"]["x"], run["final"]["phase"], met["dx"])
    print(f"D {m['D']:.5f} (D_moments {m['D_moments']:.5f}, max {np.max(run['series']['D']):.5f}),"
          f" theory {theory:.5f}; status {met['status']}, t = {met['sim_time']:.0f} s")
    for name, (rd, rb) in rings.items():
        print(f"  {name}: drop ring {rd:.3f} dx, bulk ring {rb:.3f} dx, gap {rb - rd:.3f} dx")
    return met, theory, rings


if __name__ == "__main__":
    main()
