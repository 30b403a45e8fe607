"""A run's compact record: what `show` needs of a finished run, without its raw batches.

A study too long for one session runs in shards, and what a shard made has to outlive the
machine it ran on. A run directory holds every evaluation's parameters, fields and diagnostics
(about 0.9 MB); its record (`RECORD_FILE`, about 1 % of that) holds what the tables, tests and
figures of `show` read: the outcome records of its first `budget` evaluations (reward, the
walking verdict at every rung of the ladder, the stepping verdict, slide and skid:
`counts.OUTCOME`), and per rung the measures a count cannot show (distinct walking gaits,
coverage, QD-score and its archive, repeats), the transfer check's outcome, the CPU it ran on
and its time (walk_s: its walks'; span_s: first batch to last, the asks too), and the run's
distinct walking gaits with their exact parameters (to walk again: foot traces of the leaders'
walks). `compact(src, out)` writes the records of a
comparison's finished runs in the comparison's own layout (config.json files,
`<problem>/<algorithm>/seed_<n>/`), so that a records directory is a comparison directory:
`mjxcpg show RECORDS RUNS...` merges it with run directories and other records, and a run
found in both must hold the same outcomes.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np

from mjxcpg.errors import HistoryError, RunError
from mjxcpg.runtime.files import atomic_write, write_text
from mjxcpg.search.counts import OUTCOME, WALKING, rung_line
from mjxcpg.study.compare.config import (
    CONFIG_FILE,
    all_runs,
    load_config,
    problem_dir,
    run_dir,
)
from mjxcpg.walk import verdict

__all__ = ["RECORD_FILE", "RECORD_FORMAT", "compact", "make_record", "read_record"]

RECORD_FILE = "record.npz"
RECORD_FORMAT = "mjxcpg-record/1"
_META_KEYS = ("algorithm", "seed", "backend", "budget", "version", "machine", "model")


def make_record(history, budget: int, path: Path) -> bytes:
    """The compact record of a finished run, as the bytes of an .npz file.

    Args:
        history: the run's `History` (at least `budget` evaluations).
        budget: the comparison's budget; the record holds the first `budget` evaluations.
        path: the run directory (for its transfer check).

    Returns:
        The record's bytes (`np.savez_compressed`: "outcomes"; "archive.<rung>"; "gaits.index"
        and "gaits.params", the run's distinct walking gaits (`transfer.sets_to_check`) with
        their parameters, and where the transfer check walked them "gaits.share" and
        "gaits.transfers"; "record", a JSON text of the run's meta, wall time and per-rung
        extras).

    Raises:
        RunError: the run holds fewer than `budget` evaluations.
    """
    from mjxcpg.search.context import run_problem
    from mjxcpg.study import transfer
    from mjxcpg.study.compare.outcomes import run_extras, run_outcomes

    if history.n < budget:
        raise RunError(f"{path} holds {history.n} of {budget} evaluations: not finished")
    arrays = {"outcomes": run_outcomes(history)[:budget]}
    # the distinct walking gaits (best first, at most transfer.MAX_SETS) with their exact
    # parameters, so that the leaders' walks can be walked again without the run
    gaits = transfer.sets_to_check(history, budget)
    arrays["gaits.index"] = gaits.astype(np.int64)
    arrays["gaits.params"] = np.asarray(history["params"], np.float64)[gaits]
    checked = transfer.load(path)
    if checked is not None and checked.get("sets") == gaits.tolist():
        arrays["gaits.share"] = np.asarray(checked["share"], np.float64)
        arrays["gaits.transfers"] = np.asarray(checked["transfers"], bool)
    extras = {}
    for name in verdict.RUNGS:
        e = run_extras(history, budget, path, walking=name)
        arch = e.pop("archive")
        if arch is not None:
            arrays[f"archive.{name}"] = np.asarray(arch, np.float64)
        extras[name] = e
    made = _batches(history, budget)
    walk = sum(float(b.wall_time) for b in made)
    # from the first batch's start to the last one's end: the asks too (and any pause between a
    # run's interruption and its resumption)
    span = float(made[-1].finished_at - made[0].finished_at + made[0].wall_time) if made else 0.0
    text = {
        "format": RECORD_FORMAT,
        "meta": {k: history.meta.get(k) for k in _META_KEYS}
        | {"problem": run_problem(history.meta)},
        "evaluations": budget,
        "walk_s": walk,
        "span_s": span,
        "extras": extras,
    }
    arrays["record"] = np.asarray(json.dumps(text, sort_keys=True))
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    return buf.getvalue()


def _batches(history, budget: int) -> list:
    """The batches that made the first `budget` evaluations."""
    out, n = [], 0
    for batch in history.batches:
        if n >= budget:
            break
        out.append(batch)
        n += batch.n
    return out


def read_record(path: Path, algo: str, seed: int, walking: str | None = None):
    """A run's record read back as `load_rewards` reads a run.

    Args:
        path: the run directory holding `RECORD_FILE`.
        algo: the algorithm the record must be of.
        seed: the seed it must be of.
        walking: the rung the walking line stands for (default: the default rung).

    Returns:
        (outcomes, extras, text): the outcome records with the walking line at `walking`, that
        rung's `run_extras` (its archive included; transfers None at another rung than the
        default, where the check did not walk), and the record's JSON text (meta, wall time)
        with "gaits": the distinct walking gaits' arrays (index, params; share, transfers).

    Raises:
        HistoryError: the file is unreadable, of another format, or of another run.
    """
    file = Path(path) / RECORD_FILE
    try:
        with np.load(file, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
        text = json.loads(str(arrays.pop("record")))
    except (OSError, ValueError, KeyError, zipfile.BadZipFile) as err:
        raise HistoryError(f"{file} is not a readable run record: {err}") from None
    if text.get("format") != RECORD_FORMAT:
        raise HistoryError(f"{file}: format {text.get('format')!r}, expected {RECORD_FORMAT!r}")
    meta = text["meta"]
    if (meta.get("algorithm"), meta.get("seed")) != (algo, seed):
        raise HistoryError(
            f"{file} holds {meta.get('algorithm')} seed {meta.get('seed')}, not {algo} seed {seed}"
        )
    rec = arrays["outcomes"]
    if rec.dtype != OUTCOME:
        raise HistoryError(f"{file}: outcome records of dtype {rec.dtype}, expected {OUTCOME}")
    at = verdict.rung(walking or verdict.DEFAULT_RUNG).name
    rec = rec.copy()
    if at != verdict.DEFAULT_RUNG:
        rec[WALKING] = rec[rung_line(at)]
    extras = dict(text["extras"][at])
    extras["archive"] = arrays.get(f"archive.{at}")
    text["gaits"] = {k.split(".", 1)[1]: v for k, v in arrays.items() if k.startswith("gaits.")}
    return rec, extras, text


def compact(src: Path, out: Path) -> dict:
    """Write the records of a comparison's finished runs, in its layout, into `out`.

    Args:
        src: a comparison directory (a suite's, or one problem's).
        out: the records directory: new, or one holding records of the same comparison (its
            config.json the same); a record already there is kept, and must hold the same
            outcomes as the run (made again where the run's transfer check came after it).

    Returns:
        {"written": n, "kept": n, "unfinished": n, "bytes": total size of the records written}.

    Raises:
        RunError: `src` holds no comparison or other settings than `out`; a record in `out`
            disagrees with its run.
        HistoryError: a damaged run.
    """
    from mjxcpg.search.history import META_FILE, History
    from mjxcpg.study import transfer
    from mjxcpg.study.compare.config import check_same_config
    from mjxcpg.study.compare.outcomes import run_outcomes

    src, out = Path(src), Path(out)
    cfg = load_config(src)
    if (out / CONFIG_FILE).exists():
        check_same_config(cfg, out)
    tally = {"written": 0, "kept": 0, "unfinished": 0, "bytes": 0}
    parts = [(cfg.of_problem(p), problem_dir(src, cfg, p), problem_dir(out, cfg, p))
             for p in cfg.problems] if cfg.suite else [(cfg, src, out)]  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / CONFIG_FILE, json.dumps(cfg.to_dict(), indent=2))
    for part, where, dest in parts:
        if not (where / CONFIG_FILE).is_file():
            continue
        dest.mkdir(parents=True, exist_ok=True)
        write_text(dest / CONFIG_FILE, json.dumps(part.to_dict(), indent=2))
        for algo, seed in all_runs(part):
            run = run_dir(where, algo, seed)
            if not (run / META_FILE).exists():
                continue
            h = History.load(run)
            if h.n < part.budget:
                tally["unfinished"] += 1
                continue
            target = run_dir(dest, algo, seed)
            if (target / RECORD_FILE).exists():
                rec, ext, _ = read_record(target, algo, seed)
                if not np.array_equal(rec, run_outcomes(h)[: part.budget]):
                    raise RunError(f"{target / RECORD_FILE} disagrees with the run in {run}")
                if ext["transfers"] is not None or transfer.load(run) is None:
                    tally["kept"] += 1
                    continue  # a record made before its run's transfer check is made again
            data = make_record(h, part.budget, run)
            target.mkdir(parents=True, exist_ok=True)
            atomic_write(target / RECORD_FILE, lambda f, data=data: f.write(data))
            tally["written"] += 1
            tally["bytes"] += len(data)
    return tally
