#!/usr/bin/env bash
# The GPU checks in one call that fits a 15-minute device lease: the paper's Table 3 set at
# its full size (all six scenes, the gas ones included), the pressure solver against
# resolution (multigrid and Jacobi side by side), the shipped dam break, and the game-size gas
# scenes (the boiling pot, sub-grid bubbles), each under its own time limit, printed as
# Markdown with the adapter named. Build first (`cargo test --no-run --features viewer` builds the runner).
#
#   scripts/gpu-bench.sh [OUT]      (OUT: folder for the three reports, default target/gpu-bench)
set -uo pipefail
cd "$(dirname "$0")/.."
out=${1:-target/gpu-bench}
mkdir -p "$out"
bin=${PHASEFLUID_BIN:-target/debug/phasefluid}
[ -x "$bin" ] || { echo "no runner at $bin: build it with cargo test --no-run --features viewer"; exit 1; }
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}

step() {
    local name=$1 limit=$2
    shift 2
    echo "== $name (at most ${limit}s)"
    timeout "$limit" "$bin" "$@" >"$out/$name.md" 2>"$out/$name.log"
    local rc=$?
    [ $rc -eq 124 ] && echo "   ran past ${limit}s: partial" >>"$out/$name.md"
    cat "$out/$name.md"
}

step dam_break 90 bench assets/scenes/dam_break.ron --steps 60 --warmup 10
step solvers 240 bench --solvers --steps 20 --warmup 10 --widths 32,64,128,256
step paper 300 bench --paper --full-size --steps 30
step gas 90 bench assets/scenes/boiling_pot.ron assets/scenes/bubbles.ron --steps 30 --warmup 30
