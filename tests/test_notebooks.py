"""Every notebook runs top to bottom and shows its pictures."""

from __future__ import annotations

from pathlib import Path

import jupytext
import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.ipynb"))


def test_notebooks_are_present_and_stored_without_outputs() -> None:
    assert {p.stem for p in NOTEBOOKS} >= {
        "01_perception",
        "02_planning",
        "03_locomotion",
        "04_recordings",
    }
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        assert all(not cell.get("outputs") for cell in nb.cells if cell.cell_type == "code"), (
            path.name
        )
        text = path.with_suffix(".py")
        assert text.is_file(), f"{path.name} has no paired .py text form"
        paired = jupytext.read(text)
        code = [c.source for c in nb.cells if c.cell_type == "code"]
        assert code == [c.source for c in paired.cells if c.cell_type == "code"], (
            f"{path.name} and {text.name} differ: run `jupytext --sync {text}`"
        )


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs_and_draws(path: Path, tmp_path: Path) -> None:
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()
    images = [
        output
        for cell in nb.cells
        if cell.cell_type == "code"
        for output in cell.get("outputs", [])
        if "image/png" in output.get("data", {})
    ]
    assert images, f"{path.name} drew no picture"
