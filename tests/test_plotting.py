"""Plot helpers: grid interpolation is consistent, figures and animations get written."""
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import sphehd  # noqa: E402
from sphehd import plotting  # noqa: E402
from sphehd.runner import run_case  # noqa: E402


def _snap():
    from sphehd.state import lattice
    x = lattice((0, 0), (1, 1), 1 / 30)
    v = np.stack([x[:, 1] - 0.5, 0.5 - x[:, 0]], axis=1)     # solid-body rotation
    phase = (np.hypot(x[:, 0] - 0.5, x[:, 1] - 0.5) < 0.25).astype(int)
    return {"x": x, "v": v, "p": x[:, 0], "phase": phase, "vol": np.full(len(x), 1 / 900),
            "time": 0.0}


def test_grid_field_reproduces_a_linear_field_inside():
    snap = _snap()
    xs, ys, G = plotting.grid_field(snap, 2 * snap["x"][:, 0] + 1)
    X, Y = np.meshgrid(xs, ys)
    inner = (X > 0.15) & (X < 0.85) & (Y > 0.15) & (Y < 0.85)
    # Shepard sums are exact for constants; on a lattice a linear field is off by 5.5e-5
    assert np.abs(G - (2 * X + 1))[inner].max() < 1e-4


def test_interface_contour_is_the_circle():
    snap = _snap()
    fig, ax = plt.subplots()
    cs = plotting.plot_interface(ax, snap)
    seg = np.vstack(cs.allsegs[0])
    r = np.hypot(seg[:, 0] - 0.5, seg[:, 1] - 0.5)
    assert abs(r.mean() - 0.25) < 0.02
    plotting.plot_streamlines(ax, snap)
    plotting.plot_particles(ax, snap, "v")
    plt.close(fig)


def test_animation_of_a_run(tmp_path):
    out = tmp_path / "run"
    run_case("taylor_green", {"resolution": 16, "t_end": 0.2}, out=out, quiet=True,
             snapshot_every=2, vtk=False)
    run = sphehd.load(out)
    assert run["final"] is not None and run["final"]["x"].shape == (256, 2)
    gif = plotting.animate(out, field="v", fps=5)
    from PIL import Image
    with Image.open(gif) as im:
        assert im.n_frames == len(run["snapshots"]) >= 3
