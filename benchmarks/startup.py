"""Time from process start to the first MJX result, cold and warm (a script, not a test).

    python benchmarks/startup.py [--warm 3] [--sizes 30,50] [--n 8] [--horizon 10]

Each row is a new Python process, started the way a user starts `mjxcpg`: it imports the
package, builds `Evaluator(backend="mjx")`, compiles every pool that batches of `--sizes` need
(`Backend.prepare`; the default, the comparison's batches: GA's 30, random search's and BO's
50, which all run in the 32-slot pool on a CPU), and walks `--n` robots for `--horizon` control
steps. Rows:

- cold: empty caches (a fresh JAX compilation cache and a fresh program store);
- warm: the same caches again (medians of `--warm` processes);
- warm, JAX's cache only: the program store off (`MJXCPG_PROGRAM_DIR=off`), so `mjx.step` is
  traced and lowered as before the store existed, and only the compiled executable is cached.

The caches live in a temporary directory unless `--cache DIR` names one (then "cold" is only
cold if DIR is empty). Times are seconds from the parent's `Popen` to each phase, so Python's own
start is included.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD = """
import sys, time, json
t0 = float(sys.argv[1]); n, horizon = int(sys.argv[2]), int(sys.argv[3])
sizes = [int(s) for s in sys.argv[4].split(",")]
now = lambda: time.time() - t0
from mjxcpg.runtime.devices import use_cpu_cores
use_cpu_cores()
from mjxcpg.runtime import cache
cache.configure(); cache.quiet_loader()
import numpy as np
from mjxcpg.evaluator import Evaluator
from mjxcpg.walk.rollout import WalkConfig
from mjxcpg.walk.space import SearchSpace
t_import = now()
space = SearchSpace.default()
ev = Evaluator(space=space, backend="mjx", cfg=WalkConfig(horizon=horizon))
t_init = now()
ev.impl.prepare(sizes)
t_pools = now()
res = ev(space.sample(np.random.default_rng(0), n))
t_first = now()
traced = [p.traced for p in ev.impl.programs.values()]
print("RESULT " + json.dumps({"import": t_import, "evaluator": t_init, "pools": t_pools,
    "first_result": t_first, "pools_traced": traced, "pool_sizes": list(ev.impl.programs)}))
"""


def child(cache_dir: Path, store: str, args) -> dict:
    env = {
        **os.environ,
        "JAX_COMPILATION_CACHE_DIR": str(cache_dir),
        "MJXCPG_PROGRAM_DIR": store,
    }
    t0 = time.time()
    out = subprocess.run(
        [sys.executable, "-c", CHILD, repr(t0), str(args.n), str(args.horizon), args.sizes],
        capture_output=True,
        text=True,
        env=env,
    )
    if out.returncode != 0:
        raise RuntimeError(f"child failed (rc {out.returncode}):\n{out.stderr[-3000:]}")
    line = next(ln for ln in out.stdout.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT ") :])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--warm", type=int, default=3, help="warm processes per row (median)")
    ap.add_argument("--sizes", default="30,50", help="batch sizes whose pools are compiled")
    ap.add_argument("--n", type=int, default=8, help="walks in the first call")
    ap.add_argument("--horizon", type=int, default=10, help="control steps of the first call")
    ap.add_argument("--cache", type=Path, help="cache directory (default: a fresh temporary one)")
    ap.add_argument("--out", type=Path, default=Path("runs/startup.json"))
    args = ap.parse_args()
    root = args.cache or Path(tempfile.mkdtemp(prefix="mjxcpg-startup-"))
    jax_dir, store = root / "jax", root / "programs"
    rows = {}

    def row(name, runs):
        keys = ("import", "evaluator", "pools", "first_result")
        med = {k: sorted(r[k] for r in runs)[len(runs) // 2] for k in keys}
        rows[name] = {**med, "runs": runs}
        print(
            f"{name:24s} imports {med['import']:5.1f} s  evaluator {med['evaluator']:5.1f} s  "
            f"pools {runs[0]['pool_sizes']} ready {med['pools']:5.1f} s  "
            f"first result {med['first_result']:5.1f} s  (traced: {runs[0]['pools_traced']})",
            flush=True,
        )

    row("cold", [child(jax_dir, str(store), args)])
    row("warm", [child(jax_dir, str(store), args) for _ in range(args.warm)])
    row("warm, JAX's cache only", [child(jax_dir, "off", args) for _ in range(args.warm)])
    meta = {
        "sizes": args.sizes,
        "n": args.n,
        "horizon": args.horizon,
        "cpus": os.cpu_count(),
        "load": os.getloadavg(),
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"meta": meta, "rows": rows}, indent=2))
    print(f"load average {meta['load'][0]:.1f}; wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
