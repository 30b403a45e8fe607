"""No walk blows up: the 1024 corners of the box and 2000 uniform sets, divergences counted.

    python experiments/blowups.py --backend mjx      # or native

Prints the counts and writes docs/results/blowups_<backend>.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from itertools import product
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--backend", choices=("mjx", "native"), default="native")
    p.add_argument("-n", type=int, default=2000, help="uniform sets besides the corners")
    args = p.parse_args(argv)
    from mjxcpg.runtime import cache
    from mjxcpg.runtime.devices import use_cpu_cores

    use_cpu_cores()
    cache.configure()
    import numpy as np

    from mjxcpg.evaluator import Evaluator
    from mjxcpg.walk.space import SearchSpace

    space = SearchSpace.default()
    corners = np.array(list(product(*zip(space.low, space.high, strict=True))))
    x = np.concatenate([corners, space.sample(np.random.default_rng(2), args.n)])
    t0 = time.perf_counter()
    res = Evaluator(space=space, backend=args.backend)(x)
    out = {
        "backend": args.backend,
        "corners": len(corners),
        "uniform": args.n,
        "diverged_corners": int(res.diverged[: len(corners)].sum()),
        "diverged_uniform": int(res.diverged[len(corners) :].sum()),
        "fell": float(res.fell.mean()),
        "wall_s": time.perf_counter() - t0,
    }
    print(json.dumps(out))
    results = ROOT / "docs" / "results"
    results.mkdir(parents=True, exist_ok=True)
    (results / f"blowups_{args.backend}.json").write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
