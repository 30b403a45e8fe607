"""The report's experiment: several algorithms, several seeds, counts at the standard lines.

`mjxcpg compare` runs every algorithm for every seed against one evaluator (each run a
`search.run_search` with its own History under DIR/<algo>/seed_<s>), then writes

- `config.json`: the resolved settings (every figure traces back to them);
- `counts.csv`: per algorithm, checkpoint (300, 600, 900, 1200 evaluations) and line, the count
  for every seed and their median, quartiles, mean, standard deviation, min and max
  (`stats.summary`);
- `rank_tests.csv`: at the full budget, for every line and every ordered pair of algorithms
  (A, B), the one-sided Mann-Whitney U test of "A finds more qualified sets than B" over seeds,
  its p-value, Holm's adjusted p-value and the effect size P(a seed of A beats one of B)
  (`stats.pairwise`);
- `counts.png` / `counts.svg`: the report's figure, cumulative counts against evaluations, one
  panel per line, one curve per algorithm (median over seeds, band = interquartile range).

Many machines. `--shard K/N` runs only shard K of N of the (algorithm, seed) runs (`shard_runs`:
a fixed, balanced assignment that depends only on the settings), into the same layout: N
processes given the same settings and the same directory (a shared file system) or each its
own directory fill one comparison between them. `mjxcpg show DIR [DIR ...]` reads one
comparison from one or several directories, refusing directories of different settings and a
run found twice with different results, and writes the merged table and figure.

`mjxcpg show` rebuilds the tables and figure from what is on disk, computing nothing new.
Settings can come from a TOML file (`experiments/report.toml`); command-line options override it.
"""

from __future__ import annotations

import csv
import json
import math
import os
import sys
import time
import tomllib
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from mjxcpg.errors import HistoryError, RunError, UsageError
from mjxcpg.runtime.files import write_text
from mjxcpg.runtime.lock import LOCK_FILE, DirLock
from mjxcpg.search.counts import (
    STANDARD_LINES,
    WALKING,
    counts_at_lines,
    final_counts,
    line_label,
    outcomes,
    short_label,
)

CONFIG_FILE = "config.json"


