"""The notebooks run, at a tiny budget, and stay jupytext percent scripts."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parent.parent / "notebooks").glob("*.py"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_runs(path, tmp_path):
    env = dict(os.environ, MPLBACKEND="Agg", MJXCPG_NB_RUN=str(tmp_path / "run"))
    env.update(MJXCPG_NB_BUDGET="60", MJXCPG_NB_HORIZON="40")
    res = subprocess.run(
        [sys.executable, str(path)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert (tmp_path / "run" / "counts.png").exists()
    assert (tmp_path / "run" / "best_walk.png").exists()


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_a_jupytext_percent_script(path):
    jupytext = pytest.importorskip("jupytext")
    nb = jupytext.read(path)
    assert nb.metadata["jupytext"]["text_representation"]["format_name"] == "percent"
    assert sum(c.cell_type == "code" for c in nb.cells) >= 5
