"""A sweep on a Dask cluster: one task per shard, then the shards merged into the same
``samples.csv`` and ``summary.json`` as one run on one machine (the draws depend only on the
seed and the sample id, never on where or in which order they ran).

>>> from dask.distributed import Client, LocalCluster          # doctest: +SKIP
>>> from parallel_npd.dask import sweep_on_dask                  # doctest: +SKIP
>>> with Client(LocalCluster(n_workers=2, threads_per_worker=1)) as client:  # doctest: +SKIP
...     summary = sweep_on_dask(client, "payload", "out/payload", shards=8, samples=400)

Every worker runs ``parallel_npd.sweep(..., shard=(k, n))`` on its own cores (``threads``
per task, default 1) and writes its shard directory under ``out``; the workers must see the
same file system (one machine, or a shared disk as on a SLURM cluster: see
``sweeps/slurm/``). Laws written in Python must be registered in every worker process (a
Dask worker plugin, or ``processes=False``); the built-in laws need nothing.
"""

from __future__ import annotations

from pathlib import Path

from ._native import merge, sweep

__all__ = ["sweep_on_dask"]


def _shard(source: str, out: str, k: int, n: int, options: dict) -> str:
    sweep(source, out, shard=(k, n), **options)
    return out


def sweep_on_dask(client, source, out, shards: int, threads: int = 1, **options) -> dict:
    """Runs the sweep ``source`` (a file or shipped name) as ``shards`` tasks of ``client``
    (a ``dask.distributed.Client``), each into ``out/shard_K``, then merges them into
    ``out``. ``options`` are ``sweep``'s (``samples``, ``duration``, ``seed``, ``model``).
    Returns the merged ``summary.json`` as a dict."""
    if shards < 1:
        raise ValueError(f"shards: needs at least 1, got {shards}")
    out = Path(out)
    source = str(Path(source).resolve()) if Path(source).exists() else str(source)
    dirs = [out / f"shard_{k}" for k in range(1, shards + 1)]
    options = dict(options, threads=threads)
    futures = [
        client.submit(_shard, source, str(d), k, shards, options, pure=False)
        for k, d in enumerate(dirs, start=1)
    ]
    client.gather(futures)
    return merge(out, dirs)
