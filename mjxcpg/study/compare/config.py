"""A comparison's settings: `CompareConfig` (from TOML, to and from config.json), the run
layout (`run_dir`), shards (`Shard`) and the list of runs each makes."""

from __future__ import annotations

import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path

from mjxcpg.errors import RunError, UsageError
from mjxcpg.search.counts import LADDER, STANDARD_LINES

__all__ = [
    "CONFIG_FILE",
    "CompareConfig",
    "Shard",
    "all_lines",
    "all_runs",
    "check_same_config",
    "load_config",
    "problem_dir",
    "run_dir",
    "shard_runs",
]

CONFIG_FILE = "config.json"


@dataclass
class CompareConfig:
    """Everything that decides a comparison's results.

    Args:
        algos: the algorithms compared (any name `algorithms.resolve` takes), or a comma-separated
            string of them.
        budget: evaluations per run.
        seeds: independent repetitions per algorithm, seeds 0 .. seeds-1 (unless `seeds_on`
            gives another number).
        backend: the simulation backend (`validate.backend`).
        horizon: control steps per walk; None: the walk's default (`rollout.WalkConfig`).
        model: an MJCF file; None: the packaged NAO model.
        cpg_start: how the CPG starts (`cpg.CPG_STARTS`); None: the walk's default.
        objective: what the searches maximise (`objective.OBJECTIVES`).
        checkpoints: evaluations at which counts are tabulated; those past the budget are
            dropped (the budget itself if none is left).
        lines: the reward lines counted (the walking line is always added, `all_lines`).
        options: per algorithm, options passed to its constructor.
        open: controller constants searched beside each problem's ("kf", "k", "phase";
            `objective.search_space`), or a comma-separated string of them.
        problems: the problems compared on (`walk.problems`), or a comma-separated string of
            them; each is crossed with the algorithms and seeds. One problem: the runs lie in
            the directory itself (`run_dir`); several: a suite, one comparison per problem in
            `<out>/<problem>/` (`problem_dir`) and the aggregate over them in `<out>`.
        seeds_on: per problem, per algorithm, its number of seeds there instead of `seeds` (a
            study's power allocation: 30 seeds where the confirmatory tests need them).
        algos_on: per problem, the algorithms compared on it instead of all of `algos` (a
            subset of them; they keep `algos`' order).

    Raises:
        UsageError: an unknown or repeated algorithm or problem, a bad number, objective,
            backend or cpg_start, options for an algorithm not compared, or `open` naming what a
            problem already searches.
    """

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
    open: tuple[str, ...] = ()  # controller constants searched too (kf, k, phase)
    problems: tuple[str, ...] = ("report",)  # the problems (walk.problems); several: a suite
    seeds_on: dict[str, dict[str, int]] = field(default_factory=dict)  # problem -> algo -> seeds
    algos_on: dict[str, tuple[str, ...]] = field(default_factory=dict)  # problem -> its algos

    def __post_init__(self):
        from mjxcpg.search.objective import check_objective, check_problem, default_walk
        from mjxcpg.validate import backend, positive_int

        self._check_algos()
        self.open = _names(self.open, "open", "constants (kf, k, phase)")
        self.problems = _names(self.problems, "problems", "problem names")
        if not self.problems:
            raise UsageError("problems must name at least one problem (mjxcpg problems)")
        for p in self.problems:
            check_problem(p)
        if len(set(self.problems)) != len(self.problems):
            raise UsageError(f"problems names a problem twice: {list(self.problems)}")
        for p in self.problems:
            self.space(p)  # an unknown or repeated constant, or one p searches, is refused here
        if self.horizon is None:
            self.horizon = default_walk().horizon
        for name in ("budget", "horizon"):
            positive_int(name, getattr(self, name))
        _check_seeds("seeds", self.seeds)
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
        self._check_options()
        self._check_allocation()

    def _check_algos(self) -> None:
        """Normalise `algos` to a tuple of known, distinct names with distinct directories."""
        from mjxcpg.algorithms import ALGORITHMS, check_name, dir_name

        if isinstance(self.algos, str):
            self.algos = tuple(a for a in self.algos.split(",") if a)
        if not isinstance(self.algos, list | tuple) or not self.algos:
            raise UsageError(
                f"algos must name at least one algorithm; valid names: {', '.join(ALGORITHMS)}"
            )
        self.algos = tuple(self.algos)
        for a in self.algos:
            check_name(a)
        if len(set(self.algos)) != len(self.algos):
            raise UsageError(f"algos names an algorithm twice: {list(self.algos)}")
        dirs = [dir_name(a) for a in self.algos]
        same = sorted({a for a, d in zip(self.algos, dirs, strict=True) if dirs.count(d) > 1})
        if same:
            raise UsageError(f"algorithms {same} would share a run directory ({dir_name(same[0])})")

    def _check_options(self) -> None:
        """`options` maps compared algorithms to option tables."""
        if not isinstance(self.options, dict) or not all(
            isinstance(v, dict) for v in self.options.values()
        ):
            raise UsageError(
                f"options must map algorithm -> {{option: value}}, got {self.options!r}"
            )
        bad = set(self.options) - set(self.algos)
        if bad:
            raise UsageError(f"options given for algorithms not compared: {sorted(bad)}")

    def _check_allocation(self) -> None:
        """`algos_on` and `seeds_on` name problems compared, their algorithms and whole numbers."""
        for key in ("algos_on", "seeds_on"):
            value = getattr(self, key)
            if not isinstance(value, dict) or not all(isinstance(k, str) for k in value):
                raise UsageError(f"{key} must map problem -> ..., got {value!r}")
            bad = sorted(set(value) - set(self.problems))
            if bad:
                raise UsageError(f"{key} names problems not compared: {bad}")
        algos_on = {}
        for problem, names in self.algos_on.items():
            names = _names(names, f"algos_on.{problem}", "algorithm names")
            bad = [a for a in names if a not in self.algos]
            if bad or not names or len(set(names)) != len(names):
                raise UsageError(
                    f"algos_on.{problem} must name distinct algorithms of algos, got {list(names)}"
                )
            algos_on[problem] = tuple(a for a in self.algos if a in names)
        self.algos_on = algos_on
        for problem, table in self.seeds_on.items():
            if not isinstance(table, dict):
                raise UsageError(f"seeds_on.{problem} must map algorithm -> seeds, got {table!r}")
            bad = sorted(set(table) - set(self.algos_on.get(problem, self.algos)))
            if bad:
                raise UsageError(f"seeds_on.{problem} names algorithms not compared there: {bad}")
            for algo, n in table.items():
                _check_seeds(f"seeds_on.{problem}.{algo}", n)

    def seeds_of(self, algo: str, problem: str | None = None) -> int:
        """How many seeds `algo` runs on `problem` (default: the first): `seeds_on`, else
        `seeds`."""
        return self.seeds_on.get(problem or self.problems[0], {}).get(algo, self.seeds)

    @property
    def suite_algos(self) -> tuple[str, ...]:
        """The algorithms compared on every problem (`algos_on`): those a suite's aggregate
        ranks."""
        return tuple(
            a
            for a in self.algos
            if all(a in self.algos_on.get(p, self.algos) for p in self.problems)
        )

    @property
    def most_seeds(self) -> int:
        """The most seeds any algorithm runs on any problem."""
        return max(
            self.seeds_of(a, p) for p in self.problems for a in self.algos_on.get(p, self.algos)
        )

    def seeds_text(self) -> str:
        """The seeds in words: "10 seeds per algorithm", or with `seeds_on` what differs."""
        n = self.seeds
        text = f"{n} seed{'s' if n != 1 else ''} per algorithm"
        more = [
            f"{', '.join(t)}: {k} on {p}"
            for p in self.problems
            for k in sorted(set(self.seeds_on.get(p, {}).values()))
            if (t := [a for a, m in self.seeds_on[p].items() if m == k and m != n])
        ]
        return text + (f" ({'; '.join(more)})" if more else "")

    def space(self, problem: str | None = None):
        """The search space of `problem` (default: the first) with `open` searched too
        (`objective.search_space`)."""
        from mjxcpg.search.objective import search_space

        return search_space(self.open, problem or self.problems[0])

    @property
    def suite(self) -> bool:
        """Whether the comparison runs over several problems (one comparison each)."""
        return len(self.problems) > 1

    def of_problem(self, problem: str) -> CompareConfig:
        """The comparison on `problem` alone: a suite's part in `problem_dir(out, problem)`,
        with the algorithms (`algos_on`), their seeds (`seeds_on`) and options of that problem."""
        algos = self.algos_on.get(problem, self.algos)
        return replace(
            self,
            problems=(problem,),
            algos=algos,
            options={a: o for a, o in self.options.items() if a in algos},
            algos_on={},
            seeds_on={problem: self.seeds_on[problem]} if problem in self.seeds_on else {},
        )

    @classmethod
    def from_toml(cls, path: str | Path) -> CompareConfig:
        """Settings from a TOML file.

        Args:
            path: the TOML file (`experiments/report.toml`, say).

        Returns:
            The settings.

        Raises:
            UsageError: the file is missing, is not TOML, has unknown keys (named) or bad values.
        """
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
        """Settings from a mapping (TOML, config.json).

        Args:
            data: the settings by field name.
            where: what the mapping came from, for error messages.

        Returns:
            The settings.

        Raises:
            UsageError: `data` is not a mapping, has unknown keys (named) or bad values.
        """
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
        """The settings as plain JSON types, as config.json holds them."""
        return json.loads(json.dumps(asdict(self)))


