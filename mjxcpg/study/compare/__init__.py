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

The package, one job per module: `config` (CompareConfig, TOML, config.json, Shard, run lists),
`runner` (check, run_compare), `progress` (the status line), `results` (rewards, outcomes and
extra measures read back, transfer checks, count table, rank tests), `text` (the tables as
text), `leaderboard` (the algorithms ranked by walking sets), `figure` (plot) and `shown`
(show). Every public name is importable from here.
"""

from mjxcpg.study.compare.config import (
    CONFIG_FILE,
    CompareConfig,
    Shard,
    all_lines,
    all_runs,
    check_same_config,
    load_config,
    run_dir,
    shard_runs,
)
from mjxcpg.study.compare.figure import plot
from mjxcpg.study.compare.leaderboard import leaderboard, leaderboard_rows, leaderboard_table
from mjxcpg.study.compare.progress import Progress
from mjxcpg.study.compare.results import (
    CLAIMS,
    TESTED_EXTRAS,
    check_transfers,
    count_table,
    extra_tests,
    extras_rows,
    load_rewards,
    native_evaluator,
    rank_tests,
    run_extras,
    run_outcomes,
)
from mjxcpg.study.compare.runner import check, run_compare, timing_file
from mjxcpg.study.compare.shown import Shown, show, write_csv
from mjxcpg.study.compare.text import (
    counts_table,
    extras_table,
    format_extras,
    format_table,
    format_tests,
    tests_tables,
)

__all__ = [
    "CLAIMS",
    "CONFIG_FILE",
    "TESTED_EXTRAS",
    "CompareConfig",
    "Progress",
    "Shard",
    "Shown",
    "all_lines",
    "all_runs",
    "check",
    "check_same_config",
    "check_transfers",
    "count_table",
    "counts_table",
    "extra_tests",
    "extras_rows",
    "extras_table",
    "format_extras",
    "format_table",
    "format_tests",
    "leaderboard",
    "leaderboard_rows",
    "leaderboard_table",
    "load_config",
    "load_rewards",
    "native_evaluator",
    "plot",
    "rank_tests",
    "run_compare",
    "run_dir",
    "run_extras",
    "run_outcomes",
    "shard_runs",
    "show",
    "tests_tables",
    "timing_file",
    "write_csv",
]
