#!/usr/bin/env bash
# Bit-for-bit check of a change that should not change results: runs each shipped scene
# (assets/scenes/*.ron) for STEPS steps (default 20) with the `phasefluid` runner built at
# BASE (a commit, default HEAD) and with the working tree, and compares the particle dumps
# (phase, position, velocity, temperature of every particle, written with Rust's shortest
# round-trip float formatting, so equal text means equal bits).
#
#   scripts/same-state.sh [BASE] [STEPS]
#
# BASE is built from a temporary git worktree into the same target folder (the dependencies
# are shared, only the crate itself is rebuilt; `cargo test --no-run --features viewer`, the
# README's test build, builds the runner with the same dependency features as the tests, so
# nothing else is rebuilt), so the check costs
# two crate builds and 2 x 5 short runs. With BASE_BIN=path, that runner is used as the base
# instead of building one, and NEW_BIN=path likewise for the working tree's (a release build
# of it, say: the GPU work is the same). SCENES="melting freezing" compares only those scenes
# (default: every shipped one). Exit status 0 only when every scene matches.
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:-HEAD}
steps=${2:-20}
top=$PWD
work=target/same-state
export CARGO_TARGET_DIR="$top/target"
mkdir -p "$work"
rm -rf "$work/base" "$work/new"

if [ -n "${BASE_BIN:-}" ]; then
    [ "$BASE_BIN" -ef "$work/phasefluid-base" ] || cp "$BASE_BIN" "$work/phasefluid-base"
else
    echo "== building the runner at $base"
    wt="$top/target/same-state-worktree"
    git worktree remove --force "$wt" >/dev/null 2>&1 || true
    git worktree add --detach "$wt" "$base" >/dev/null
    (cd "$wt" && cargo test --quiet --no-run --features viewer >/dev/null 2>&1 || cargo test --no-run --features viewer)
    cp target/debug/phasefluid "$work/phasefluid-base"
    git worktree remove --force "$wt"
fi

if [ -n "${NEW_BIN:-}" ]; then
    [ "$NEW_BIN" -ef "$work/phasefluid-new" ] || cp "$NEW_BIN" "$work/phasefluid-new"
else
    echo "== building the runner from the working tree"
    cargo test --quiet --no-run --features viewer >/dev/null 2>&1 || cargo test --no-run --features viewer
    cp target/debug/phasefluid "$work/phasefluid-new"
fi

status=0
printf '%-16s %-10s %-66s %s\n' scene particles "sha256 (base)" result
for scene in assets/scenes/*.ron; do
    name=$(basename "$scene" .ron)
    if [ -n "${SCENES:-}" ] && ! [[ " $SCENES " == *" $name "* ]]; then
        continue
    fi
    base_ok=1
    for side in base new; do
        "$work/phasefluid-$side" run "$scene" --steps "$steps" --dump-every "$steps" \
            --out "$work/$side/$name" >"$work/$side-$name.log" 2>&1 || {
            if [ "$side" = base ]; then
                base_ok=0
            else
                echo "$name: the new runner failed, see $work/$side-$name.log"
                status=1
            fi
        }
    done
    if [ "$base_ok" = 0 ]; then
        # a scene the base cannot load (it uses something new): nothing to compare
        printf '%-16s %-10s %-66s %s\n' "$name" - "(the base runner cannot run it)" new
        continue
    fi
    dump=$(printf 'particles_%06d.csv' "$steps")
    a="$work/base/$name/$dump"
    b="$work/new/$name/$dump"
    if [ -f "$a" ] && [ -f "$b" ]; then
        ha=$(sha256sum "$a" | cut -d' ' -f1)
        hb=$(sha256sum "$b" | cut -d' ' -f1)
        n=$(($(wc -l <"$a") - 1))
        if [ "$ha" = "$hb" ]; then r=identical; else r=DIFFERENT; status=1; fi
        printf '%-16s %-10s %-66s %s\n' "$name" "$n" "$ha" "$r"
    else
        echo "$name: no dump at step $steps"
        status=1
    fi
done
exit $status