def _check_seeds(name: str, n) -> None:
    """A number of seeds: a whole number >= 1 whose seeds 0 .. n-1 fit a uint32."""
    from mjxcpg.validate import positive_int

    positive_int(name, n)
    if n - 1 > 2**32 - 1:
        raise UsageError(f"{name} must be at most {2**32}, got {n}")


def _names(value, what: str, kind: str) -> tuple[str, ...]:
    """A list of names, or a comma-separated string of them, as a tuple."""
    if isinstance(value, str):
        value = [a for a in value.split(",") if a]
    if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
        raise UsageError(f"{what} must be a list of {kind}, got {value!r}")
    return tuple(value)


def problem_dir(out: Path, cfg: CompareConfig, problem: str) -> Path:
    """Where a comparison's runs on `problem` lie: `out` itself for a one-problem comparison
    (the layout of every comparison before problems), `out/<problem>` in a suite."""
    return Path(out) / problem if cfg.suite else Path(out)


def run_dir(out: Path, algo: str, seed: int) -> Path:
    """Where one algorithm's run for one seed lives.

    Args:
        out: the comparison directory.
        algo: the algorithm's name, as given.
        seed: the run's seed.

    Returns:
        `out/<algorithm directory>/seed_<seed>`, the directory the name's file-system-safe form
        (`algorithms.dir_name`: `evosax:SNES` -> `evosax-SNES`; built-in names unchanged).
    """
    from mjxcpg.algorithms.registry import dir_name

    return Path(out) / dir_name(algo) / f"seed_{seed}"


