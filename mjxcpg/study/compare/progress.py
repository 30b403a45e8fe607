"""The comparison's status line on stderr: run, evaluations done, best, counts, time left."""

from __future__ import annotations

import sys
import time

from mjxcpg.search.counts import short_label

__all__ = ["Progress"]


class Progress:
    """One status line: algorithm, evaluations done, best, counts and time left.

    On a terminal the line is rewritten in place; where stderr is not one (a log file, a batch
    job) each update is a line of its own.

    Time left is estimated per algorithm (BO's model fits make it slower per evaluation than
    random search or the GA), from live batches only (replayed ones cost no simulation).

    Use: call `start_run(seed)` before each run, then pass the meter as `run_search`'s
    `progress` callback, which calls it with each batch's progress record.

    Args:
        runs: the algorithm of every run, in the order they are run.
        budget: evaluations per run.
    """

    def __init__(self, runs: list[str], budget: int):
        self.runs, self.budget = runs, budget  # the algorithm of every run, in order
        self.rate: dict[str, list[float]] = {}  # algorithm -> [live seconds, live evaluations]
        self.t0 = self.last = time.perf_counter()
        self.index, self.seed, self.run_done = -1, 0, 0

    def elapsed(self) -> float:
        """Seconds since the meter was made."""
        return time.perf_counter() - self.t0

    def start_run(self, seed: int) -> None:
        """Move on to the next run in `runs`, of seed `seed`."""
        self.index += 1
        self.seed, self.run_done = seed, 0
        self.last = time.perf_counter()

    def _per_eval(self, algo: str) -> float:
        """Live seconds per evaluation of `algo`, else of every algorithm measured so far."""
        s, n = self.rate.get(algo, (0.0, 0))
        if n:
            return s / n
        known = [v for v in self.rate.values() if v[1]]
        return sum(v[0] for v in known) / max(sum(v[1] for v in known), 1)

    def __call__(self, p: dict) -> None:
        """Print the status line for progress record `p`.

        Args:
            p: `run_search`'s progress record: algorithm, done, budget, best_reward, counts
                (line -> count) and replayed (whether the batch was read back, not walked).
        """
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
