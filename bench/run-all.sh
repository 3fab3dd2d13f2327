#!/usr/bin/env bash
# Runs every benchmark built in BUILD_DIR/bin (bench_*), passing the remaining arguments to each.
#   bench/run-all.sh build-bench [args...]
set -euo pipefail
dir=${1:?usage: bench/run-all.sh BUILD_DIR [args...]}
shift
status=0
for b in "$dir"/bin/bench_*; do
    [ -x "$b" ] || continue
    echo "== $(basename "$b")" >&2
    "$b" "$@" || status=1
done
# The global-field table of docs/ingest.md and the end-to-end comparison with grib_get and cdo
# (bench_ingest's second mode; its first ran above).
if [ -x "$dir/bin/bench_ingest" ]; then
    echo "== bench_ingest --packings" >&2
    "$dir/bin/bench_ingest" --packings || status=1
fi
exit $status
