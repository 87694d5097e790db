#!/usr/bin/env bash
# Volume against cost for position-correction settings, in one call: the peer dam break
# (peers/salva/dam_break_peer.ron: 48 x 48 x 12 cells, 27,648 particles) run with each variant
# below at 1/60 s frames at CFL 1 (33 frames, 0.45 s), at CFL 2 (33 frames, 0.55 s) and at
# 1/240 s frames (72 frames, 0.3 s). Prints, per run, the worst volume loss through the run
# at the 3-cell scale (volume_3h_m3 over M/rho0 - 1, issue #15's measure), the loss at the
# end, the largest total mechanical energy over its start, and the median GPU ms a frame
# (the sum of the stage columns of stats.csv), as a markdown table.
#
#   scripts/volume-sweep.sh [--out DIR]
#
# PHASEFLUID_BIN=path uses that runner (default target/release/phasefluid).
set -euo pipefail
cd "$(dirname "$0")/.."
out=target/volume-sweep
while [ $# -gt 0 ]; do
    case $1 in
    --out) out=$2; shift 2 ;;
    -h | --help) sed -n '2,12p' "$0"; exit 0 ;;
    *) echo "unknown argument $1 (see --help)" >&2; exit 2 ;;
    esac
done
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
bin=${PHASEFLUID_BIN:-target/release/phasefluid}
[ -x "$bin" ] || { echo "no runner at $bin (cargo build --release --features viewer --bin phasefluid)" >&2; exit 1; }
mkdir -p "$out"
scene=peers/salva/dam_break_peer.ron
grep -q 'max_substeps: 4,' "$scene" || { echo "no max_substeps in $scene" >&2; exit 1; }

# name|settings (inserted into the scene's solver block)
variants=(
    "former: once a frame, 1 pass of up to 10, relaxation 0.5|correct_every_substep: false, density_passes: 1, density_iterations: 10, density_relaxation: 0.5,"
    "once a frame, 2 passes of 2, relaxation 1.5|correct_every_substep: false, density_passes: 2, density_iterations: 2, density_relaxation: 1.5,"
    "every substep, 1 pass of 2, relaxation 1|correct_every_substep: true, density_passes: 1, density_iterations: 2, density_relaxation: 1.0,"
    "every substep, 1 pass of 2, relaxation 1.5|correct_every_substep: true, density_passes: 1, density_iterations: 2, density_relaxation: 1.5,"
    "every substep, 2 passes of 2, relaxation 1|correct_every_substep: true, density_passes: 2, density_iterations: 2, density_relaxation: 1.0,"
    "every substep, 2 passes of 1, relaxation 1.5|correct_every_substep: true, density_passes: 2, density_iterations: 1, density_relaxation: 1.5,"
    "**default: every substep, 2 passes of 2, relaxation 1.5**|"
)
# label|cfl|frame_dt|frames
runs=("1/60 s, CFL 1|1.0|0.0166666667|33" "1/60 s, CFL 2|2.0|0.0166666667|33" "1/240 s|1.0|0.0041666667|72")

summary() { # stats.csv -> "worst %, end %, E, ms"
    python3 - "$1" <<'PY'
import csv, statistics, sys
rows = list(csv.DictReader(open(sys.argv[1])))
v = [float(r["volume_3h_m3"]) / (float(r["liquid_kg"]) / 1000.0) - 1.0 for r in rows]
e = [float(r["kinetic_energy_j"]) + float(r["potential_energy_j"]) for r in rows]
ms = [sum(float(r[k]) for k in r if k.startswith("ms_")) for r in rows]
print(f"{-min(v) * 100:.2f} % ({-v[-1] * 100:.2f} %), E {max(e) / e[0]:.4f}, {statistics.median(ms):.0f} ms")
PY
}

echo "# volume-sweep on $("$bin" --version 2>/dev/null || echo phasefluid) at $(git rev-parse --short HEAD)$(git diff --quiet || echo '+changes'), nproc $(nproc)"
header="| variant |"
sep="|---|"
for r in "${runs[@]}"; do header+=" ${r%%|*} |"; sep+="---|"; done
echo "$header"
echo "$sep"
i=0
for v in "${variants[@]}"; do
    name=${v%%|*}
    set_=${v#*|}
    line="| $name |"
    j=0
    for r in "${runs[@]}"; do
        IFS='|' read -r _ cfl dt frames <<<"$r"
        f="$out/v${i}_r${j}"
        sed "s/max_substeps: *4,/max_substeps: 4, $set_/; s/cfl: *1\.0/cfl: $cfl/; s/frame_dt: *[0-9.]*/frame_dt: $dt/" "$scene" >"$f.ron"
        if "$bin" run "$f.ron" --steps "$frames" --out "$f" >"$f.log" 2>&1; then
            line+=" $(summary "$f/stats.csv") |"
        else
            line+=" failed ($f.log) |"
        fi
        j=$((j + 1))
    done
    echo "$line"
    i=$((i + 1))
done
echo
echo "worst loss through the run (loss at the end), the largest mechanical energy over its start, the median GPU ms a frame"
grep -h -m1 -o 'AdapterInfo { name: "[^"]*"' "$out"/v0_r0.log | sed 's/AdapterInfo { name: /adapter: /' || true
