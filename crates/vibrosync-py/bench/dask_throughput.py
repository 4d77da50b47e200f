"""Points per second of a sweep: the local rayon sweep against a Dask LocalCluster on the same
machine.

    python bench/dask_throughput.py [SWEEP] [--workers N] [--batch B]

SWEEP defaults to the built-in paper-regions (400 points, theory and a 25 s simulation each).
The local run uses one thread per core; the cluster N worker processes of one thread each
(default: the number of cores). Both compute in memory (no directory); the tables are checked
equal.
"""

import argparse
import os
import time

import vibrosync


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("sweep", nargs="?", default="paper-regions")
    ap.add_argument("--workers", type=int, default=os.cpu_count())
    ap.add_argument("--batch", type=int, default=None)
    args = ap.parse_args()
    from distributed import Client, LocalCluster

    plan = vibrosync.SweepPlan(args.sweep)
    t0 = time.perf_counter()
    local = vibrosync.sweep(plan, return_csv=True)
    t_local = time.perf_counter() - t0
    with LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, Client(cluster) as client:
        client.run(lambda: __import__("vibrosync"))  # import on every worker first
        t0 = time.perf_counter()
        dask = vibrosync.sweep(plan, client=client, batch_size=args.batch, return_csv=True)
        t_dask = time.perf_counter() - t0
    assert dask == local, "the Dask table differs from the local one"
    n = len(plan)
    print(f"sweep {plan.name}: {n} points on {os.cpu_count()} cores")
    print(f"  local (rayon):                      {t_local:7.2f} s  {n / t_local:8.2f} points/s")
    print(f"  Dask LocalCluster ({args.workers} processes): {t_dask:7.2f} s  {n / t_dask:8.2f} points/s")
    print(f"  Dask / local: {t_local / t_dask:.2f}x the throughput; tables identical")


if __name__ == "__main__":
    main()
