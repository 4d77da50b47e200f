"""Overhead of a Python call over the Rust run, paper-fig9 (40 s, 1 kHz, dop853 at rtol 1e-10).

    python bench/overhead.py [--repeat N] [--scenario NAME]

Side by side, alternating, N times each:
- python: `vibrosync.simulate(s)`: the run, its summary as a dict, the trajectory table and the
  raw states as numpy arrays (moved, not copied);
- rust: the same work in Rust alone (`_core._bench_rust`: the run, its summary, its table; no
  Python objects), and within it the run alone (`simulate::simulate`).
Prints the medians and the overhead = median(python) / median(rust) - 1.
"""

import argparse
import statistics
import time

import vibrosync
from vibrosync import _core


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=21)
    ap.add_argument("--scenario", default="paper-fig9")
    args = ap.parse_args()
    s = vibrosync.Scenario(args.scenario)
    vibrosync.simulate(s)  # warm up (page faults, caches)
    _core._bench_rust(s, 1)
    py, rust, run = [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = vibrosync.simulate(s)
        py.append(time.perf_counter() - t0)
        del r
        [(total, alone)] = _core._bench_rust(s, 1)
        rust.append(total)
        run.append(alone)
    mp, mr, mu = (statistics.median(v) for v in (py, rust, run))
    print(f"scenario {args.scenario}, {args.repeat} runs each, medians:")
    print(f"  python vibrosync.simulate:           {mp * 1e3:8.2f} ms")
    print(f"  rust run + summary + table:          {mr * 1e3:8.2f} ms")
    print(f"  rust run alone (simulate::simulate): {mu * 1e3:8.2f} ms")
    print(f"overhead of the Python call over the Rust work: {100 * (mp / mr - 1):+.2f} %")
    print(f"over the run alone:                             {100 * (mp / mu - 1):+.2f} %")


if __name__ == "__main__":
    main()
