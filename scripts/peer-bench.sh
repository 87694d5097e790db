#!/usr/bin/env bash
# Side by side with a peer: the same dam break (a column a x 2a x a, a = 0.146 m, in the
# corner of a closed 4a x 4a x a tank, 27,648 particles) simulated by salva3d's DFSPH
# (peers/salva, its own crate) and by phasefluid (peers/salva/dam_break_peer.ron) at
# frame_dt 1/60 s and 1/240 s at CFL 1, at 1/60 s at CFL 2 (the default position correction,
# after every substep), and at 1/60 s with the former once-a-frame correction (one pass, half
# the shift) at CFL 1 and 2, for the same simulated time.
# Prints each one's wall seconds per simulated second and the ratios, the front x/a against
# t sqrt(g/a) at matching times, and each one's volume drift at the end; the adapter
# phasefluid ran on and nproc.
#
#   scripts/peer-bench.sh [--seconds T] [--every S] [--out DIR]
#
# T: simulated seconds (default 0.5); S: interval of the front table (default 0.05 s);
# DIR: outputs (default target/peer-bench: salva.csv, the phasefluid runs' stats.csv, logs).
# PHASEFLUID_BIN=path uses that runner instead of target/debug/phasefluid.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=0.5
every=0.05
out=target/peer-bench
while [ $# -gt 0 ]; do
    case $1 in
    --seconds) seconds=$2; shift 2 ;;
    --every) every=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    -h | --help) sed -n '2,16p' "$0"; exit 0 ;;
    *) echo "unknown argument $1 (see --help)" >&2; exit 2 ;;
    esac
done
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
mkdir -p "$out"
scene=peers/salva/dam_break_peer.ron

echo "== building the salva peer (peers/salva, release)"
cargo build --release --quiet --manifest-path peers/salva/Cargo.toml
peer=peers/salva/target/release/salva-peer

bin=${PHASEFLUID_BIN:-target/debug/phasefluid}
if [ ! -x "$bin" ]; then
    # The dev profile the tests use (the crate at opt-level 1, its dependencies at 3), not
    # --release: the simulation's work is in the WGSL shaders, which the driver compiles the
    # same either way, and a release build is a second full dependency build (~25 min on two
    # cores). Built by `cargo test --no-run` as scripts/gpu-bench.sh and same-state.sh do:
    # a plain `cargo build --bin phasefluid` leaves out the dev-dependencies' features
    # (naga_oil's defaults) and so rebuilds bevy's render crates that the tests already built.
    echo "== building the phasefluid runner ($bin)"
    cargo test --no-run --features viewer
fi

now() { date +%s.%N; }

# the 1/240 s run: the same scene with another frame_dt (the run subcommand takes the
# scene's solver settings as they are)
scene240="$out/dam_break_peer_240.ron"
sed 's/frame_dt: *[0-9.]*/frame_dt: 0.0041666667/' "$scene" >"$scene240"
grep -q 'frame_dt: 0.0041666667' "$scene240" || { echo "no frame_dt in $scene" >&2; exit 1; }
# and 1/60 s frames at CFL 2 (the substeps twice as long: speed against error, both reported)
scene60c2="$out/dam_break_peer_cfl2.ron"
sed 's/cfl: *1\.0/cfl: 2.0/' "$scene" >"$scene60c2"
grep -q 'cfl: 2.0' "$scene60c2" || { echo "no cfl in $scene" >&2; exit 1; }
# and 1/60 s frames with the correction shipped before stop 36: once a frame, in one pass of up
# to 10 iterations, half the shift (volume against cost)
scene60s="$out/dam_break_peer_frame.ron"
sed 's/max_substeps: *4,/max_substeps: 4, density_relaxation: 0.5, correct_every_substep: false, density_passes: 1, density_iterations: 10,/' "$scene" >"$scene60s"
grep -q 'correct_every_substep: false' "$scene60s" || { echo "no max_substeps in $scene" >&2; exit 1; }
scene60sc2="$out/dam_break_peer_frame_cfl2.ron"
sed 's/cfl: *1\.0/cfl: 2.0/' "$scene60s" >"$scene60sc2"

# frames for T at frame_dt, and 10 % more: a frame that runs out of substeps (max_substeps 4
# at CFL 1) advances less than frame_dt, so T frames' worth can fall short of T; the tables
# read phasefluid at T itself (linear between frames), the rates use its last frame's time
steps_for() { python3 -c "import math,sys; n=float(sys.argv[1])/float(sys.argv[2]); print(math.ceil(n-1e-6)+math.ceil(0.1*n))" "$seconds" "$1"; }
n60=$(steps_for 0.0166666667)
n240=$(steps_for 0.0041666667)

