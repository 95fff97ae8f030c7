#!/usr/bin/env bash
# Writes the golden outputs of runs.txt with the selm binary $SELM (default: the release
# build). Run it only to make new golden files on purpose: they pin the numbers of
# version-1 cases, so a change here is a change of meaning.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$here/../../../.."
selm="${SELM:-$repo/target/release/selm}"
grep -v '^#' "$here/runs.txt" | while read -r name case sets; do
    [ -z "$name" ] && continue
    args=()
    [ "$case" != "-" ] && args+=("$repo/$case")
    for s in $sets; do args+=(--set "$s"); done
    tmp="$(mktemp -d)"
    "$selm" run "${args[@]}" --out "$tmp" --threads 1 >/dev/null 2>&1
    mkdir -p "$here/$name"
    for f in thermo.csv trajectory.xyz stress.csv events.csv spectrum.csv; do
        rm -f "$here/$name/$f"
        [ -f "$tmp/$f" ] && cp "$tmp/$f" "$here/$name/$f"
    done
    rm -rf "$tmp"
    echo "$name: $(ls "$here/$name" | tr '\n' ' ')"
done
