#!/usr/bin/env bash
# Side-by-side timing of vibrosync and its Python peers on paper-fig9 (see README.md here).
# Environment: REPEAT (peer repeats, default 5), VS_REPEAT (vibrosync repeats, default 20),
# PEER_RTOL (default 1e-8; everything also runs at vibrosync's default rtol when it differs;
# the peers also run with vibrosync's default method, rtol and max step),
# KEEP=DIR to keep the JSON files there, VIBROSYNC=PATH for another binary.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
cd "$here/../.."
REPEAT="${REPEAT:-5}"
VS_REPEAT="${VS_REPEAT:-20}"
PEER_RTOL="${PEER_RTOL:-1e-8}"
PEER_MAX_STEP=0.01  # the peers' max_step (vibrosync's simulate default)

cargo build --release -p vibrosync-cli
venv=target/peers-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
py="$venv/bin/python"
"$py" -m pip install -q -r benches/peers/requirements.txt

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
vs="${VIBROSYNC:-target/release/vibrosync}"  # override to test another build
peers=()
same=()

# vibrosync bench: its default (fast) setting, then dop853 with the peers' settings.
have_bench=0
if "$vs" bench --help >/dev/null 2>&1; then
    have_bench=1
    echo "vibrosync bench, default setting, $VS_REPEAT runs..." >&2
    if ! "$vs" bench paper-fig9 --repeat "$VS_REPEAT" --json "$tmp/vibrosync.json" >&2; then
        echo "warning: 'vibrosync bench' failed; no default vibrosync row" >&2
        rm -f "$tmp/vibrosync.json"
    fi
else
    echo "note: this vibrosync has no 'bench' subcommand yet; running the peers only" >&2
fi

rtols=("$PEER_RTOL")
if [ -f "$tmp/vibrosync.json" ]; then
    vs_rtol="$("$py" -c 'import json,sys; print(json.load(open(sys.argv[1])).get("rtol", ""))' "$tmp/vibrosync.json")"
    if [ -n "$vs_rtol" ] && "$py" -c 'import sys; sys.exit(float(sys.argv[1]) == float(sys.argv[2]))' "$vs_rtol" "$PEER_RTOL"; then
        rtols+=("$vs_rtol")
    fi
fi

have_numba=1
"$py" -c 'import numba' 2>/dev/null || { have_numba=0; echo "note: numba not importable; no numba row" >&2; }
for r in "${rtols[@]}"; do
    if [ "$have_bench" = 1 ]; then
        echo "vibrosync bench, dop853 rtol $r max step $PEER_MAX_STEP, $VS_REPEAT runs..." >&2
        if "$vs" bench paper-fig9 --repeat "$VS_REPEAT" --method dop853 --rtol "$r" \
            --max-step "$PEER_MAX_STEP" --json "$tmp/vibrosync-dop853-$r.json" >&2; then
            same+=(--vibrosync-same "$tmp/vibrosync-dop853-$r.json")
        else
            echo "warning: 'vibrosync bench --method dop853 --rtol $r' failed; row left out" >&2
        fi
    fi
    echo "scipy peer, rtol $r, $REPEAT runs..." >&2
    "$py" benches/peers/scipy_peer.py --repeat "$REPEAT" --rtol "$r" --json "$tmp/scipy-$r.json" >&2
    peers+=("$tmp/scipy-$r.json")
    if [ "$have_numba" = 1 ]; then
        echo "numba peer, rtol $r, $REPEAT runs..." >&2
        "$py" benches/peers/numba_peer.py --repeat "$REPEAT" --rtol "$r" --json "$tmp/numba-$r.json" >&2
        peers+=("$tmp/numba-$r.json")
    fi
done
# The peers with vibrosync's default method and setting (read from its bench JSON): dp54 is
# solve_ivp's RK45 and the numba dp54 port, dop853 solve_ivp's DOP853 and the numba dop853 port.
if [ -f "$tmp/vibrosync.json" ]; then
    read -r vs_m vs_r vs_h < <("$py" -c 'import json,sys
d = json.load(open(sys.argv[1]))
m = str(d.get("method", "")).split()[0] if d.get("method") else ""
print(m or "?", d.get("rtol", "?"), d.get("max_step", "?"))' "$tmp/vibrosync.json")
    case "$vs_m" in
        dp54*) sp_m=RK45; nb_m=dp54 ;;
        dop853*) sp_m=DOP853; nb_m=dop853 ;;
        *) sp_m=""; nb_m="" ;;
    esac
    dup=0  # dop853 at max step 0.01 and a tolerance of the loop above: rows exist already
    if [ "$nb_m" = dop853 ] && "$py" -c 'import sys; sys.exit(float(sys.argv[1]) != float(sys.argv[2]))' "$vs_h" "$PEER_MAX_STEP"; then
        for r in "${rtols[@]}"; do
            if "$py" -c 'import sys; sys.exit(float(sys.argv[1]) != float(sys.argv[2]))' "$r" "$vs_r"; then
                dup=1
            fi
        done
    fi
    if [ -z "$sp_m" ]; then
        echo "note: vibrosync's default method '$vs_m' has no peer; no same-method rows" >&2
    elif [ "$dup" = 0 ]; then
        echo "scipy peer, $sp_m rtol $vs_r max step $vs_h (vibrosync's default), $REPEAT runs..." >&2
        "$py" benches/peers/scipy_peer.py --method "$sp_m" --repeat "$REPEAT" --rtol "$vs_r" \
            --max-step "$vs_h" --json "$tmp/scipy-default.json" >&2
        peers+=("$tmp/scipy-default.json")
        if [ "$have_numba" = 1 ]; then
            echo "numba peer, $nb_m rtol $vs_r max step $vs_h (vibrosync's default), $REPEAT runs..." >&2
            "$py" benches/peers/numba_peer.py --method "$nb_m" --repeat "$REPEAT" --rtol "$vs_r" \
                --max-step "$vs_h" --json "$tmp/numba-default.json" >&2
            peers+=("$tmp/numba-default.json")
        fi
    fi
fi
echo "reference: scipy peer at rtol 1e-12..." >&2
"$py" benches/peers/scipy_peer.py --repeat 1 --rtol 1e-12 --json "$tmp/reference.json" --quiet

if [ -n "${KEEP:-}" ]; then
    mkdir -p "$KEEP"
    cp "$tmp"/*.json "$KEEP"/
fi
echo
"$py" benches/peers/compare.py --reference "$tmp/reference.json" \
    --vibrosync "$tmp/vibrosync.json" ${same[@]+"${same[@]}"} "${peers[@]}"
