"""The report's experiment: several algorithms, several seeds, counts at the standard lines.

`mjxcpg compare` runs every algorithm for every seed against one evaluator (each run a
`search.run_search` with its own History under DIR/<algo>/seed_<s>), then writes

- `config.json`: the resolved settings (every figure traces back to them);
- `counts.csv`: per algorithm, checkpoint (300, 600, 900, 1200 evaluations) and line, the count
  for every seed and their mean, standard deviation, min and max;
- `counts.png` / `counts.svg`: the report's figure, cumulative counts against evaluations, one
  panel per line, one curve per algorithm (mean over seeds, band = min..max).

`mjxcpg show DIR` rebuilds the table and figure from what is on disk, computing nothing new.
Settings can come from a TOML file (`experiments/report.toml`); command-line options override it.
"""

from __future__ import annotations

import csv
import json
import math
import sys
import time
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from mjxcpg.errors import HistoryError, RunError, UsageError
from mjxcpg.lock import LOCK_FILE, DirLock
from mjxcpg.metrics import STANDARD_LINES, counts_at_lines, line_label, short_label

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
    checkpoints: tuple[int, ...] = (300, 600, 900, 1200)
    lines: tuple[float, ...] = STANDARD_LINES
    options: dict[str, dict] = field(default_factory=dict)  # per-algorithm options

    def __post_init__(self):
        from mjxcpg.algorithms import ALGORITHMS
        from mjxcpg.checks import positive_int
        from mjxcpg.objective import backend_names, default_walk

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
        if self.backend not in backend_names():
            raise UsageError(f"unknown backend {self.backend!r}; choose one of {backend_names()}")
        if self.model is not None:
            self.model = str(self.model)
        if self.cpg_start is not None:
            from mjxcpg.cpg import CPG_STARTS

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
        raise RunError(f"{out} is not a comparison directory (it does not exist)")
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


def check(cfg: CompareConfig, out: Path, resume: bool = False) -> dict:
    """Everything checked before a walk: algorithms and options, budgets, out, resume, model.

    Returns the built algorithms by name (dimension of the default space).
    """
    from mjxcpg.checks import algorithm, budget_fits, new_dir
    from mjxcpg.objective import check_model
    from mjxcpg.space import SearchSpace

    dim = SearchSpace.default().dim
    algs = {}
    for name in cfg.algos:
        algs[name] = algorithm(name, dim, dict(cfg.options.get(name, {})))
        budget_fits(algs[name], cfg.budget)
    out = Path(out)
    has_content = out.is_dir() and any(p.name != LOCK_FILE for p in out.iterdir())
    if resume and has_content:
        saved = load_config(out).to_dict()
        given = cfg.to_dict()
        if saved != given:
            diff = [
                f"{k}: saved {saved.get(k)!r}, given {given.get(k)!r}"
                for k in sorted(given)
                if saved.get(k) != given.get(k)
            ]
            raise RunError(
                f"cannot resume {out}, it was run with other settings: " + "; ".join(diff)
            )
        from mjxcpg.history import History

        for algo in cfg.algos:  # a damaged or edited run is refused before any walk
            for seed in range(cfg.seeds):
                if (run_dir(out, algo, seed) / "meta.json").exists():
                    History.load(run_dir(out, algo, seed))
    else:
        new_dir(out, "comparison directory")
    check_model(cfg.model)
    return algs


@dataclass
class Shown:
    """A comparison's table as read from disk, the files written, and the runs left out."""

    cfg: CompareConfig
    rows: list[dict]
    paths: list[Path]
    damaged: list[str]


def run_compare(
    cfg: CompareConfig, out: Path, resume: bool = False, evaluator=None, progress: bool = True
) -> Shown:
    """Run the comparison into `out`, then tabulate it (`show`); raises on any bad setting.

    Ctrl-C (KeyboardInterrupt) propagates: every finished batch is on disk, and the same
    call with resume=True carries on.
    """
    from mjxcpg import algorithms
    from mjxcpg.objective import make_evaluator, make_objective
    from mjxcpg.search import run_search

    out = Path(out)
    algs = check(cfg, out, resume)
    if evaluator is None:
        evaluator = make_evaluator(cfg.backend, cfg.horizon, cfg.model, cpg_start=cfg.cpg_start)
    objective = make_objective(evaluator)
    out.mkdir(parents=True, exist_ok=True)
    with DirLock(out):
        (out / CONFIG_FILE).write_text(json.dumps(cfg.to_dict(), indent=2))
        meter = _Progress([a for _ in range(cfg.seeds) for a in cfg.algos], cfg.budget)
        for seed in range(cfg.seeds):
            for algo in cfg.algos:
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
                if progress:
                    print(file=sys.stderr)
        wall = meter.elapsed()
        (out / "timing.json").write_text(json.dumps({"wall_s": wall}, indent=2))
    return show(out)


