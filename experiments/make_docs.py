"""Regenerate every result the docs state: one command, so no number can drift from the code.

    python experiments/make_docs.py                 # every stage, in order (~1 h on 2 cores)
    python experiments/make_docs.py sweep fidelity  # some stages

Stages (each runs the user-facing `mjxcpg` commands or the library's measurements, writes its raw
results to docs/results/<stage>.json and its table into the docs page that holds it, between the
markers `<!-- make_docs:NAME -->` and `<!-- /make_docs:NAME -->`; each stage is a module of
experiments/docs_stages/ with a `run(fresh)` function, and docs_stages.common.PAGES names each
block's page):

- welded: the welded default model against `assets/nao/nao_v2.xml` (all 24 hinges) on the same
  1200 uniform sets and the README walkers: fall agreement, reward quantiles, counts, gaits.
- contact: the contact decision: the no-slip post-solver, the main solver's convergence and
  torsional friction on an in-place sway, the README walkers and BO's distinct walking gaits; the
  share of the walkers' stance slide made at the friction cone.
- sweep: `mjxcpg sweep -n 1200 --backend native --render-best` for seeds 0 and 1; the sweep table,
  the best walker's GIF, and tests/data/walkers.json (every walking set >= 0.1 of the two sweeps,
  which tests/study/test_fidelity.py holds to the contact limits).
- fidelity: servo step, push and contact measurements (mjxcpg.study.fidelity) on the model and on
  the 0.1 model (assets/nao/nao_v1.xml): the servo and contact tables.
- default: the default `mjxcpg compare` (random, GA, BO, seed 0), timed, with the walking line,
  distinct walking gaits, transfers and repeats.
- compare: `mjxcpg compare --config experiments/report.toml` (random, GA, BO, CMA-ES and the
  Optuna peers; 1200 each; 10 seeds) as shard processes side by side, then `mjxcpg show`: the
  counts table with the walking line (median and quartiles), distinct walking gaits, those that
  transfer and repeats per run, the rank tests and the report's claims on its lines and on walks,
  the figure.
- soles: the walking definition's limits on the soles over every walk of the compare stage's
  runs (read back): per algorithm, the steppers each limit keeps, the walking sets, the old
  `slip` limit's verdict beside them; the steppers' stance-slide rates and scuff shares.
- walk: the same under `--objective walk` (experiments/walk.toml: random, BO, CMA-ES, Optuna's
  CMA-ES; 10 seeds): what a search finds when only walks pay.
- bo_repeats: BO without its minimum separation (experiments/bo_repeats.toml, 10 seeds) against
  the compare stage's default BO: repeats and distinct walking gaits, rank-tested.
- study: the study of experiments/report.toml from its compact records (docs/results/study/,
  the finished runs of runs/docs/report added first): progress, the leaderboard, the declared
  confirmatory family (on all seeds and on the seeds the pilots did not see), the claims at every
  rung, the fixed-target table, the suite's aggregate, the seeds for 80 % power.
- variants: the 1200-evaluation comparison of random, GA, BO and CMA-ES (seed 0) on model variants
  (servos as in 0.1, friction 0.7 / 1.3, the report's CPG start): does the ranking hold?
- robustness: `mjxcpg robustness` on each algorithm's seed-0 run of the comparison.

Runs go to runs/docs/ (kept: a stage reuses a finished run, and `--fresh` starts again).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time

# the stages, in the order a bare `make_docs.py` runs them: each is docs_stages.<name>.run
STAGES = (
    "welded",
    "contact",
    "sweep",
    "fidelity",
    "default",
    "compare",
    "soles",
    "walk",
    "bo_repeats",
    "peers_pilot",
    "problems_pilot",
    "study",
    "variants",
    "robustness",
)


def stage(name: str):
    """The `run(fresh)` function of stage `name` (its module imported on first use)."""
    return importlib.import_module(f"docs_stages.{name}").run


def main(argv=None) -> int:
    """Run the stages named on the command line (default: all, in order)."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("stages", nargs="*", choices=[*STAGES, []], help="default: all, in order")
    p.add_argument("--fresh", action="store_true", help="rerun the stages' runs from scratch")
    args = p.parse_args(argv)
    os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count()}")
    for name in args.stages or STAGES:
        t0 = time.perf_counter()
        print(f"== {name}", flush=True)
        stage(name)(args.fresh)
        print(f"== {name}: {time.perf_counter() - t0:.0f} s", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
