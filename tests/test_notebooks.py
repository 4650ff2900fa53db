"""Every notebook runs top to bottom in its short mode (HANDOVER_SHORT=1) and shows its results."""

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

pytestmark = pytest.mark.slow  # simulation-heavy, training or notebooks

NOTEBOOKS = Path(__file__).resolve().parents[1] / "notebooks"


@pytest.mark.parametrize("name, expected", [
    ("01_station.ipynb", {"target X_WT": 1}),
    ("02_grasp_recognition.ipynb", {"leave-individuals-out": 1, "p_m =": 6}),
    ("03_train_and_evaluate.ipynb", {"closed-loop run recorded to": 1}),
])
def test_notebook_runs_in_short_mode(monkeypatch, name, expected):
    monkeypatch.setenv("HANDOVER_SHORT", "1")
    monkeypatch.setenv("MPLBACKEND", "Agg")
    notebook = nbformat.read(NOTEBOOKS / name, as_version=4)
    NotebookClient(notebook, timeout=900, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOKS)}}).execute()
    outputs = "".join(o.get("text", "") for cell in notebook.cells if cell.cell_type == "code"
                      for o in cell.get("outputs", []))
    for text, count in expected.items():
        assert outputs.count(text) == count, f"{name}: expected {count} x {text!r} in the outputs"
