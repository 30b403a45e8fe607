"""Plug-ins: the docs' complete plug-in runs through search, resume, compare, show and table;
names resolve in one order; bad names stop before anything is written."""

import csv
import re
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from mjxcpg.algorithms import registry
from mjxcpg.cli.main import main
from mjxcpg.errors import UsageError

DOC = Path(__file__).resolve().parents[2] / "docs" / "plugins.md"
FAST = ["--backend", "native", "--horizon", "5"]
NAME = "my_optimiser:LocalSearch"


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """The docs' plug-in, saved as my_optimiser.py on sys.path (the exact code of the page)."""
    code = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)
    (tmp_path / "my_optimiser.py").write_text(code)
    monkeypatch.syspath_prepend(str(tmp_path))
    registry.resolve.cache_clear()
    yield tmp_path
    registry.resolve.cache_clear()


def _quadratic(u):
    return {"reward": -np.sum((np.asarray(u) - 0.3) ** 2, axis=1)}


def test_the_docs_plugin_searches_and_resumes_exactly(plugin, tmp_path):
    from mjxcpg.algorithms import make
    from mjxcpg.search.loop import run_search

    opts = {"batch_size": 10}
    whole = run_search(make(NAME, 3, **opts), _quadratic, 40, 0, tmp_path / "whole")
    run_search(make(NAME, 3, **opts), _quadratic, 20, 0, tmp_path / "cut")
    resumed = run_search(make(NAME, 3, **opts), _quadratic, 40, 0, tmp_path / "cut", resume=True)
    assert np.array_equal(whole.U, resumed.U) and np.array_equal(whole.reward, resumed.reward)
    assert whole.reward.max() > _quadratic(np.full((1, 3), 0.5))["reward"][0]  # it climbs
    assert whole.meta["algorithm"] == NAME
    assert whole.meta["algorithm_source"] == {"module": "my_optimiser", "class": "LocalSearch"}


def test_the_docs_plugin_runs_a_comparison_shown_and_tabulated(plugin, tmp_path, capsys):
    out = tmp_path / "cmp"
    argv = ["compare", "--algos", f"random,{NAME}", "--budget", "20", *FAST, "--out", str(out)]
    assert main(argv) == 0
    capsys.readouterr()
    assert (out / "my_optimiser-LocalSearch" / "seed_0" / "meta.json").is_file()
    rows = list(csv.DictReader((out / "counts.csv").open()))
    assert {r["algorithm"] for r in rows} == {"random", NAME}
    assert main(["show", str(out)]) == 0
    assert NAME in capsys.readouterr().out
    assert main(["table", str(out), "--out", str(tmp_path / "t.csv")]) == 0
    names = {r["algorithm"] for r in csv.DictReader((tmp_path / "t.csv").open())}
    assert names == {"random", NAME}


@pytest.mark.parametrize(
    "name, needle",
    [
        ("nosuchmodule_xyz:Opt", "module 'nosuchmodule_xyz' does not import"),
        ("my_optimiser:Missing", "module 'my_optimiser' has no 'Missing'"),
        ("my_optimiser:LocalOptions", "is not an mjxcpg.algorithms.Algorithm subclass"),
        ("os:getcwd", "'os:getcwd' is not an mjxcpg.algorithms.Algorithm subclass"),
        ("nope", "unknown algorithm 'nope'"),
    ],
)
def test_a_bad_name_is_one_error_line_exit_2_and_nothing_written(
    plugin, tmp_path, capsys, name, needle
):
    out = tmp_path / "run"
    assert main(["search", "--algo", name, "--budget", "10", *FAST, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mjxcpg: error: ") and needle in err[0]
    assert not out.exists()


def _entry_points(monkeypatch, *eps):
    def fake(group=None):
        return [e for e in eps if e.group == group]

    monkeypatch.setattr(registry.metadata, "entry_points", fake)
    registry.resolve.cache_clear()


def test_an_entry_point_names_a_plugin(plugin, monkeypatch):
    ep = metadata.EntryPoint("local", "my_optimiser:LocalSearch", registry.ENTRY_POINT_GROUP)
    _entry_points(monkeypatch, ep)
    assert registry.resolve("local").__name__ == "LocalSearch"
    assert registry.make("local", 2).name == "local"
    assert registry.check_name("local") == "local"


@pytest.mark.parametrize("name", ["ga", "evosax:SNES"])
def test_an_entry_point_that_clashes_is_an_error_naming_both(plugin, monkeypatch, name):
    ep = metadata.EntryPoint(name, "my_optimiser:LocalSearch", registry.ENTRY_POINT_GROUP)
    _entry_points(monkeypatch, ep)
    with pytest.raises(UsageError, match=re.escape(f"entry point {name!r}")) as err:
        registry.resolve("an-unknown-name")
    assert "my_optimiser:LocalSearch" in str(err.value)
    assert ("built-in" if name == "ga" else "reserved family") in str(err.value)


def test_built_in_names_come_first_and_directories_are_safe():
    assert registry.resolve("ga") is registry.BUILTIN["ga"]
    assert registry.dir_name("evosax:SNES") == "evosax-SNES"
    assert registry.dir_name("bo-level") == "bo-level"
    assert registry.dir_name("a.b:C") == "a.b-C"
