"""Sweeps from Python: on this machine's cores, or as batched tasks on a Dask cluster.

Both write the same sweep directory as ``vibrosync sweep`` (``sweep.json``, the journal
``points.jsonl``, ``points.csv``) and resume from it; the table is byte for byte the same,
whatever ran it.
"""

from __future__ import annotations

import io
import os
from typing import Any, Callable, Optional, Union

from . import _core

__all__ = ["sweep"]


def _plan(description: Any) -> "_core.SweepPlan":
    if isinstance(description, _core.SweepPlan):
        return description
    if isinstance(description, os.PathLike):
        description = os.fspath(description)
    return _core.SweepPlan(description)


def _frame(csv: str, computed: int, skipped: int):
    import pandas as pd

    # Every cell as points.csv holds it: "NaN" and empty cells are missing values.
    df = pd.read_csv(io.StringIO(csv))
    df.attrs["computed"] = computed
    df.attrs["skipped"] = skipped
    return df


def _evaluate_batch(plan: "_core.SweepPlan", indices: list) -> list:
    """The task a Dask worker runs: the points of one batch, one after the other."""
    return _core._evaluate_batch(plan, list(indices))


def sweep(
    description: Union[str, os.PathLike, dict, "_core.SweepPlan"],
    out: Union[str, os.PathLike, None] = None,
    *,
    threads: Optional[int] = None,
    shard: Optional[str] = None,
    client: Any = None,
    batch_size: Optional[int] = None,
    progress: Optional[Callable[[int, int], None]] = None,
    return_csv: bool = False,
):
    """Run a sweep (docs/sweeps.md) and return its table (points.csv) as a pandas DataFrame.

    description: a built-in sweep name (``paper-regions``, ``paper-transmission``), a path to a
        sweep TOML file, a TOML text, a dict with the TOML structure, or a SweepPlan.
    out: the sweep directory (journal, points.csv); a directory of an interrupted run of the
        same sweep resumes it, one of another sweep is refused (SweepError). None: in memory.
    threads: worker threads of a local run (default one per core). Ctrl-C stops a local run
        with KeyboardInterrupt once the running points have finished (into the journal: the
        same call continues).
    shard: "K/N": compute only share K of N (point i is in share i mod N + 1), as
        ``vibrosync sweep --shard``; join the directories with ``vibrosync sweep merge``.
    client: a ``dask.distributed.Client``: the points are mapped as tasks of ``batch_size``
        points (default: about 4 batches per worker thread, at most 64 points), each finished
        batch appended to the journal on this machine as it arrives, so an interrupted sweep
        resumes; a lost worker's tasks are recomputed by Dask.
    progress: called as progress(done, total) after each batch (Dask) and at the end.
    return_csv: return the points.csv text instead of a DataFrame.

    The DataFrame has points.csv's columns (index, the axis values, per schedule interval
    w<k>_... results: speeds in r/min, 2alpha in deg, margins, flags, status); its attrs hold
    ``computed`` and ``skipped`` (points found done in ``out``).
    """
    plan = _plan(description)
    out = None if out is None else os.fspath(out)
    if client is None:
        csv, computed, skipped = _core._sweep_local(plan, out, threads, shard)
        if progress is not None:
            progress(len(csv.splitlines()) - 1, len(csv.splitlines()) - 1)
    else:
        if shard is not None:
            raise ValueError("shard: a Dask sweep computes every point (use one or the other)")
        csv, computed, skipped = _sweep_dask(plan, out, client, batch_size, progress)
    return csv if return_csv else _frame(csv, computed, skipped)


def _sweep_dask(plan, out, client, batch_size, progress):
    from distributed import as_completed

    store = _core._SweepStore(plan, out)
    todo = store.todo()
    total = len(todo) + store.skipped
    if todo:
        if batch_size is None:
            workers = client.scheduler_info().get("workers", {})
            slots = sum(w.get("nthreads", 1) for w in workers.values()) or 1
            batch_size = max(1, min(64, len(todo) // (4 * slots)))
        if batch_size < 1:
            raise ValueError(f"batch_size: must be >= 1, got {batch_size}")
        batches = [todo[i : i + batch_size] for i in range(0, len(todo), batch_size)]
        # The plan goes to every worker once, not with every task.
        [plan_f] = client.scatter([plan], broadcast=True, hash=False)
        futures = client.map(
            _evaluate_batch,
            [plan_f] * len(batches),
            batches,
            pure=False,
            retries=3,
        )
        done = store.skipped
        try:
            for _fut, rows in as_completed(futures, with_results=True):
                done += store.add(rows)
                if progress is not None:
                    progress(done, total)
        finally:
            # On an interruption the finished batches are in the journal; the rest is dropped.
            client.cancel(futures)
    csv = store.finish()
    return csv, total - store.skipped, store.skipped
