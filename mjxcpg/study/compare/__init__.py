"""The report's experiment: several algorithms, several seeds, counts at the standard lines.

`mjxcpg compare` runs every algorithm for every seed against one evaluator (each run a
`search.run_search` with its own History under DIR/<algo>/seed_<s>), then writes the resolved
settings (`config.json`), the counts over seeds at each checkpoint (`counts.csv`), the rank
tests between algorithms (`rank_tests.csv`) and the report's figure (`counts.png` /
`counts.svg`). `--shard K/N` runs one shard of the runs; `mjxcpg show DIR [DIR ...]` merges
directories and rebuilds the tables and figure from disk. The files: docs/design.md, "The run
directory"; the statistics, the settings, the shards and the merge: "Statistics and shards".

The package, one job per module: `config` (CompareConfig, TOML, config.json, Shard, run lists),
`runner` (check_compare, run_compare), `progress` (the status line), `results` (rewards,
outcomes and extra measures read back, transfer checks, count rows, rank tests), `text` (the
tables as text), `leaderboard` (the algorithms ranked by walking sets), `figure` (plot) and
`shown` (show). What a user calls is importable from here; the rest from its module.
"""

from mjxcpg.study.compare.config import CONFIG_FILE, CompareConfig, Shard, run_dir
from mjxcpg.study.compare.leaderboard import leaderboard_table
from mjxcpg.study.compare.outcomes import run_outcomes
from mjxcpg.study.compare.results import CLAIMS
from mjxcpg.study.compare.runner import run_compare
from mjxcpg.study.compare.shown import Shown, show
from mjxcpg.study.compare.text import format_extras, format_table, format_tests

__all__ = [
    "CLAIMS",
    "CONFIG_FILE",
    "CompareConfig",
    "Shard",
    "Shown",
    "format_extras",
    "format_table",
    "format_tests",
    "leaderboard_table",
    "run_compare",
    "run_dir",
    "run_outcomes",
    "show",
]
