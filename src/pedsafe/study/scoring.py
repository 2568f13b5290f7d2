"""Scoring the ok runs of a study: loss rows from their metrics (:func:`pedsafe.loss.estimate_batch`).

Below both the ledger (:mod:`pedsafe.study.store`, whose :meth:`Study.loss_with_omitted` scores
on demand) and the runner (:mod:`pedsafe.study.run`, which scores after the runs): it needs
only the loss stage and a study object with ``config``, ``unscored_runs`` and ``commit_losses``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING

from ..errors import InputError
from ..loss import METRIC_NAMES, estimate_batch

if TYPE_CHECKING:
    from .executors import Executor
    from .store import Study

__all__ = ["DEFAULT_SCORE_CHUNK", "LOSS_COLUMNS", "score_chunk", "score_runs"]

#: Loss columns of :func:`pedsafe.loss.estimate_batch`, in its order.
LOSS_COLUMNS: tuple[str, ...] = tuple(c for n in METRIC_NAMES for c in (n, f"{n}_se")) + (
    "fallback_draws",
    "uncoded_draws",
)
#: Ok runs scored per task and per committed transaction (a kill loses at most one chunk).
DEFAULT_SCORE_CHUNK = 50


def score_chunk(rows: Sequence[tuple[int, float, Mapping]], samples: int, seed: int, omit: str = "") -> list[dict]:
    """Loss rows for ``(design_id, speed_kph, metrics)`` with :func:`pedsafe.loss.estimate_batch`.

    Each row equals ``estimate_batch`` of that run alone (the uniforms are drawn once from
    ``default_rng(seed)`` and shared), so chunking and the executor do not change any value.
    """
    omit_regions = tuple(r for r in omit.split(",") if r)
    frame = estimate_batch([dict(m) for _, _, m in rows], samples=samples, seed=seed, omit_regions=omit_regions)
    out = []
    for (d, v, _), values in zip(rows, frame[list(LOSS_COLUMNS)].to_numpy(dtype=float), strict=True):
        out.append({"design_id": d, "speed_kph": v, **dict(zip(LOSS_COLUMNS, map(float, values), strict=True))})
    return out


def score_runs(
    study: Study,
    *,
    omit: str = "",
    chunk: int | None = None,
    executor: Executor | None = None,
    on_chunk: Callable[[int], None] | None = None,
) -> int:
    """Score every ok run of ``study`` without a loss row (for ``omit``); returns rows added."""
    size = DEFAULT_SCORE_CHUNK if chunk is None else chunk
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        raise InputError("chunk", chunk, "an integer >= 1")
    todo = study.unscored_runs(omit)
    chunks = [todo[i : i + size] for i in range(0, len(todo), size)]
    cfg = study.config
    if executor is None or len(chunks) < 2:
        results = (score_chunk(c, cfg.loss_samples, cfg.seed, omit) for c in chunks)
    else:
        results = executor.map_unordered(score_chunk, chunks, cfg.loss_samples, cfg.seed, omit, window=executor.workers)
    added = 0
    for rows in results:
        study.commit_losses(rows, omit)
        added += len(rows)
        if on_chunk is not None:
            on_chunk(len(rows))
    return added
