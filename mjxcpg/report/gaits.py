"""The best gaits of a comparison's algorithms: chosen across each algorithm's seeds, re-walked
on the native backend and rendered as small animations, encoded as data URIs for the page."""

from __future__ import annotations

import base64
import io
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from mjxcpg.runtime.files import json_scalar
from mjxcpg.search.context import run_space

GAITS = 3  # best gaits shown per algorithm
# The animations: small and cheap (software OpenGL renders them on the CPU), the whole walk.
FRAME_WIDTH, FRAME_HEIGHT = 200, 150
FPS = 10.0


@dataclass
class Gait:
    """One evaluated set shown on the page: where it came from, what it scored, its walk."""

    algorithm: str
    seed: int
    index: int  # evaluation index in its run
    reward: float  # as recorded by the search
    walking_line: bool  # reward >= 0.07 and walks (counts.WALKING)
    record: dict  # every recorded field of the evaluation (fell, dx, dy, the gait, ...)
    params: np.ndarray  # physical units, in the run's space's order
    names: tuple[str, ...]
    docs: tuple[str, ...]
    image: str | None = None  # a data URI of the animation
    rewalk: dict | None = None  # the re-walk's result (native backend)


def _far(u: np.ndarray, kept: list[np.ndarray], radius: float) -> bool:
    """The thinning of `counts.distinct`: farther than `radius` from every kept point."""
    return all(np.linalg.norm(u - k) > radius for k in kept)


def best_gaits(runs: Sequence, n: int = GAITS, walking: str | None = None) -> list[Gait]:
    """An algorithm's best `n` sets across its runs (seeds): walking sets first (the walking
    line, best reward first), then, where fewer walk, the best of the rest; each farther than
    `counts.DISTINCT_RADIUS` in the unit cube from every set chosen before it.

    Args:
        runs: the algorithm's Histories, one per seed (runs without evaluations are skipped).
        n: how many sets to choose at most.
        walking: the rung the walking line is judged at (`run_outcomes`).

    Returns:
        The chosen sets as `Gait`s, in the order chosen (no image or re-walk yet).
    """
    from mjxcpg.search.counts import DISTINCT_RADIUS, on_walking_line
    from mjxcpg.study.compare.outcomes import run_outcomes

    pool = []  # (history, arrays, outcomes) per run that holds evaluations
    for h in runs:
        if h.n:
            pool.append((h, h.arrays(), run_outcomes(h, walking)))
    if not pool:
        return []
    reward = np.concatenate([o["reward"] for _, _, o in pool])
    walks = np.concatenate([on_walking_line(o["reward"], o["walking"]) for _, _, o in pool])
    u = np.concatenate([a["U"] for _, a, _ in pool])
    run = np.concatenate([np.full(len(o), i) for i, (_, _, o) in enumerate(pool)])
    local = np.concatenate([np.arange(len(o)) for _, _, o in pool])
    finite = np.isfinite(reward)
    order = np.argsort(-np.where(finite, reward, -np.inf), kind="stable")
    chosen: list[int] = []
    for want_walking in (True, False):
        for i in order:
            if len(chosen) == n:
                break
            if not finite[i] or bool(walks[i]) != want_walking:
                continue
            if _far(u[i], [u[j] for j in chosen], DISTINCT_RADIUS):
                chosen.append(int(i))
    out = []
    for i in chosen:
        h, a, _ = pool[run[i]]
        k = int(local[i])
        space = run_space(h.meta)
        params = a["params"][k] if "params" in a else space.from_unit(u[i][None])[0]
        record = {
            name: json_scalar(a[name][k])
            for name in h.field_names
            if name not in ("params", "reward_told") and np.ndim(a[name][k]) == 0
        }
        out.append(
            Gait(
                algorithm=str(h.meta.get("algorithm")),
                seed=int(h.meta.get("seed", 0)),
                index=k,
                reward=float(reward[i]),
                walking_line=bool(walks[i]),
                record=record,
                params=np.asarray(params, np.float64),
                names=space.names,
                docs=tuple(p.doc for p in space.params),
            )
        )
    return out


def encode(images: list[np.ndarray], fps: float) -> str:
    """Frames as an animated WebP data URI (a GIF where Pillow has no WebP)."""
    from PIL import Image, features

    pil = [Image.fromarray(f) for f in images]
    buf = io.BytesIO()
    kind = "webp" if features.check("webp") else "gif"
    extra = {"quality": 60, "method": 2} if kind == "webp" else {}
    duration = int(round(1000 / fps))
    pil[0].save(
        buf,
        format=kind.upper(),
        save_all=True,
        append_images=pil[1:],
        duration=duration,
        loop=0,
        **extra,
    )
    return f"data:image/{kind};base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def animate(
    gaits: list[Gait],
    horizon: int,
    model_path,
    cpg_start: str | None,
    space,
    progress: Callable[[str], None] | None = None,
    problem: str | None = None,
) -> str | None:
    """Re-walk every gait (native backend, the run's model, horizon, CPG start and problem) and
    render it; fills `Gait.image` and `Gait.rewalk`.

    The frames of every gait are rendered in one `render.frames` call (one GL context).

    Args:
        gaits: the gaits to re-walk and animate (filled in place).
        horizon: the walk's length in control steps.
        model_path: the model to walk (None: the packaged one).
        cpg_start: the run's CPG start, or None for the default.
        space: the run's `SearchSpace`.
        progress: called with a line of text per gait and before rendering.
        problem: the problem the runs were walked on (`walk.problems`); None: the report's.

    Returns:
        Why there are no animations (no offscreen OpenGL), or None where every gait has one.

    Raises:
        ModelError: a model file that does not load.
    """
    from mjxcpg.backends import providing
    from mjxcpg.media import render
    from mjxcpg.search.objective import make_evaluator

    if not gaits:
        return None
    ev = make_evaluator(providing("reference"), horizon, model_path, space, cpg_start, problem)
    try:
        render.check_available(ev.model)
    except render.RenderError as err:
        return str(err)
    every = max(1, round(1.0 / (FPS * ev.cfg.control_dt)))
    rows, lengths = [], []
    for k, g in enumerate(gaits):
        if progress:
            progress(f"re-walking gait {k + 1}/{len(gaits)} ({g.algorithm} seed {g.seed})")
        tr = ev.trace(g.params)
        g.rewalk = {
            key: tr.result[key] for key in ("reward", "fell", "steps", "dx", "dy", "walking")
        }
        q = tr.qpos[::every]
        rows.append(q)
        lengths.append(len(q))
    if progress:
        progress(f"rendering {sum(lengths)} frames")
    try:
        images = render.frames(
            ev.model, np.concatenate(rows), FRAME_WIDTH, FRAME_HEIGHT, shadows=False
        )
    except render.RenderError as err:
        return str(err)
    fps = 1.0 / (every * ev.cfg.control_dt)
    start = 0
    for g, n in zip(gaits, lengths, strict=True):
        g.image = encode(images[start : start + n], fps)
        start += n
    return None
