#!/usr/bin/env bash
# Repeats a run that opens the GPU adapter and counts the runs that did not exit 0 (issue 25 item 8:
# a crash at exit after every file was written). Run from the project root with a release build:
#   scripts/gpu_exit_repeat.sh [RUNS=200] [BACKEND=gpu] [SPACE=tests/data/spaces/small.space.toml]
# FREEPITCH=path overrides the binary; WGPU_BACKEND=gl takes the GL route. A failing run's stderr
# (and core file, where `ulimit -c` allows one) is kept under the printed folder.
set -u
runs=${1:-200}
backend=${2:-gpu}
space=$(realpath "${3:-tests/data/spaces/small.space.toml}")
bin=$(realpath "${FREEPITCH:-target/release/freepitch}")
work=$(mktemp -d "${TMPDIR:-/tmp}/gpu-exit-XXXXXX")
failed=0
for i in $(seq 1 "$runs"); do
    dir="$work/run-$i"
    mkdir -p "$dir"
    (cd "$dir" && "$bin" sweep "$space" --backend "$backend" --quiet --out out 2>stderr >/dev/null)
    rc=$?
    if [ "$rc" -ne 0 ]; then
        failed=$((failed + 1))
        echo "run $i: exit $rc: $(tail -n 1 "$dir/stderr")"
    else
        rm -rf "$dir"
    fi
done
echo "$failed of $runs runs exited non-zero ($bin sweep $space --backend $backend${WGPU_BACKEND:+, WGPU_BACKEND=$WGPU_BACKEND})"
[ "$failed" -eq 0 ] && rm -rf "$work" || echo "kept: $work"
[ "$failed" -eq 0 ]
