"""Execute each notebook top to bottom (nbclient, the current Python's kernel); each shows a figure.

Marked ``notebooks``; CI runs ``dvc repro`` first. Skipped with a message when
the pipeline's outputs are missing. The kernel starts as a user's Jupyter would
(no ``MPLBACKEND`` of the test run's): a figure a cell draws must reach the
notebook as an image output, inline.
"""

from __future__ import annotations

import os

import pytest

from tests.paths import ROOT
NOTEBOOKS = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
NEEDED = ["data/processed/friction.json", "data/processed/motor.json", "data/processed/drop/drop.csv",
          "data/processed/tune/smc_tuned.yaml", "data/processed/sim/ideal/smc.meta.json",
          "data/processed/trial/published_smc.json"]

pytestmark = pytest.mark.notebooks


def test_the_notebooks_are_there_and_the_quick_start_is_short():
    import nbformat

    assert [p.name for p in NOTEBOOKS] == ["00_quickstart.ipynb", "01_identification.ipynb",
                                           "02_control_design.ipynb", "03_results.ipynb"]
    # a new user's walk from a virtual rig to a fitted model and a trial: under 20 cells
    quick = nbformat.read(NOTEBOOKS[0], as_version=4)
    assert len(quick.cells) < 20 and "api.Rig(" in "".join(c.source for c in quick.cells)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_top_to_bottom(path):
    missing = [p for p in NEEDED if not (ROOT / p).exists()]
    if missing:
        pytest.skip(f"pipeline outputs missing ({missing[0]}): run `dvc repro` before `pytest -m notebooks`")
    import nbformat
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    assert not any(c.get("outputs") for c in nb.cells if c.cell_type == "code"), "commit notebooks without outputs"
    client = NotebookClient(nb, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}})
    env = {k: v for k, v in os.environ.items() if k != "MPLBACKEND"}
    client.execute(env=env)  # raises CellExecutionError naming the failing cell
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    images = [o for o in outputs if o.get("output_type") in ("display_data", "execute_result")
              and "image/png" in o.get("data", {})]
    assert images, f"{path.name}: no figure reached the notebook"