pf_run() { # name scene steps
    local t0 t1
    t0=$(now)
    "$bin" run "$2" --steps "$3" --out "$out/$1" >"$out/$1.log" 2>&1 || {
        echo "phasefluid $1 failed, see $out/$1.log" >&2
        tail -n 20 "$out/$1.log" >&2
        exit 1
    }
    t1=$(now)
    python3 -c "import sys; print(float(sys.argv[2])-float(sys.argv[1]))" "$t0" "$t1" >"$out/$1.wall"
}

echo "== salva3d DFSPH, ${seconds} s simulated"
t0=$(now)
"$peer" --seconds "$seconds" --every "$every" >"$out/salva.csv" 2>"$out/salva.log"
t1=$(now)
python3 -c "import sys; print(float(sys.argv[2])-float(sys.argv[1]))" "$t0" "$t1" >"$out/salva.wall"
echo "== phasefluid: a 1-step run (startup, adapter, shader compilation, one frame)"
pf_run pf_startup "$scene" 1
echo "== phasefluid, frame_dt 1/60 s: $n60 steps"
pf_run pf_60 "$scene" "$n60"
echo "== phasefluid, frame_dt 1/240 s: $n240 steps"
pf_run pf_240 "$scene240" "$n240"
echo "== phasefluid, frame_dt 1/60 s at CFL 2: $n60 steps"
pf_run pf_60_cfl2 "$scene60c2" "$n60"
echo "== phasefluid, frame_dt 1/60 s, the former once-a-frame correction: $n60 steps"
pf_run pf_60_frame "$scene60s" "$n60"
echo "== phasefluid, frame_dt 1/60 s at CFL 2, the former once-a-frame correction: $n60 steps"
pf_run pf_60_frame_cfl2 "$scene60sc2" "$n60"

python3 - "$out" "$seconds" "$every" "$(nproc)" <<'EOF'
import csv, math, re, sys
out, seconds, every, nproc = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
A, G = 0.146, 9.81

def wall(name):
    return float(open(f"{out}/{name}.wall").read())

# salva: its CSV, and its own wall time per simulated second (setup excluded)
salva_rows, salva_wps = [], None
for line in open(f"{out}/salva.csv"):
    line = line.strip()
    if line.startswith("wall_per_sim_s="):
        salva_wps = float(line.split("=")[1])
    elif line and not line.startswith("time_s"):
        t, x, v, w = map(float, line.split(","))
        salva_rows.append((t, x, v, w))
salva_check = open(f"{out}/salva.log").read().strip().splitlines()

def pf(name):
    rows = list(csv.DictReader(open(f"{out}/{name}/stats.csv")))
    log = open(f"{out}/{name}.log").read()
    m = re.search(r"(\d+) steps on (.*?): (\d+) particles", log)
    ms_cols = [c for c in rows[0] if c.startswith("ms_")]
    gpu_ms = 0.0
    for r in rows:
        gpu_ms += sum(float(r[c]) for c in ms_cols if r[c] not in ("", None))
    return {
        "t": [float(r["time"]) for r in rows],
        "x": [float(r["front_x"]) for r in rows],
        "vol": [float(r["volume_m3"]) for r in rows],
        "vol3": [float(r["volume_3h_m3"]) / (float(r["liquid_kg"]) / 1000.0) - 1.0 for r in rows],
        "liquid": int(rows[-1]["liquid"]),
        "clamped": sum(int(r["cfl_clamped"]) for r in rows),
        "adapter": m.group(2) if m else "?",
        "particles": int(m.group(3)) if m else None,
        "gpu_ms": gpu_ms,
        "wall": wall(name),
    }

EPS = 1e-5  # s: the stats' times are f32 sums of frame_dt

def at(t, ts_, xs):
    if not ts_ or t < ts_[0] - EPS or t > ts_[-1] + EPS:
        return None
    if len(ts_) == 1 or t <= ts_[0]:
        return xs[0]
    for i in range(1, len(ts_)):
        if ts_[i] >= t - EPS or i == len(ts_) - 1:
            t0, t1 = ts_[i - 1], ts_[i]
            f = 0.0 if t1 == t0 else min(max((t - t0) / (t1 - t0), 0.0), 1.0)
            return xs[i - 1] + f * (xs[i] - xs[i - 1])

