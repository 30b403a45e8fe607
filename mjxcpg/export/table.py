"""Every evaluation of a run or a comparison as one flat table (CSV, or Parquet with pandas).

One row per evaluation: algorithm, seed, index, batch, every searched parameter in physical
units (named as the run's search space names them), reward, fell, steps, dx, dy, diverged, the
gait measured in the walk (walking, the stance-slide rate and scuff share, slip and the per-foot
statistics of `mjxcpg.walk.gait`, then what the soles carry: stance slide, scuff, swing, stance
time), the walking verdict at every rung of the ladder (`walking_strict`, `walking_default`,
`walking_lenient`: `mjxcpg.walk.verdict`, judged from the recorded fields; `--walking RUNG`
re-judges the `walking` column too), the gait descriptors and their grid cell (`speed`, `duty`,
`cell`: `mjxcpg.walk.descriptors`) and the wall time of the batch it was walked in. A
comparison gives the rows of every run in it, algorithm by algorithm, seed by seed.

The same command writes Optuna storage for optuna-dashboard when the file ends in .db, .sqlite
or .log (`mjxcpg.export.optuna`); this module finds the runs and checks the file for both.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from mjxcpg.errors import UsageError
from mjxcpg.export import optuna
from mjxcpg.search.context import run_problem, run_space
from mjxcpg.walk.gait import GAIT_FIELDS

# the report's outcome (under --objective walk, `reward` is the objective and `report_reward` the
# report's), then the gait measured in the walk: `walking`, what its limits on the soles read
# (`stance_slide_rate`, `scuff_share`: the larger foot's) and `slip` (the larger foot's geometric
# slip path, m) first, then the rest of gait.GAIT_FIELDS. A run recorded before 0.3 has only the
# first outcome columns.
_FIRST_GAIT = ("walking", "stance_slide_rate", "scuff_share", "slip")
RESULT_COLUMNS = (
    "reward",
    "report_reward",
    "fell",
    "steps",
    "dx",
    "dy",
    "diverged",
    *_FIRST_GAIT,
    *(f for f in GAIT_FIELDS if f not in _FIRST_GAIT),
)
TABLE_FORMATS = (".csv", ".parquet")
FORMATS = (*TABLE_FORMATS, *optuna.FORMATS)
PARQUET_EXTRA = 'pip install "mjxcpg[table]" (pandas and pyarrow)'


def _param_names(meta: dict, d: int) -> list[str]:
    """The run's parameter names in its space's order (meta.json's keys are sorted)."""
    names = list(run_space(meta).names)
    return names if len(names) == d else [f"p{i}" for i in range(d)]


def run_columns(history, walking: str | None = None) -> dict[str, np.ndarray]:
    """One run's evaluations as columns (see the module docstring); `walking`: the rung the
    `walking` column is re-judged at (None: as recorded)."""
    a = history.arrays()
    n = history.n
    params = a.get("params", np.zeros((n, 0)))
    cols: dict[str, np.ndarray] = {
        "algorithm": np.full(n, history.meta.get("algorithm", ""), dtype=object),
        "problem": np.full(n, run_problem(history.meta), dtype=object),
        "seed": np.full(n, history.meta.get("seed", -1)),
        "index": a["index"],
        "batch": a["batch"],
    }
    for j, name in enumerate(_param_names(history.meta, params.shape[1])):
        cols[name] = params[:, j]
    for name in RESULT_COLUMNS:
        if name in a:
            cols[name] = a[name]
    cols |= _ladder_columns(a, walking)
    cols |= _descriptor_columns(a)
    walls = {b.number: b.wall_time for b in history.batches}
    cols["batch_wall_s"] = np.array([walls[int(b)] for b in a["batch"]], dtype=np.float64)
    return cols


def _descriptor_columns(a: dict) -> dict[str, np.ndarray]:
    """The gait descriptors (`walk.descriptors`: speed m/s, duty) and the grid cell each walk
    falls in (`cell`, -1 where a descriptor is not finite); none for a run without their
    fields."""
    from mjxcpg.walk import descriptors

    if not set(descriptors.FIELDS) <= set(a):
        return {}
    values = descriptors.descriptors(a)
    out = {name: values[:, j] for j, name in enumerate(descriptors.NAMES)}
    return out | {"cell": descriptors.cell_of(values)}


def _ladder_columns(a: dict, walking: str | None) -> dict[str, np.ndarray]:
    """walking_<rung> for each rung of the ladder judged from the recorded fields (a rung whose
    fields a run of an earlier definition lacks is left out), and `walking` re-judged at
    `walking`'s rung where asked."""
    from mjxcpg.walk import verdict

    out = {}
    for name in verdict.RUNGS:
        try:
            out[f"walking_{name}"] = np.asarray(verdict.is_walking(a, name), bool)
        except KeyError:
            continue
    if walking is not None:
        if f"walking_{walking}" not in out:
            raise UsageError(
                f"--walking {walking}: the run was recorded under an earlier walking definition, "
                "without the fields that rung reads"
            )
        out["walking"] = out[f"walking_{walking}"]
    return out


def load_runs(path: str | os.PathLike) -> list:
    """The Histories of a run directory or of every run of a comparison directory, each with at
    least one evaluation, in the comparison's order (problem by problem in a suite, algorithm
    by algorithm, seed by seed)."""
    from mjxcpg.search.history import META_FILE, History
    from mjxcpg.study.compare.config import (
        CONFIG_FILE,
        all_runs,
        load_config,
        problem_dir,
        run_dir,
    )

    path = Path(path)
    if (path / META_FILE).exists():
        runs = [History.load(path)]
    elif (path / CONFIG_FILE).exists():
        cfg = load_config(path)
        runs = [
            History.load(p)
            for problem in cfg.problems
            for algo, seed in sorted(all_runs(cfg.of_problem(problem)), key=_by_algo(cfg))
            if (p := run_dir(problem_dir(path, cfg, problem), algo, seed)).exists()
        ]
    else:
        raise UsageError(f"{path} is neither a run nor a comparison directory")
    runs = [h for h in runs if h.n]
    if not runs:
        raise UsageError(f"{path} holds no evaluations yet")
    return runs


def collect(path: str | os.PathLike, walking: str | None = None) -> dict[str, np.ndarray]:
    """The rows of a run directory or of every run of a comparison directory; `walking`: the
    rung the `walking` column is re-judged at (None: as recorded). In a suite whose problems
    search different spaces, a parameter a problem does not search is empty (NaN) in its rows;
    any other column that differs between runs is refused."""
    runs = load_runs(path)
    parts = [run_columns(h, walking) for h in runs]
    params = {name for h in runs for name in run_space(h.meta).names}
    names = list(dict.fromkeys(k for p in parts for k in p))
    for p in parts:
        other = [k for k in names if k not in p and k not in params]
        if other:
            raise UsageError(f"{path}: runs with different columns ({names} vs {list(p)})")
    n = [len(p["index"]) for p in parts]
    return {
        k: np.concatenate([p[k] if k in p else np.full(m, np.nan) for p, m in zip(parts, n,
                                                                                   strict=True)])
        for k in names
    }  # fmt: skip


def check_out(out: str | os.PathLike) -> Path:
    """An output file ending in one of FORMATS: Parquet only where pandas and pyarrow import,
    Optuna storage only where optuna does."""
    from mjxcpg.validate import out_file

    out = out_file(out, "table")
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        accepted = f"{', '.join(FORMATS[:-1])} or {FORMATS[-1]}"
        raise UsageError(
            f"table {out}: {f'unknown extension {suffix!r}' if suffix else 'no extension'}; "
            f"the file must end in {accepted} (the last three: Optuna storage)"
        )
    if suffix in optuna.FORMATS:
        optuna.need_optuna()
    if suffix == ".parquet":
        try:
            import pandas  # noqa: F401
            import pyarrow  # noqa: F401
        except ImportError:
            raise UsageError(f"writing Parquet needs pandas and pyarrow: {PARQUET_EXTRA}") from None
    return out


def write(cols: dict[str, np.ndarray], out: str | os.PathLike) -> Path:
    """Write the columns as CSV or Parquet (by the file's suffix); returns the path."""
    out = check_out(out)
    if out.suffix.lower() in optuna.FORMATS:
        raise UsageError(f"table {out}: Optuna storage holds runs, not columns (optuna.write)")
    if out.suffix.lower() == ".parquet":
        import pandas as pd

        pd.DataFrame({k: v.tolist() for k, v in cols.items()}).to_parquet(out, index=False)
        return out
    names = list(cols)
    n = len(cols[names[0]])
    columns = [cols[k].tolist() for k in names]
    with open(out, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for i in range(n):
            w.writerow([c[i] for c in columns])
    return out


def _by_algo(cfg):
    """The sort key of (algorithm, seed) runs: algorithm by algorithm, then seed by seed."""
    return lambda run: (cfg.algos.index(run[0]), run[1])
