"""Robustness re-check: do qualified parameter sets still walk on a perturbed robot?

A sim-to-real proxy the report lacked. Every candidate walks `trials` times, each on its own
perturbed model, all in one batched native evaluation (`Evaluator.perturbed`):

- floor and sole friction scaled by U(0.6, 1.2) (a real floor is rarely the nominal 1.0);
- every link mass scaled by U(0.9, 1.1), independently (the report's ±10 %);
- servo stiffness kp scaled by U(0.8, 1.2) for all servos together (battery, temperature);
- the stand pose's joint angles offset by N(0, 0.02 rad) (where NAO really starts from).

The report is the fraction of trials that still clear each standard line, per candidate and
overall.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from mjxcpg.search.counts import STANDARD_LINES, WALKING, on_walking_line


@dataclass(frozen=True)
class Perturbations:
    """Ranges of the perturbations (see the module docstring)."""

    friction: tuple[float, float] = (0.6, 1.2)
    mass: tuple[float, float] = (0.9, 1.1)
    kp: tuple[float, float] = (0.8, 1.2)
    pose_std: float = 0.02  # rad

    def sample(self, model, n: int, rng: np.random.Generator) -> tuple[dict, np.ndarray]:
        """Per-walk model fields and stand-pose offsets for n walks."""
        f = rng.uniform(*self.friction, size=(n, 1, 1))
        friction = model.geom_friction[None] * np.concatenate(
            [f, np.ones((n, 1, 2))], axis=2
        )  # sliding friction only; torsional and rolling as modelled
        mass = model.body_mass[None] * rng.uniform(*self.mass, size=(n, model.nbody))
        k = rng.uniform(*self.kp, size=(n, 1))
        gain = np.repeat(model.actuator_gainprm[None], n, axis=0)
        bias = np.repeat(model.actuator_biasprm[None], n, axis=0)
        gain[:, :, 0] *= k
        bias[:, :, 1] *= k  # a position servo's force is kp·(target − q): both terms scale
        noise = np.zeros((n, model.nq))
        noise[:, 7:] = rng.normal(0.0, self.pose_std, size=(n, model.nq - 7))
        fields = {
            "geom_friction": friction,
            "body_mass": mass,
            "actuator_gainprm": gain,
            "actuator_biasprm": bias,
        }
        return fields, noise


def recheck(
    evaluator,
    params: np.ndarray,
    trials: int = 16,
    seed: int = 0,
    perturbations: Perturbations = Perturbations(),
    lines=STANDARD_LINES,
) -> dict:
    """Re-walk every parameter set `trials` times on perturbed robots; fractions per line."""
    x = np.atleast_2d(np.asarray(params, np.float64))
    if len(x) == 0:
        raise ValueError("no parameter sets to re-check")
    if isinstance(trials, bool) or not isinstance(trials, int) or trials < 1:
        raise ValueError(f"trials must be a positive integer, got {trials!r}")
    rng = np.random.default_rng(seed)
    reps = np.repeat(x, trials, axis=0)
    fields, noise = perturbations.sample(evaluator.model, len(reps), rng)
    res = evaluator.perturbed(reps, fields, noise)
    r = res.reward.reshape(len(x), trials)
    out = {
        "trials": trials,
        "seed": seed,
        "perturbations": asdict(perturbations),
        "rewards": r.tolist(),
        "fell_fraction": float(res.fell.mean()),
    }
    for line in lines:
        hit = r < line if line < 0 else r >= line
        out[f"fraction_{'below' if line < 0 else 'at_or_above'}_{line}"] = float(hit.mean())
        out[f"per_set_{line}"] = hit.mean(axis=1).tolist()
    # the walking line: still >= 0.07 and still stepping without sliding on the perturbed robot
    walks = on_walking_line(res.reward, res.walking)
    walks = walks.reshape(len(x), trials)
    out[f"fraction_{WALKING}"] = float(walks.mean())
    out[f"per_set_{WALKING}"] = walks.mean(axis=1).tolist()
    return out