def load_config(out: str | Path) -> CompareConfig:
    """The settings of the comparison in `out` (its config.json).

    Args:
        out: the comparison directory.

    Returns:
        The settings.

    Raises:
        RunError: `out` is not a directory, holds no config.json, or it is damaged.
    """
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


def check_same_config(cfg: CompareConfig, out: Path) -> None:
    """Refuse a comparison directory whose saved settings differ from `cfg`.

    Args:
        cfg: the settings given.
        out: the comparison directory.

    Raises:
        RunError: `out` holds no readable settings, or other ones (every difference named).
    """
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


@dataclass(frozen=True)
class Shard:
    """Shard `k` of `n` of a comparison's runs, of the algorithms `only` where it names some;
    `Shard(1, 1)` is all of them.

    `only` lets a study spend its time where it chooses (the cheap algorithms' seeds first, the
    costly ones in a later session); the comparison's settings, and so its directory, stay the
    same, and `mjxcpg show` reports the runs still to make.

    Args:
        k: which shard, 1 <= k <= n.
        n: how many shards.
        only: the algorithms whose runs to make (names of the comparison's `algos`); empty:
            every algorithm's.

    Raises:
        UsageError: `k` or `n` not an int, or not 1 <= k <= n; `only` not names.
    """

    k: int = 1
    n: int = 1
    only: tuple[str, ...] = ()

    def __post_init__(self):
        for name in ("k", "n"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise UsageError(f"shard {name} must be an int, got {v!r}")
        if not 1 <= self.k <= self.n:
            raise UsageError(f"shard K/N needs 1 <= K <= N, got {self.k}/{self.n}")
        object.__setattr__(self, "only", _names(self.only, "only", "algorithm names"))

    def check(self, cfg: CompareConfig) -> None:
        """Refuse an `only` that names an algorithm `cfg` does not compare."""
        bad = [a for a in self.only if a not in cfg.algos]
        if bad:
            raise UsageError(
                f"--only names algorithms the comparison does not run: {bad}; "
                f"it runs {', '.join(cfg.algos)}"
            )

    @classmethod
    def parse(cls, text: str) -> Shard:
        """The shard `"K/N"` as given on the command line, e.g. `--shard 2/8`.

        Raises:
            UsageError: not two whole numbers K/N with 1 <= K <= N.
        """
        parts = str(text).split("/")
        if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
            raise UsageError(f"--shard must be K/N with whole numbers, e.g. 2/8; got {text!r}")
        return cls(int(parts[0]), int(parts[1]))

    @property
    def whole(self) -> bool:
        """Whether this shard is the whole comparison (N = 1, every algorithm)."""
        return self.n == 1 and not self.only

    def __str__(self) -> str:
        return f"{self.k}/{self.n}" + (f" of {', '.join(self.only)}" if self.only else "")


def all_runs(cfg: CompareConfig) -> list[tuple[str, int]]:
    """Every (algorithm, seed) run of the comparison on its first problem (a suite runs each
    problem's as `cfg.of_problem(problem)`), seed by seed, in the order they are run.

    Args:
        cfg: the comparison's settings.

    Returns:
        [(algorithm, seed), ...].
    """
    problem = cfg.problems[0]
    algos = cfg.algos_on.get(problem, cfg.algos)
    return [
        (algo, seed)
        for seed in range(cfg.most_seeds)
        for algo in algos
        if seed < cfg.seeds_of(algo, problem)
    ]


def shard_runs(cfg: CompareConfig, shard: Shard) -> list[tuple[str, int]]:
    """The runs shard `shard` makes: (algorithm i, seed s) belongs to shard (i + s) mod N + 1,
    of the algorithms `shard.only` where it names some.

    The diagonal assignment spreads every algorithm over the shards (a shard per algorithm
    would leave the fast ones idle while BO's shard runs), and depends only on the settings,
    so any process computes the same split without talking to the others.

    Args:
        cfg: the comparison's settings.
        shard: which shard.

    Returns:
        The shard's (algorithm, seed) runs, in the order of `all_runs`.
    """
    return [
        (algo, seed)
        for algo, seed in all_runs(cfg)
        if (cfg.algos.index(algo) + seed) % shard.n == shard.k - 1
        and (not shard.only or algo in shard.only)
    ]


def all_lines(cfg: CompareConfig) -> tuple:
    """The lines every count table, test and figure shows.

    Args:
        cfg: the comparison's settings.

    Returns:
        The configured lines, then the walking line at every rung of the ladder (`LADDER`:
        strict, `WALKING` (the default), lenient).
    """
    return (*cfg.lines, *LADDER)
