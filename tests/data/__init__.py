"""The data the tests read, and the one loader of the README walkers."""

import json
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent
WALKERS_FILE = DATA / "walkers.json"  # the README walkers, found on the full model


def readme_walkers() -> np.ndarray:
    """The README walkers' parameter sets (k, 10), physical units, in the file's order."""
    return np.array([w["params"] for w in json.loads(WALKERS_FILE.read_text())["walkers"]])
