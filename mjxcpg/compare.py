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
import sys
import time
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

import numpy as np

from mjxcpg.metrics import STANDARD_LINES, counts_at_lines

CONFIG_FILE = "config.json"
LINE_LABELS = {-0.1: "fell (reward < -0.1)", 0.07: "reward >= 0.07", 0.1: "reward >= 0.1"}


@dataclass
class CompareConfig:
    """Everything that decides a comparison's results."""

    algos: tuple[str, ...] = ("random", "ga", "bo")
    budget: int = 1200
    seeds: int = 1  # independent repetitions, seeds 0 .. seeds-1
    backend: str = "auto"
    horizon: int = 600
    checkpoints: tuple[int, ...] = (300, 600, 900, 1200)
    lines: tuple[float, ...] = STANDARD_LINES
    options: dict[str, dict] = field(default_factory=dict)  # per-algorithm options

    def __post_init__(self):
        from mjxcpg.algorithms import ALGORITHMS

        self.algos = tuple(self.algos)
        unknown = [a for a in self.algos if a not in ALGORITHMS]
        if unknown or not self.algos:
            raise ValueError(
                f"unknown algorithm(s) {unknown}; valid names: {', '.join(sorted(ALGORITHMS))}"
            )
        for name in ("budget", "seeds", "horizon"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")
        self.checkpoints = tuple(c for c in self.checkpoints if c <= self.budget) or (self.budget,)
        self.lines = tuple(float(x) for x in self.lines)
        bad = set(self.options) - set(self.algos)
        if bad:
            raise ValueError(f"options given for algorithms not compared: {sorted(bad)}")

    @classmethod
    def from_toml(cls, path: str | Path) -> CompareConfig:
        """Settings from a TOML file; unknown keys are an error naming them."""
        path = Path(path)
        if not path.is_file():
            raise ValueError(f"config file not found: {path}")
        data = tomllib.loads(path.read_text())
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"{path}: unknown keys {sorted(unknown)}; known: {sorted(known)}")
        return cls(**data)

    def to_dict(self) -> dict:
        """Plain types, for config.json."""
        return json.loads(json.dumps(asdict(self)))


def run_dir(out: Path, algo: str, seed: int) -> Path:
    """Where one algorithm's run for one seed lives."""
    return Path(out) / algo / f"seed_{seed}"


def run_compare(cfg: CompareConfig, out: Path, resume: bool = False, evaluator=None) -> int:
    """Run the comparison into `out`; returns a process exit code."""
    from mjxcpg import algorithms
    from mjxcpg.search import run_search

    out = Path(out)
    if out.exists() and any(out.iterdir()) and not resume:
        print(
            f"error: {out} exists; pass --resume to continue it or choose another --out",
            file=sys.stderr,
        )
        return 2
    if resume and (out / CONFIG_FILE).exists():
        saved = json.loads((out / CONFIG_FILE).read_text())
        if saved != cfg.to_dict():
            diff = sorted(k for k in saved if saved[k] != cfg.to_dict().get(k))
            print(
                f"error: {out} was run with other settings ({', '.join(diff)}); "
                "resume with the same settings",
                file=sys.stderr,
            )
            return 2
    out.mkdir(parents=True, exist_ok=True)
    (out / CONFIG_FILE).write_text(json.dumps(cfg.to_dict(), indent=2))

    if evaluator is None:
        from mjxcpg.evaluator import Evaluator
        from mjxcpg.rollout import WalkConfig

        evaluator = Evaluator(backend=cfg.backend, cfg=WalkConfig(horizon=cfg.horizon))
    from mjxcpg.cli import make_objective

    objective = make_objective(evaluator)
    meter = _Progress([a for _ in range(cfg.seeds) for a in cfg.algos], cfg.budget)
    try:
        for seed in range(cfg.seeds):
            for algo in cfg.algos:
                alg = algorithms.make(algo, evaluator.space.dim, **cfg.options.get(algo, {}))
                path = run_dir(out, algo, seed)
                meter.start_run(seed)
                run_search(
                    alg,
                    objective,
                    cfg.budget,
                    seed,
                    path,
                    resume=resume and path.exists(),
                    progress=meter,
                )
                print(file=sys.stderr)
    except KeyboardInterrupt:
        print(
            f"\ninterrupted: every finished batch is in {out}; "
            "rerun the same command with --resume to carry on",
            file=sys.stderr,
        )
        return 130
    wall = meter.elapsed()
    (out / "timing.json").write_text(json.dumps({"wall_s": wall}, indent=2))
    print(f"finished in {wall / 60:.1f} min", file=sys.stderr)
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
        c = p["counts"]
        print(
            f"\r[{algo:8s} seed {self.seed}] {p['done']:5d}/{p['budget']}  "
            f"best {p['best_reward']:+.3f}  fell {c[-0.1]:4d}  >=0.07 {c[0.07]:4d}  "
            f">=0.1 {c[0.1]:4d}  | all {done}/{total}, ~{left / 60:.1f} min left   ",
            end="",
            file=sys.stderr,
            flush=True,
        )


def load_rewards(out: Path, cfg: CompareConfig) -> dict[str, list[np.ndarray]]:
    """Every finished run's rewards, per algorithm, in evaluation order."""
    from mjxcpg.history import History

    rewards: dict[str, list[np.ndarray]] = {}
    for algo in cfg.algos:
        for seed in range(cfg.seeds):
            path = run_dir(out, algo, seed)
            if (path / "meta.json").exists():
                rewards.setdefault(algo, []).append(History.load(path).reward)
    return rewards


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


def print_table(rows: list[dict], cfg: CompareConfig) -> None:
    """The counts as a text table: one row per algorithm and checkpoint, one column per line."""
    head = f"{'algorithm':10s} {'evals':>5s}  " + "  ".join(
        f"{LINE_LABELS.get(x, str(x)):>22s}" for x in cfg.lines
    )
    print(head)
    print("-" * len(head))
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
                print(f"{algo:10s} {cp:5d}  " + "  ".join(cells))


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
        ax.set_title(LINE_LABELS.get(line, f"line {line}"))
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


def show(out: Path) -> int:
    """Reprint the table and redraw the figure from a comparison on disk."""
    out = Path(out)
    if not (out / CONFIG_FILE).exists():
        print(f"error: {out} holds no comparison ({CONFIG_FILE} missing)", file=sys.stderr)
        return 2
    cfg = CompareConfig(**json.loads((out / CONFIG_FILE).read_text()))
    rewards = load_rewards(out, cfg)
    if not rewards:
        print(f"error: {out} holds no finished runs yet", file=sys.stderr)
        return 2
    rows = count_table(rewards, cfg)
    with open(out / "counts.csv", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    print_table(rows, cfg)
    paths = plot(rewards, cfg, out)
    print(f"wrote {out / 'counts.csv'}, " + ", ".join(str(p) for p in paths))
    return 0
