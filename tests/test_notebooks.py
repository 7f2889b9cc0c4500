"""The notebooks run end to end at their small test size (SPHEHD_NOTEBOOK_TEST=1): the
code cells are executed in order in one namespace, in a temporary folder."""
import json
import os
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("*.ipynb"))


def test_there_are_four_notebooks():
    assert [p.stem for p in NOTEBOOKS] == ["01_quickstart", "02_ehd_drop", "03_thermocapillary",
                                           "04_your_own_problem"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, tmp_path, monkeypatch):
    nb = json.loads(path.read_text())
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            assert not cell.get("outputs"), f"{path.name}: committed with outputs"
    monkeypatch.setenv("SPHEHD_NOTEBOOK_TEST", "1")
    monkeypatch.chdir(tmp_path)
    ns = {"__name__": "__main__"}
    for k, cell in enumerate(c for c in nb["cells"] if c["cell_type"] == "code"):
        code = "".join(cell["source"])
        exec(compile(code, f"{path.name}[cell {k}]", "exec"), ns)
    import matplotlib.pyplot as plt
    plt.close("all")
    assert os.listdir(tmp_path / "runs")