start = pf("pf_startup")
runs = {"1/60": pf("pf_60"), "1/240": pf("pf_240"), "1/60 CFL 2": pf("pf_60_cfl2"),
        "1/60 frame": pf("pf_60_frame"), "1/60 CFL 2 frame": pf("pf_60_frame_cfl2")}

print(f"\nnproc: {nproc}   phasefluid adapter: {runs['1/60']['adapter']}")
print(f"salva: {salva_check[0] if salva_check else '?'}")
print()
print("wall seconds per simulated second")
print(f"{'run':34} {'particles':>9} {'sim s':>7} {'wall s':>8} {'wall/sim':>9} {'salva/this':>10}")
ts = salva_rows[-1][0]
print(f"{'salva DFSPH dt 0.5 ms (no setup)':34} {27648:>9} {ts:7.3f} {salva_rows[-1][3]:8.2f} {salva_wps:9.2f} {1.0:10.2f}")
sw = wall("salva")
print(f"{'salva DFSPH, whole process':34} {27648:>9} {ts:7.3f} {sw:8.2f} {sw/ts:9.2f} {'':>10}")
st = start["wall"]
for k, r in runs.items():
    sim = r["t"][-1]
    wps = r["wall"] / sim
    print(f"{'phasefluid ' + k + ', whole run':34} {r['particles']:>9} {sim:7.3f} {r['wall']:8.2f} {wps:9.2f} {salva_wps / wps:10.2f}")
    # less the 1-step run: startup, adapter creation, shader compilation and one frame
    net_t = sim - r["t"][0]
    net = (r["wall"] - st) / net_t if net_t > 0 else float("nan")
    print(f"{'  less a 1-step run (' + format(st, '.1f') + ' s)':34} {'':>9} {net_t:7.3f} {r['wall'] - st:8.2f} {net:9.2f} {salva_wps / net:10.2f}")
    if r["gpu_ms"] > 0:
        g = r["gpu_ms"] / 1000 / sim
        print(f"{'  GPU stage time (timestamps)':34} {'':>9} {sim:7.3f} {r['gpu_ms']/1000:8.2f} {g:9.2f} {salva_wps / g:10.2f}")
    if r["clamped"]:
        print(f"  (phasefluid {k}: {r['clamped']} of {len(r['t'])} frames ran out of substeps and advanced less than frame_dt)")
    if sim < seconds - EPS:
        print(f"  (phasefluid {k} reached only {sim:.4f} s of {seconds} s)")
print("  phasefluid's whole-run wall time includes its startup, adapter creation and shader compilation;")
print("  the 'less a 1-step run' line subtracts a run of one frame (which also holds that frame's work).")


fmt = lambda v: f"{v:17.3f}" if v is not None else f"{'-':>17}"
print()
print("front x/a (a = 0.146 m) at T = t sqrt(g/a); phasefluid linear between its frames")
print(f"{'t s':>7} {'T':>6} {'salva':>17} " + " ".join(f"{'pf ' + k:>17}" for k in runs))
for t, x, _, _ in salva_rows:
    vals = [x / A] + [(lambda v: v / A if v is not None else None)(at(t, r["t"], r["x"])) for r in runs.values()]
    print(f"{t:7.3f} {t*math.sqrt(G/A):6.2f} " + " ".join(fmt(v) for v in vals))

print()
print("volume drift at the end")
print(f"  salva DFSPH: {salva_rows[-1][2]:+.4e}  (Σ m/max(ρ,ρ0) over particles, ρ salva's, against t = 0)")
m = re.search(r"nominal volume ([-+0-9.e]+) m³.* at the end ([-+0-9.e]+) m³", " ".join(salva_check))
if m:
    print(f"               {float(m.group(2)) / float(m.group(1)) - 1:+.4e}  (the same against the nominal volume N s³ = a × 2a × a: at t = 0 the fluid next to the walls is over-dense)")
for k, r in runs.items():
    tend = min(seconds, r["t"][-1])
    v = at(tend, r["t"], r["vol"])
    print(f"  phasefluid {k}: {v / r['vol'][0] - 1:+.4e}  (volume_m3 at t = {tend:.3f} s over the first frame's - 1; {r['liquid']} liquid particles at the end)")
    print(f"  {'':>{len('phasefluid ' + k)}}  {min(r['vol3']):+.4e}  (the worst of volume_3h_m3 over M/rho0 - 1, through the run: issue #15's measure)")
for line in salva_check[1:]:
    print(f"salva {line}")
EOF
