#!/usr/bin/env python3
"""Makes the markdown table of run.sh from the JSON files of vibrosync bench and the peers.

    compare.py --reference REF.json [--vibrosync VS.json] [--vibrosync-same VS2.json ...]
               PEER.json ...

Deviation columns: the largest |speed - reference| over every rotor of every schedule window
(r/min) and the largest |phase - reference| over every window (deg, difference taken modulo
360 into [-180, 180]), where the reference is the JSON given as --reference (run.sh: the SciPy
peer at rtol 1e-12). Ratio: the row's median wall time over the median of --vibrosync
(vibrosync bench with its default, fast setting); "same settings": over the median of the
--vibrosync-same row (vibrosync bench --method dop853 --max-step 0.01) at the row's rtol.
A vibrosync file that is missing or unreadable is reported and left out.
"""

import argparse
import json
import os
import platform
import sys


def load(path):
    with open(path) as f:
        return json.load(f)


def deviations(res, ref):
    """(max |d speed|, max |d phase|) against the reference, matching windows by interval."""
    by_iv = {tuple(round(v, 9) for v in w["interval"]): w for w in ref.get("windows", [])}
    ds, dp = None, None
    for w in res.get("windows", []):
        r = by_iv.get(tuple(round(v, 9) for v in w["interval"]))
        if r is None:
            continue
        for a, b in zip(w.get("speed_rpm", []), r.get("speed_rpm", [])):
            d = abs(a - b)
            ds = d if ds is None else max(ds, d)
        for a, b in zip(w.get("phase_deg", []), r.get("phase_deg", [])):
            d = abs((a - b + 180.0) % 360.0 - 180.0)
            dp = d if dp is None else max(dp, d)
    return ds, dp


def fmt_e(v):
    return "n/a" if v is None else f"{v:.1e}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--reference", required=True)
    ap.add_argument("--vibrosync")
    ap.add_argument("--vibrosync-same", action="append", default=[])
    ap.add_argument("peers", nargs="*")
    a = ap.parse_args()

    ref = load(a.reference)

    def read(path):
        if not path or not os.path.exists(path):
            return None
        try:
            return load(path)
        except (OSError, ValueError) as e:
            print(f"note: cannot read {path}: {e}", file=sys.stderr)
            return None

    rows = []
    vs = read(a.vibrosync)
    if vs is not None:
        vs["peer"] = "vibrosync (Rust), default"
        rows.append(vs)
    same = []
    for p in a.vibrosync_same:
        r = read(p)
        if r is not None:
            r["peer"] = "vibrosync (Rust), peers' settings"
            rows.append(r)
            same.append(r)
    for p in a.peers:
        r = read(p)
        if r is None:
            print(f"note: {p} missing, left out", file=sys.stderr)
        else:
            rows.append(r)

    # Group by tolerance (in order of first appearance), vibrosync's row first in each group.
    head, rest = rows[:1] if vs is not None else [], rows[1:] if vs is not None else rows
    order = []
    for r in rest:
        if r.get("rtol") not in order:
            order.append(r.get("rtol"))
    rows = head + sorted(rest, key=lambda r: order.index(r.get("rtol")))

    def same_for(r):
        for v in same:
            if isinstance(v.get("rtol"), (int, float)) and isinstance(r.get("rtol"), (int, float)) \
                    and abs(v["rtol"] - r["rtol"]) <= 1e-9 * abs(r["rtol"]):
                return v.get("wall_ms_median")
        return None

    base = vs.get("wall_ms_median") if vs else None
    ref_name = f"{ref.get('peer', 'reference')} at rtol {ref.get('rtol', '?'):g}"
    print(f"Reference for the deviation columns: {ref_name} "
          "(all three schedule windows, both rotors).\n")
    print("| program | method / tolerance | wall median ms | wall min ms | RHS evaluations "
          "| max \\|speed - ref\\| r/min | max \\|phase - ref\\| deg | median / vibrosync "
          "| median / vibrosync same settings |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        ds, dp = deviations(r, ref)
        med = r.get("wall_ms_median")
        ratio = f"{med / base:.2f}" if (base and med is not None) else "n/a"
        sm = same_for(r)
        ratio_same = f"{med / sm:.2f}" if (sm and med is not None) else "n/a"
        method = r.get("method", "?")
        rtol = r.get("rtol")
        tol = f"rtol {rtol:g}" if isinstance(rtol, (int, float)) else f"rtol {rtol}"
        if isinstance(r.get("max_step"), (int, float)):
            tol += f", max step {r['max_step']:g} s"
        extra = ""
        if "compile_ms" in r:
            extra = f" (+{r['compile_ms']:.0f} ms compile, excluded)"
        print(f"| {r.get('peer', '?')} | {method}, {tol} | "
              f"{med:.1f}{extra} | {r.get('wall_ms_min', float('nan')):.1f} | "
              f"{r.get('rhs_evaluations', 'n/a')} | {fmt_e(ds)} | {fmt_e(dp)} | {ratio} "
              f"| {ratio_same} |")
    if vs is None:
        print("\n(no vibrosync row: `vibrosync bench` was not available or failed)")
    versions = [f"Python {platform.python_version()}"]
    for r in rows:
        for k in ("scipy", "numba"):
            if k in r and f"{k} {r[k]}" not in versions:
                versions.append(f"{k} {r[k]}")
    print(f"\n{os.cpu_count()} CPUs; {', '.join(versions)}.")


if __name__ == "__main__":
    main()
