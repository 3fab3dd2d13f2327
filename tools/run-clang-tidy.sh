#!/usr/bin/env bash
# clang-tidy (the repository's .clang-tidy) over the project's own sources, from the compile
# database of the normal build, in parallel. Exit 1 when any check reports anything.
#   tools/run-clang-tidy.sh [BUILD_DIR=build]
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
[ -f "$build/compile_commands.json" ] ||
    { echo "run-clang-tidy: $build/compile_commands.json is missing (./run build writes it)" >&2; exit 2; }
command -v run-clang-tidy >/dev/null || { echo "run-clang-tidy: clang-tidy is not installed" >&2; exit 2; }
log=$(mktemp)
trap 'rm -f "$log"' EXIT
run-clang-tidy -p "$build" -j "$(nproc 2>/dev/null || echo 2)" -quiet \
    "$PWD/(core|ingest|forecast|db|pipeline|stats|model|synth|report|tools)/[^/]*\.cpp$" >"$log" 2>&1 || true
n=$(grep -cE '(warning|error): .*\[[a-z]' "$log" || true)
if [ "$n" -gt 0 ]; then
    grep -E '(warning|error): .*\[[a-z]' "$log" | sort -u >&2
    echo "run-clang-tidy: $n findings" >&2
    exit 1
fi
echo "run-clang-tidy: no findings"