class _Progress:
    """One status line: algorithm, evaluations done, best, counts and time left.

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
        print(
            f"\r[{algo:8s} seed {self.seed}] {p['done']:5d}/{p['budget']}  "
            f"best {p['best_reward']:+.3f}  {counts}  "
            f"| all {done}/{total}, ~{left / 60:.1f} min left   ",
            end="",
            file=sys.stderr,
            flush=True,
        )


def load_rewards(
    out: Path, cfg: CompareConfig, skip_damaged: bool = False
) -> tuple[dict[str, list[np.ndarray]], list[str]]:
    """Every finished run's rewards per algorithm, and the damaged runs left out.

    A damaged run (unreadable, edited, from other settings) raises HistoryError naming it,
    unless `skip_damaged`, when it is left out and named in the second return value.
    """
    from mjxcpg.history import History

    rewards: dict[str, list[np.ndarray]] = {}
    damaged: list[str] = []
    for algo in cfg.algos:
        for seed in range(cfg.seeds):
            path = run_dir(out, algo, seed)
            if not path.exists():
                continue
            try:
                h = History.load(path)
                if (h.meta.get("algorithm"), h.meta.get("seed")) != (algo, seed):
                    raise HistoryError(
                        f"{path} holds {h.meta.get('algorithm')} seed "
                        f"{h.meta.get('seed')}, not {algo} seed {seed}"
                    )
            except HistoryError as err:
                if not skip_damaged:
                    raise HistoryError(
                        f"damaged run {path}: {err} (--skip-damaged leaves it out)"
                    ) from None
                damaged.append(f"{path}: {err}")
                continue
            rewards.setdefault(algo, []).append(h.reward)
    return rewards, damaged


def count_table(rewards: dict[str, list[np.ndarray]], cfg: CompareConfig) -> list[dict]:
    """Rows of counts at each checkpoint and line, per algorithm, over seeds."""
    rows = []
    for algo, runs in rewards.items():
        curves = [counts_at_lines(r, cfg.lines) for r in runs]
        for cp in cfg.checkpoints:
            for line in cfg.lines:
                vals = [int(c[line][cp - 1]) for c in curves if len(c[line]) >= cp]
                if not vals:
                    continue
                rows.append(
                    {
                        "algorithm": algo,
                        "evaluations": cp,
                        "line": line,
                        "seeds": len(vals),
                        "mean": float(np.mean(vals)),
                        "std": float(np.std(vals, ddof=1)) if len(vals) > 1 else 0.0,
                        "min": min(vals),
                        "max": max(vals),
                        "per_seed": " ".join(map(str, vals)),
                    }
                )
    return rows


def format_table(rows: list[dict], cfg: CompareConfig) -> str:
    """The counts as a text table: one row per algorithm and checkpoint, one column per line."""
    head = f"{'algorithm':10s} {'evals':>5s}  " + "  ".join(
        f"{line_label(x):>22s}" for x in cfg.lines
    )
    text = [head, "-" * len(head)]
    key = {(r["algorithm"], r["evaluations"], r["line"]): r for r in rows}
    for algo in cfg.algos:
        for cp in cfg.checkpoints:
            cells = []
            for line in cfg.lines:
                r = key.get((algo, cp, line))
                if r is None:
                    cells.append(f"{'-':>22s}")
                elif r["seeds"] > 1:
                    cells.append(f"{r['mean']:>13.1f} ± {r['std']:<6.1f}")
                else:
                    cells.append(f"{r['mean']:>22.0f}")
            if any(c.strip() != "-" for c in cells):
                text.append(f"{algo:10s} {cp:5d}  " + "  ".join(cells))
    return "\n".join(text)


def plot(rewards: dict[str, list[np.ndarray]], cfg: CompareConfig, out: Path) -> list[Path]:
    """The report's figure: cumulative counts vs evaluations, a panel per line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(cfg.lines), figsize=(4.2 * len(cfg.lines), 3.6))
    for ax, line in zip(np.atleast_1d(axes), cfg.lines, strict=True):
        for algo, runs in rewards.items():
            n = min(len(r) for r in runs)
            c = np.stack([counts_at_lines(r[:n], [line])[line] for r in runs])
            x = np.arange(1, n + 1)
            (h,) = ax.plot(x, c.mean(axis=0), label=f"{algo} ({len(runs)} seeds)")
            if len(runs) > 1:
                ax.fill_between(x, c.min(axis=0), c.max(axis=0), color=h.get_color(), alpha=0.2)
        ax.set_title(line_label(line))
        ax.set_xlabel("evaluations")
        ax.set_ylabel("cumulative count")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.tight_layout()
    paths = [out / "counts.png", out / "counts.svg"]
    for p in paths:
        fig.savefig(p, dpi=120)
    plt.close(fig)
    return paths


def show(out: Path, skip_damaged: bool = False) -> Shown:
    """Rebuild the table (counts.csv) and the figure from a comparison on disk."""
    out = Path(out)
    cfg = load_config(out)
    rewards, damaged = load_rewards(out, cfg, skip_damaged)
    if not rewards:
        raise RunError(f"{out} holds no finished runs yet")
    rows = count_table(rewards, cfg)
    with open(out / "counts.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    paths = [out / "counts.csv", *plot(rewards, cfg, out)]
    return Shown(cfg=cfg, rows=rows, paths=paths, damaged=damaged)