@dataclass
class CompareConfig:
    """Everything that decides a comparison's results; bad values raise UsageError."""

    algos: tuple[str, ...] = ("random", "ga", "bo")
    budget: int = 1200
    seeds: int = 1  # independent repetitions, seeds 0 .. seeds-1
    backend: str = "auto"
    horizon: int | None = None  # control steps; None: the walk's default (rollout.WalkConfig)
    model: str | None = None  # an MJCF file; None: the packaged NAO model
    cpg_start: str | None = None  # how the CPG starts (cpg.CPG_STARTS); None: the walk's default
    objective: str = "report"  # what the searches maximise (objective.OBJECTIVES)
    checkpoints: tuple[int, ...] = (300, 600, 900, 1200)
    lines: tuple[float, ...] = STANDARD_LINES
    options: dict[str, dict] = field(default_factory=dict)  # per-algorithm options

    def __post_init__(self):
        from mjxcpg.algorithms import ALGORITHMS
        from mjxcpg.search.objective import default_walk
        from mjxcpg.validate import backend, positive_int

        if isinstance(self.algos, str):
            self.algos = tuple(a for a in self.algos.split(",") if a)
        if not isinstance(self.algos, list | tuple) or not self.algos:
            raise UsageError(
                f"algos must name at least one algorithm; valid names: {', '.join(ALGORITHMS)}"
            )
        self.algos = tuple(self.algos)
        unknown = [a for a in self.algos if a not in ALGORITHMS]
        if unknown:
            raise UsageError(
                f"unknown algorithm(s) {unknown}; valid names: {', '.join(sorted(ALGORITHMS))}"
            )
        if len(set(self.algos)) != len(self.algos):
            raise UsageError(f"algos names an algorithm twice: {list(self.algos)}")
        if self.horizon is None:
            self.horizon = default_walk().horizon
        for name in ("budget", "seeds", "horizon"):
            positive_int(name, getattr(self, name))
        if self.seeds - 1 > 2**32 - 1:
            raise UsageError(f"seeds must be at most {2**32}, got {self.seeds}")
        from mjxcpg.search.objective import check_objective

        check_objective(self.objective)
        backend(self.backend)
        if self.model is not None:
            self.model = str(self.model)
        if self.cpg_start is not None:
            from mjxcpg.walk.cpg import CPG_STARTS

            if self.cpg_start not in CPG_STARTS:
                raise UsageError(
                    f"unknown cpg_start {self.cpg_start!r}; choose one of {CPG_STARTS}"
                )
        if not isinstance(self.checkpoints, list | tuple):
            raise UsageError(f"checkpoints must be a list of evaluations, got {self.checkpoints!r}")
        for c in self.checkpoints:
            positive_int("a checkpoint", c)
        self.checkpoints = tuple(c for c in self.checkpoints if c <= self.budget) or (self.budget,)
        if not isinstance(self.lines, list | tuple) or not self.lines:
            raise UsageError(f"lines must be a non-empty list of rewards, got {self.lines!r}")
        for x in self.lines:
            if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
                raise UsageError(f"a line must be a finite reward, got {x!r}")
        self.lines = tuple(float(x) for x in self.lines)
        if not isinstance(self.options, dict) or not all(
            isinstance(v, dict) for v in self.options.values()
        ):
            raise UsageError(
                f"options must map algorithm -> {{option: value}}, got {self.options!r}"
            )
        bad = set(self.options) - set(self.algos)
        if bad:
            raise UsageError(f"options given for algorithms not compared: {sorted(bad)}")

    @classmethod
    def from_toml(cls, path: str | Path) -> CompareConfig:
        """Settings from a TOML file; unknown keys are an error naming them."""
        path = Path(path)
        if not path.is_file():
            raise UsageError(f"config file not found: {path}")
        try:
            data = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
            raise UsageError(f"{path} is not valid TOML: {err}") from None
        return cls.from_dict(data, str(path))

    @classmethod
    def from_dict(cls, data, where: str = "settings") -> CompareConfig:
        """Settings from a mapping (TOML, config.json); unknown keys are an error naming them."""
        if not isinstance(data, dict):
            raise UsageError(f"{where}: expected a table of settings, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise UsageError(f"{where}: unknown keys {sorted(unknown)}; known: {sorted(known)}")
        try:
            return cls(**data)
        except UsageError as err:
            raise UsageError(f"{where}: {err}") from None

    def to_dict(self) -> dict:
        """Plain types, for config.json."""
        return json.loads(json.dumps(asdict(self)))


def run_dir(out: Path, algo: str, seed: int) -> Path:
    """Where one algorithm's run for one seed lives."""
    return Path(out) / algo / f"seed_{seed}"


def load_config(out: str | Path) -> CompareConfig:
    """The settings of the comparison in `out`; RunError if it holds none or they are damaged."""
    out = Path(out)
    if not out.is_dir():
        why = "it is a file" if out.exists() else "it does not exist"
        raise RunError(f"{out} is not a comparison directory ({why})")
    path = out / CONFIG_FILE
    if not path.is_file():
        raise RunError(f"{out} holds no comparison ({CONFIG_FILE} missing)")
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as err:
        raise RunError(f"{path} is damaged: {err}") from None
    try:
        return CompareConfig.from_dict(data, str(path))
    except UsageError as err:
        raise RunError(f"{path} is damaged: {err}") from None


@dataclass(frozen=True)
class Shard:
    """Shard `k` of `n` (1 <= k <= n) of a comparison's runs; `Shard(1, 1)` is all of them."""

    k: int = 1
    n: int = 1

    def __post_init__(self):
        for name in ("k", "n"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise UsageError(f"shard {name} must be an int, got {v!r}")
        if not 1 <= self.k <= self.n:
            raise UsageError(f"shard K/N needs 1 <= K <= N, got {self.k}/{self.n}")

    @classmethod
    def parse(cls, text: str) -> Shard:
        """`"K/N"` as given on the command line, e.g. `--shard 2/8`."""
        parts = str(text).split("/")
        if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
            raise UsageError(f"--shard must be K/N with whole numbers, e.g. 2/8; got {text!r}")
        return cls(int(parts[0]), int(parts[1]))

    @property
    def whole(self) -> bool:
        return self.n == 1

    def __str__(self) -> str:
        return f"{self.k}/{self.n}"


def all_runs(cfg: CompareConfig) -> list[tuple[str, int]]:
    """Every (algorithm, seed) run of the comparison, seed by seed, in the order they are run."""
    return [(algo, seed) for seed in range(cfg.seeds) for algo in cfg.algos]


def shard_runs(cfg: CompareConfig, shard: Shard) -> list[tuple[str, int]]:
    """The runs shard `shard` makes: (algorithm i, seed s) belongs to shard (i + s) mod N + 1.

    The diagonal assignment spreads every algorithm over the shards (a shard per algorithm
    would leave the fast ones idle while BO's shard runs), and depends only on the settings,
    so any process computes the same split without talking to the others.
    """
    return [
        (algo, seed)
        for algo, seed in all_runs(cfg)
        if (cfg.algos.index(algo) + seed) % shard.n == shard.k - 1
    ]


def _config_matches(cfg: CompareConfig, out: Path) -> None:
    saved = load_config(out).to_dict()
    given = cfg.to_dict()
    if saved != given:
        diff = [
            f"{k}: saved {saved.get(k)!r}, given {given.get(k)!r}"
            for k in sorted(given)
            if saved.get(k) != given.get(k)
        ]
        raise RunError(
            f"cannot use {out}, it holds a comparison of other settings: " + "; ".join(diff)
        )


def check(cfg: CompareConfig, out: Path, resume: bool = False, shard: Shard | None = None) -> dict:
    """Everything checked before a walk: algorithms and options, budgets, out, resume, model.

    A shard may join a directory that holds the same comparison (other shards' runs), but its
    own runs must be new unless `resume`. Returns the built algorithms by name (dimension of
    the default space).
    """
    from mjxcpg.algorithms import budget_fits
    from mjxcpg.algorithms import build as algorithm
    from mjxcpg.search.history import History
    from mjxcpg.search.objective import check_model
    from mjxcpg.validate import new_dir
    from mjxcpg.walk.space import SearchSpace

    shard = shard or Shard()
    dim = SearchSpace.default().dim
    algs = {}
    for name in cfg.algos:
        algs[name] = algorithm(name, dim, dict(cfg.options.get(name, {})))
        budget_fits(algs[name], cfg.budget)
    out = Path(out)
    has_content = out.is_dir() and any(p.name != LOCK_FILE for p in out.iterdir())
    if has_content and (resume or not shard.whole):
        _config_matches(cfg, out)
        for algo, seed in shard_runs(cfg, shard):
            path = run_dir(out, algo, seed)
            if not (path / "meta.json").exists():
                continue
            if not resume:
                raise RunError(
                    f"{path} exists: shard {shard} has run here before; pass --resume to carry "
                    "it on (runs are never overwritten)"
                )
            History.load(path)  # a damaged or edited run is refused before any walk
    else:
        new_dir(out, "comparison directory")
    check_model(cfg.model)
    return algs


@dataclass
class Shown:
    """A comparison's tables as read from disk, the files written, and the runs left out."""

    cfg: CompareConfig
    rows: list[dict]
    tests: list[dict]
    paths: list[Path]
    damaged: list[str]
    missing: list[str] = field(default_factory=list)  # per algorithm, seeds not (fully) run
    extras: dict = field(default_factory=dict)  # per algorithm, per seed: compare.run_extras


# The report's claims, each a one-sided rank test "A finds more than B" (a row of rank_tests),
# tested on the report's lines and on walks (`show`, the report page, the README).
CLAIMS = (
    ("BO finds more than random search", "bo", "random"),
    ("BO finds more than the GA", "bo", "ga"),
    ("random search finds more than the GA (the GA weakest)", "random", "ga"),
)

# Per-run measures beside the counts (`run_extras`), each tested like a count line (more is
# better): distinct walking gaits, and those of them that transfer (`transfer.py`).
TESTED_EXTRAS = {
    "distinct_walking": "distinct walking gaits",
    "transfers": "transferring gaits (walk on >= 80 % of the floor panel)",
}


def _extra_values(extras: dict, key: str) -> dict[str, list[float]]:
    """Per algorithm, the per-seed values of an extra measure, where every seed has one."""
    out = {}
    for algo, runs in extras.items():
        vals = [r.get(key) for r in runs]
        if vals and all(v is not None for v in vals):
            out[algo] = [float(v) for v in vals]
    return out


def extra_tests(extras: dict, cfg: CompareConfig) -> list[dict]:
    """Rank tests of the per-run measures in TESTED_EXTRAS, as `rank_tests` does for lines."""
    from mjxcpg.study.stats import pairwise

    rows = []
    for key in TESTED_EXTRAS:
        vals = {a: v for a, v in _extra_values(extras, key).items() if len(v) >= 2}
        vals = {a: vals[a] for a in cfg.algos if a in vals}
        for r in pairwise(vals):
            rows.append({"line": key, "evaluations": cfg.budget, **r})
    return rows


def extras_rows(extras: dict, cfg: CompareConfig) -> list[dict]:
    """One row per run (algorithm, seed order) of its extra measures, for extras.csv."""
    keys = ("distinct_walking", "repeats", "transfers", "transfer_checked", "transfer_walks",
            "transfer_seconds")  # fmt: skip
    rows = []
    for algo in cfg.algos:
        for k, r in enumerate(extras.get(algo, [])):
            rows.append({"algorithm": algo, "run": k, "evaluations": r["evaluations"]}
                        | {key: r.get(key) for key in keys})  # fmt: skip
    return rows


def format_extras(extras: dict, cfg: CompareConfig) -> str:
    """Distinct walking gaits, those that transfer, and repeated evaluations per algorithm:
    median [IQR] over seeds, and what the transfer checks cost."""
    from mjxcpg.search.counts import DISTINCT_RADIUS, REPEAT_TOL
    from mjxcpg.study import transfer

    if not extras:
        return ""
    cols = (("distinct_walking", "distinct walking gaits"), ("transfers", "transfer"),
            ("repeats", "repeats"))  # fmt: skip
    head = f"{'algorithm':12s} " + " ".join(f"{label:>24s}" for _, label in cols)
    text = [head, "-" * len(head)]
    walks = seconds = 0.0
    for algo in cfg.algos:
        runs = extras.get(algo)
        if not runs:
            continue
        cells = []
        for key, _ in cols:
            v = np.array([r[key] for r in runs if r.get(key) is not None], float)
            if len(v) == 0:
                cells.append("not checked")
                continue
            q25, q50, q75 = np.percentile(v, [25, 50, 75])
            cell = f"{q50:.0f} [{q25:.0f}, {q75:.0f}]" if len(v) > 1 else f"{q50:.0f}"
            cells.append(cell + ("" if len(v) == len(runs) else f" ({len(v)} runs)"))
        walks += sum(r.get("transfer_walks") or 0 for r in runs)
        seconds += sum(r.get("transfer_seconds") or 0.0 for r in runs)
        text.append(f"{algo:12s} " + " ".join(f"{c:>24s}" for c in cells))
    text.append(
        f"distinct: walking sets >= 0.07 thinned to {DISTINCT_RADIUS:g} apart in the unit cube; "
        f"transfer: of those (best {transfer.MAX_SETS} at most), the ones still walking on "
        f">= {transfer.TRANSFER_SHARE:.0%} of the {len(transfer.PANEL)}-variant floor panel; "
        f"repeats: evaluations within {REPEAT_TOL:g} of an earlier one"
    )
    if walks:
        text.append(f"transfer checks: {walks:.0f} native walks, {seconds:.0f} s")
    return "\n".join(text)


def timing_file(shard: Shard) -> str:
    return "timing.json" if shard.whole else f"timing_shard_{shard.k}_of_{shard.n}.json"


def _write_config(cfg: CompareConfig, out: Path) -> None:
    """config.json, written whole (shards sharing a directory may race to write the same text)."""
    path = out / CONFIG_FILE
    if path.exists():
        _config_matches(cfg, out)
        return
    write_text(path, json.dumps(cfg.to_dict(), indent=2))


def run_compare(
    cfg: CompareConfig,
    out: Path,
    resume: bool = False,
    evaluator=None,
    progress: bool = True,
    shard: Shard | None = None,
) -> Shown:
    """Run the comparison (or shard `shard` of it) into `out`, then tabulate what is there.

    Ctrl-C (KeyboardInterrupt) propagates: every finished batch is on disk, and the same
    call with resume=True carries on. An unsharded comparison holds the directory's lock
    throughout; a shard holds it only while it writes config.json (its runs lock themselves),
    so shards sharing a directory run side by side.
    """
    from mjxcpg import algorithms
    from mjxcpg.search.loop import run_search
    from mjxcpg.search.objective import make_evaluator, make_objective

    shard = shard or Shard()
    out = Path(out)
    algs = check(cfg, out, resume, shard)
    runs = shard_runs(cfg, shard)
    if evaluator is None:
        evaluator = make_evaluator(cfg.backend, cfg.horizon, cfg.model, cpg_start=cfg.cpg_start)
    objective = make_objective(evaluator, cfg.objective)
    out.mkdir(parents=True, exist_ok=True)
    lock = DirLock(out)
    lock.acquire()
    try:
        _write_config(cfg, out)
        if not shard.whole:
            lock.release()
        meter = _Progress([a for a, _ in runs], cfg.budget)
        checker = None  # the native evaluator of the transfer checks, made when first needed
        for algo, seed in runs:
            path = run_dir(out, algo, seed)
            meter.start_run(seed)
            run_search(
                algorithms.make(algo, algs[algo].dim, **cfg.options.get(algo, {})),
                objective,
                cfg.budget,
                seed,
                path,
                resume=resume and path.exists(),
                progress=meter if progress else None,
            )
            if checker is None:
                checker = native_evaluator(evaluator)
            _check_transfers(path, algo, seed, cfg.budget, checker, progress)
            if progress and sys.stderr.isatty():
                print(file=sys.stderr)  # ends the run's status line
        timing = {"wall_s": meter.elapsed(), "shard": str(shard), "runs": len(runs)}
        (out / timing_file(shard)).write_text(json.dumps(timing, indent=2))
    finally:
        lock.release()
    return show([out])


class _Progress:
    """One status line: algorithm, evaluations done, best, counts and time left.

    On a terminal the line is rewritten in place; where stderr is not one (a log file, a batch
    job) each update is a line of its own.

    Time left is estimated per algorithm (BO's model fits make it slower per evaluation than
    random search or the GA), from live batches only (replayed ones cost no simulation).
    """

    def __init__(self, runs: list[str], budget: int):
        self.runs, self.budget = runs, budget  # the algorithm of every run, in order
        self.rate: dict[str, list[float]] = {}  # algorithm -> [live seconds, live evaluations]
        self.t0 = self.last = time.perf_counter()
        self.index, self.seed, self.run_done = -1, 0, 0

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0

    def start_run(self, seed: int) -> None:
        self.index += 1
        self.seed, self.run_done = seed, 0
        self.last = time.perf_counter()

    def _per_eval(self, algo: str) -> float:
        s, n = self.rate.get(algo, (0.0, 0))
        if n:
            return s / n
        known = [v for v in self.rate.values() if v[1]]
        return sum(v[0] for v in known) / max(sum(v[1] for v in known), 1)

    def __call__(self, p: dict) -> None:
        now = time.perf_counter()
        algo = p["algorithm"]
        if not p["replayed"]:
            r = self.rate.setdefault(algo, [0.0, 0])
            r[0] += now - self.last
            r[1] += p["done"] - self.run_done
        self.last, self.run_done = now, p["done"]
        left = self._per_eval(algo) * (self.budget - p["done"]) + sum(
            self._per_eval(a) * self.budget for a in self.runs[self.index + 1 :]
        )
        done = self.index * self.budget + p["done"]
        total = len(self.runs) * self.budget
        counts = "  ".join(f"{short_label(x)} {n:4d}" for x, n in p["counts"].items())
        line = (
            f"[{algo:8s} seed {self.seed}] {p['done']:5d}/{p['budget']}  "
            f"best {p['best_reward']:+.3f}  {counts}  "
            f"| all {done}/{total}, ~{left / 60:.1f} min left"
        )
        if sys.stderr.isatty():  # a terminal: one line, rewritten in place
            print(f"\r{line}   ", end="", file=sys.stderr, flush=True)
        else:  # a log (a batch job's stderr): one whole line per update
            print(line, file=sys.stderr, flush=True)


def _load_run(path: Path, algo: str, seed: int):
    from mjxcpg.search.history import History

    h = History.load(path)
    if (h.meta.get("algorithm"), h.meta.get("seed")) != (algo, seed):
        raise HistoryError(
            f"{path} holds {h.meta.get('algorithm')} seed {h.meta.get('seed')}, "
            f"not {algo} seed {seed}"
        )
    return h


def load_rewards(
    out: Path | Sequence[Path],
    cfg: CompareConfig,
    skip_damaged: bool = False,
    extras: dict | None = None,
) -> tuple[dict[str, list[np.ndarray]], list[str]]:
    """Every run's rewards per algorithm (seed order), from one or several directories.

    A run may sit in any of the directories (shards); found in two, the two must hold the same
    evaluations, else RunError naming both. A damaged run (unreadable, edited, from other
    settings) raises HistoryError naming it, unless `skip_damaged`, when it is left out and
    named in the second return value.
    """
    dirs = [Path(out)] if isinstance(out, str | os.PathLike) else [Path(d) for d in out]
    rewards: dict[str, list[np.ndarray]] = {}
    damaged: list[str] = []
    for algo, seed in sorted(all_runs(cfg), key=lambda r: (cfg.algos.index(r[0]), r[1])):
        found = []
        for d in dirs:
            path = run_dir(d, algo, seed)
            if not path.exists():
                continue
            try:
                found.append((path, _load_run(path, algo, seed)))
            except HistoryError as err:
                if not skip_damaged:
                    raise HistoryError(
                        f"damaged run {path}: {err} (--skip-damaged leaves it out)"
                    ) from None
                damaged.append(f"{path}: {err}")
        if not found:
            continue
        (p0, h0), *others = found
        for p1, h1 in others:
            if not np.array_equal(h0.reward, h1.reward) or not np.array_equal(
                h0["params"], h1["params"]
            ):
                raise RunError(
                    f"{algo} seed {seed} is in {p0} and {p1} with different evaluations; "
                    "merge only shards of one comparison"
                )
        rewards.setdefault(algo, []).append(run_outcomes(h0))
        if extras is not None:  # per run, in seed order as the rewards
            extras.setdefault(algo, []).append(run_extras(h0, cfg.budget, p0))
    return rewards, damaged


def run_extras(history, budget: int, path: Path | None = None) -> dict:
    """What a count cannot show, in a run's first `budget` evaluations: distinct walking gaits
    (`metrics.distinct` of the walking sets >= 0.07), repeats (`metrics.repeats`) and, where
    the run directory `path` holds its transfer check for these evaluations (`transfer.py`),
    how many of the gaits checked transfer (else None)."""
    from mjxcpg.search.counts import distinct, on_walking_line, repeats
    from mjxcpg.study import transfer

    u = history["U"][:budget]
    rec = run_outcomes(history)[:budget]
    walking = on_walking_line(rec["reward"], rec["walking"])
    out = {
        "distinct_walking": distinct(u, rec["reward"], walking),
        "repeats": repeats(u),
        "evaluations": len(u),
        "transfers": None,
    }
    checked = transfer.load(path) if path is not None else None
    if checked is not None and checked["key"]["evaluations"] == len(u):
        out |= {
            "transfers": checked["transferred"],
            "transfer_checked": checked["checked"],
            "transfer_walks": checked["walks_run"],
            "transfer_seconds": checked["seconds"],
        }
    return out


def native_evaluator(evaluator):
    """`evaluator` itself when it walks on MuJoCo C, else a native one for the same model,
    walk and space: the transfer panel needs per-walk model fields (`Evaluator.perturbed`)."""
    from mjxcpg.evaluator import Evaluator

    if evaluator.backend == "native":
        return evaluator
    return Evaluator(
        space=evaluator.space, backend="native", cfg=evaluator.cfg, model=evaluator.model
    )


def _check_transfers(path: Path, algo: str, seed: int, budget: int, evaluator, say) -> None:
    """The run's transfer check (`transfer.ensure`), its outcome and cost on stderr."""
    from mjxcpg.search.history import History
    from mjxcpg.study import transfer

    h = History.load(path)
    if h.n < budget:
        return
    t = transfer.ensure(path, h, evaluator, budget)
    if say:
        print(
            f"[{algo} seed {seed}] transfers: {t['transferred']} of {t['checked']} distinct "
            f"walking gaits walk on >= {transfer.TRANSFER_SHARE:.0%} of the floor panel "
            f"({t['walks_run']} walks, {t['seconds']:.1f} s)",
            file=sys.stderr,
            flush=True,
        )


def run_outcomes(history) -> np.ndarray:
    """A run's outcome records (`metrics.outcomes`): reward and walking per evaluation."""
    walking = history["walking"] if "walking" in history.field_names else None
    return outcomes(history.reward, walking)


def all_lines(cfg: CompareConfig) -> tuple:
    """The lines every count table, test and figure shows: the configured ones and walking."""
    return (*cfg.lines, WALKING)


def _counts_at(rewards: dict[str, list[np.ndarray]], cp: int, line: float):
    """Per algorithm, the count at `line` (>= a line >= 0, falls below a negative one:
    `metrics.counts_at_lines`) within the first `cp` evaluations of each seed that has made them."""
    return {
        algo: [final_counts(r[:cp], [line])[line] for r in runs if len(r) >= cp]
        for algo, runs in rewards.items()
    }


def count_table(rewards: dict[str, list[np.ndarray]], cfg: CompareConfig) -> list[dict]:
    """Rows of counts at each checkpoint and line, per algorithm, summarised over seeds."""
    from mjxcpg.study.stats import summary

    rows = []
    for cp in cfg.checkpoints:
        for line in all_lines(cfg):
            for algo, vals in _counts_at(rewards, cp, line).items():
                if vals:
                    rows.append(
                        {
                            "algorithm": algo,
                            "evaluations": cp,
                            "line": line,
                            "seeds": len(vals),
                            **summary(vals),
                            "per_seed": " ".join(map(str, vals)),
                        }
                    )
    rows.sort(key=lambda r: (cfg.algos.index(r["algorithm"]), r["evaluations"]))
    return rows


def rank_tests(rewards: dict[str, list[np.ndarray]], cfg: CompareConfig) -> list[dict]:
    """At the full budget, per line, every ordered pair's one-sided Mann-Whitney U test.

    Only algorithms with at least two finished seeds are tested (one seed is no sample).
    """
    from mjxcpg.study.stats import pairwise

    rows = []
    for line in all_lines(cfg):
        counts = {a: v for a, v in _counts_at(rewards, cfg.budget, line).items() if len(v) >= 2}
        for r in pairwise(counts):
            rows.append({"line": line, "evaluations": cfg.budget, **r})
    return rows


def _cell(r: dict | None) -> str:
    if r is None:
        return f"{'-':>24s}"
    if r["seeds"] > 1:
        return f"{r['median']:>11.1f} [{r['q25']:.1f}, {r['q75']:.1f}]".ljust(24)
    return f"{r['median']:>24.0f}"


def format_table(rows: list[dict], cfg: CompareConfig) -> str:
    """The counts as a text table: one row per algorithm and checkpoint, one column per line.

    Over several seeds a cell is the median [25th, 75th percentile] of the count.
    """
    head = f"{'algorithm':12s} {'evals':>5s} {'seeds':>5s}  " + "  ".join(
        f"{line_label(x):>24s}" for x in all_lines(cfg)
    )
    text = [head, "-" * len(head)]
    key = {(r["algorithm"], r["evaluations"], r["line"]): r for r in rows}
    for algo in cfg.algos:
        for cp in cfg.checkpoints:
            found = [key.get((algo, cp, line)) for line in all_lines(cfg)]
            if any(found):
                seeds = max(r["seeds"] for r in found if r)
                cells = "  ".join(_cell(r) for r in found)
                text.append(f"{algo:12s} {cp:5d} {seeds:5d}  {cells}")
    if any(r["seeds"] > 1 for r in rows):
        text.append("cells: median [25th, 75th percentile] over seeds")
    return "\n".join(text)


def format_tests(tests: list[dict], cfg: CompareConfig) -> str:
    """The rank tests as one matrix per line: row A, column B, p of "A finds more than B"."""
    if not tests:
        return ""
    text = [
        f"one-sided Mann-Whitney U at {cfg.budget} evaluations, p-value of "
        '"row finds more than column" (Holm-adjusted per line in rank_tests.csv)'
    ]
    for line in (*all_lines(cfg), *TESTED_EXTRAS):
        rows = [t for t in tests if t["line"] == line]
        names = [a for a in cfg.algos if any(t["a"] == a for t in rows)]
        if not names:
            continue
        p = {(t["a"], t["b"]): t["p"] for t in rows}
        label = TESTED_EXTRAS[line] if line in TESTED_EXTRAS else line_label(line)
        text.append(f"{label}:")
        text.append(f"  {'':12s}" + "".join(f"{b:>13s}" for b in names))
        for a in names:
            cells = "".join(f"{'-':>13s}" if a == b else f"{p[(a, b)]:>13.2g}" for b in names)
            text.append(f"  {a:12s}{cells}")
    return "\n".join(text)


def plot(rewards: dict[str, list[np.ndarray]], cfg: CompareConfig, out: Path) -> list[Path]:
    """The report's figure: cumulative counts vs evaluations, a panel per line.

    One curve per algorithm, the median over seeds; the band is the interquartile range.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = all_lines(cfg)
    fig, axes = plt.subplots(1, len(lines), figsize=(4.2 * len(lines), 3.6))
    for ax, line in zip(np.atleast_1d(axes), lines, strict=True):
        for algo, runs in rewards.items():
            n = min(len(r) for r in runs)
            c = np.stack([counts_at_lines(r[:n], [line])[line] for r in runs])
            x = np.arange(1, n + 1)
            q25, median, q75 = np.percentile(c, [25, 50, 75], axis=0)
            (h,) = ax.plot(x, median, label=f"{algo} ({len(runs)} seeds)")
            if len(runs) > 1:
                ax.fill_between(x, q25, q75, color=h.get_color(), alpha=0.2)
        ax.set_title(line_label(line))
        ax.set_xlabel("evaluations")
        ax.set_ylabel("cumulative count (median, IQR)")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.tight_layout()
    paths = [out / "counts.png", out / "counts.svg"]
    for p in paths:
        fig.savefig(p, dpi=120)
    plt.close(fig)
    return paths


def _write_csv(path: Path, rows: list[dict]) -> Path:
    with open(path, "w", newline="") as f:
        if rows:
            w = csv.DictWriter(f, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)
    return path


def show(dirs: Path | Sequence[Path], skip_damaged: bool = False, out: Path | None = None) -> Shown:
    """Rebuild the tables and the figure of one comparison from one or several directories.

    Several directories (shards of one comparison) must hold the same settings; the merged
    counts.csv, rank_tests.csv and figure go to `out` (default: the first directory).
    """
    dirs = [Path(dirs)] if isinstance(dirs, str | os.PathLike) else [Path(d) for d in dirs]
    if not dirs:
        raise UsageError("show needs at least one comparison directory")
    cfg = load_config(dirs[0])
    for d in dirs[1:]:
        try:
            _config_matches(cfg, d)
        except RunError as err:
            raise RunError(f"cannot merge {d} with {dirs[0]}: {err}") from None
    out = Path(out) if out is not None else dirs[0]
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is a file, not a directory")
    extras: dict = {}
    rewards, damaged = load_rewards(dirs, cfg, skip_damaged, extras)
    if not rewards:
        raise RunError(f"{', '.join(map(str, dirs))} hold(s) no finished runs yet")
    rows = count_table(rewards, cfg)
    tests = rank_tests(rewards, cfg) + extra_tests(extras, cfg)
    out.mkdir(parents=True, exist_ok=True)
    paths = [_write_csv(out / "counts.csv", rows), _write_csv(out / "extras.csv",
             extras_rows(extras, cfg))]  # fmt: skip
    if tests:
        paths.append(_write_csv(out / "rank_tests.csv", tests))
    paths += plot(rewards, cfg, out)
    n_done = {a: sum(1 for r in runs if len(r) >= cfg.budget) for a, runs in rewards.items()}
    missing = [
        f"{algo}: {cfg.seeds - n_done.get(algo, 0)} of {cfg.seeds} seeds unfinished"
        for algo in cfg.algos
        if n_done.get(algo, 0) < cfg.seeds
    ]
    return Shown(cfg, rows, tests, paths, damaged, missing, extras)
