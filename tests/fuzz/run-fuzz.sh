#!/usr/bin/env bash
# Runs the libFuzzer targets one after the other for SECONDS each (default 60) from a seed corpus
# made now from `bdisp synth` output and ../shared/realdata (never committed), and fails when one
# finds a crash (libFuzzer seed 1, so a CI run is repeatable up to timing). BDISP_FUZZ_TARGETS
# names the targets to run (default: fuzz_scan fuzz_grib fuzz_inputs). fuzz_grib, which ecCodes
# parses each input of, runs with -max_len=4096 (docs/robustness.md).
# Usage: tests/fuzz/run-fuzz.sh FUZZ_BUILD_DIR BDISP_BINARY [SECONDS]
set -euo pipefail
build=$1; bdisp=$2; seconds=${3:-60}
work=$(mktemp -d "${TMPDIR:-/tmp}/bdisp-fuzz.XXXXXX")
realdata=${BDISP_REALDATA:-$(cd "$(dirname "$0")/../.." && pwd)/../shared/realdata}
mkdir -p "$work/grib" "$work/inputs" "$work/findings"

# GRIB seeds: a small synth archive, and every real file of at most 64 KiB.
"$bdisp" synth --seed 1 --days 1 --out "$work/synth" >/dev/null
find "$work/synth" -type f ! -name '*.json' -size -65k -exec cp {} "$work/grib/" \;
if [ -d "$realdata" ]; then
    find "$realdata" -maxdepth 1 -type f -size -65k \( -name '*.grib*' -o -name '*.grb' \) -exec cp {} "$work/grib/" \;
else
    echo "run-fuzz: $realdata absent: GRIB seeds from synth only" >&2
fi
# Text seeds: the shipped balloon descriptions and a predicted trajectory.
samples=$(cd "$(dirname "$0")/../.." && pwd)/samples
find "$samples" -name '*.json' -exec cp {} "$work/inputs/" \; 2>/dev/null || true
printf 'time_s,altitude_m,lat_deg,lon_deg,v_east_mps,v_north_mps,v_up_mps,t_air_k,p_air_pa\n0,0,40,9.5,1,2,5,288,101325\n10,50,40.0001,9.5001,1,2,5,287.7,100700\n' \
    >"$work/inputs/trajectory.csv"

status=0
for target in ${BDISP_FUZZ_TARGETS:-fuzz_scan fuzz_grib fuzz_inputs}; do
    corpus="$work/grib"; [ "$target" = fuzz_inputs ] && corpus="$work/inputs"
    extra=(); [ "$target" = fuzz_grib ] && extra=(-max_len=4096)
    log="$work/$target.log"
    if ASAN_OPTIONS=detect_leaks=0 "$build/bin/$target" -seed=1 -max_total_time="$seconds" -timeout=30 \
        -rss_limit_mb=4096 "${extra[@]}" -artifact_prefix="$work/findings/$target-" -print_final_stats=1 "$corpus" \
        >"$log" 2>&1; then
        echo "run-fuzz: $target: $(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}') executions in ${seconds} s, 0 crashes"
    else
        echo "run-fuzz: $target FOUND A CRASH; log $log, input in $work/findings" >&2
        tail -40 "$log" >&2
        status=1
    fi
done
[ $status -eq 0 ] && rm -rf "$work"
exit $status
