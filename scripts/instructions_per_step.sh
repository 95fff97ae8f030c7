#!/usr/bin/env bash
# Instructions per step of a selm binary (callgrind: deterministic, unlike wall time), as
# docs/performance.md compares builds: the difference of two runs of the default case that
# differ only in their step count, one thread, thermo and trajectory off, at 36^3 with 100
# particles (20 and 120 steps) and 72^3 with 800 (4 and 14 steps).
# Usage: scripts/instructions_per_step.sh [path/to/selm]   (needs valgrind)
set -euo pipefail
bin="${1:-target/release/selm}"
run() { # cells dimers steps -> instructions
    local out
    out=$(mktemp -d)
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$bin" run --threads 1 --out "$out" \
        --set "mesh.cells=[$1,$1,$1]" --set "particles[0].count=$2" --set "integrator.steps=$3" \
        --set output.thermo_every=0 --set output.trajectory_every=0 2>&1 \
        | grep -o "Collected : [0-9]*" | grep -o "[0-9]*"
    rm -rf "$out"
}
a=$(run 36 50 20); b=$(run 36 50 120)
echo "36^3/100: $(( (b - a) / 100 )) instructions/step"
a=$(run 72 400 4); b=$(run 72 400 14)
echo "72^3/800: $(( (b - a) / 10 )) instructions/step"
