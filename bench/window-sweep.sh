#!/usr/bin/env bash
# bdisp window: 48 hourly launches from one decode of the demo archive against 48 separate
# `predict` + `disperse` runs of the same launches (each decoding the forecast again), in interleaved
# rounds (docs/benchmarks.md, "Launch window"). The archive, catalog and launches are those of
# `bdisp demo` (its synth, ingest and stats commands), the drop at 25 km.
#   bench/window-sweep.sh BDISP [ROUNDS] [FIRST_LAUNCH] [N_LAUNCHES]
# Prints one line per run (round, case, wall s, user+sys s), then the median wall and CPU of each
# case and the ratio of the separate runs to the sweep. uptime before and after: the machine is shared.
set -euo pipefail
bdisp=$(realpath "${1:?usage: bench/window-sweep.sh BDISP [ROUNDS] [FIRST_LAUNCH] [N_LAUNCHES]}")
rounds=${2:-3}
first=${3:-2007-02-22T00:00Z}
n=${4:-48}
src=$(cd "$(dirname "$0")/.." && pwd)
balloon="$src/samples/balloon-dtft1.json"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
# The demo's archive and catalog (tools/cmd_demo.cpp).
"$bdisp" synth --out archive --start 2007-01-26 --days 60 --steps-h 6,18 --bbox-deg 44/3/36/17 \
    --grid-step-deg 0.5 --seed 2007 >/dev/null 2>&1
"$bdisp" ingest --db catalog.sqlite --site arbatax --lat-deg 39.93 --lon-deg 9.70 --no-progress archive >/dev/null 2>&1
"$bdisp" stats --db catalog.sqlite --site arbatax --leads-h 6,18 >/dev/null 2>&1
first_s=$(date -u -d "${first%Z}" +%s)
last=$(date -u -d "@$((first_s + (n - 1) * 3600))" +%Y-%m-%dT%H:%MZ)
models=(--db catalog.sqlite --site arbatax)
sweep() {
    "$bdisp" window --forecast archive/fc --balloon "$balloon" "${models[@]}" --from "$first" --to "$last" \
        --every 1h --drop-altitude-m 25000 --no-plots --force --out sweep >/dev/null
}
separate() {  # each launch by hand: predict, then disperse on the run the sweep took and its models' lead
    local i=0
    while IFS=, read -r launch base lead; do
        "$bdisp" predict --balloon "$balloon" --forecast archive/fc --base "$base" --launch "$launch" \
            --out "sep/traj-$i.csv" --force >/dev/null 2>&1
        "$bdisp" disperse "${models[@]}" --balloon "$balloon" --forecast archive/fc --base "$base" \
            --launch "$launch" --lead-h "$lead" --altitudes-m 25000 --no-plots --force --out "sep/d-$i" >/dev/null 2>&1
        i=$((i + 1))
    done <launches.csv
}
run() {  # run ROUND CASE FUNCTION
    local r=$1 c=$2
    /usr/bin/time -f "%e %U %S" -o t.txt bash -c "$(declare -f "$3"); $(declare -p bdisp balloon models first last); $3"
    read -r e u s < <(tail -n 1 t.txt)
    echo "$r $c $e $(awk -v u="$u" -v s="$s" 'BEGIN {print u + s}')" | tee -a runs.txt
}
mkdir -p sep
sweep
# launch_utc, base_utc, models_lead_h of each launch, from the sweep's window.csv.
tail -n +2 sweep/window.csv | cut -d, -f1,2,4 >launches.csv
echo "uptime before: $(uptime)"
echo "launches: $n hourly from $first to $last; round case wall_s cpu_s"
for r in $(seq "$rounds"); do
    run "$r" sweep sweep
    run "$r" separate separate
done
echo "uptime after: $(uptime)"
awk '{w[$2] = w[$2] " " $3; c[$2] = c[$2] " " $4}
     function median(list,   a, k, i, j, t) {
         k = split(list, a, " ")
         for (i = 1; i <= k; i++) for (j = i + 1; j <= k; j++) if (a[j] < a[i]) { t = a[i]; a[i] = a[j]; a[j] = t }
         return k % 2 ? a[(k + 1) / 2] : (a[k / 2] + a[k / 2 + 1]) / 2
     }
     END {
         ws = median(w["sweep"]); wp = median(w["separate"]); cs = median(c["sweep"]); cp = median(c["separate"])
         printf "median sweep: wall %.2f s, cpu %.2f s; separate: wall %.2f s, cpu %.2f s; separate/sweep: wall %.1f, cpu %.1f\n", ws, cs, wp, cp, wp / ws, cp / cs
     }' runs.txt
