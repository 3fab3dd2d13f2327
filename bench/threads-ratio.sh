#!/usr/bin/env bash
# bdisp ingest and bdisp stats on 1 and 2 threads, interleaved in rounds on one archive, with the
# load (uptime) before and after (docs/benchmarks.md, "Threads").
#   bench/threads-ratio.sh BDISP [DAYS] [ROUNDS]
# Writes `bdisp synth --seed 1 --days DAYS` (0.25° small area, 37 levels, 6 files a day), then in
# each round: ingest --threads 1, ingest --threads 2 (fresh catalog each), stats --threads 1 and
# --threads 2 (on a copy of one ingested catalog). Prints one line per run (round, case, wall s,
# user+sys s of the process and its children, peak RSS MiB of the largest process), then per case
# the median wall and CPU time and the ratio of the 1-thread median wall to the 2-thread one.
set -euo pipefail
bdisp=$(realpath "${1:?usage: bench/threads-ratio.sh BDISP [DAYS] [ROUNDS]}")
days=${2:-36}
rounds=${3:-3}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$bdisp" synth --seed 1 --days "$days" --out arch >/dev/null 2>&1
site=(--site arbatax --lat-deg 39.93 --lon-deg 9.70)
"$bdisp" ingest --db base.sqlite "${site[@]}" --no-progress arch 2>/dev/null
echo "archive: $(find arch -name '*.grib' | wc -l) files, $days days (bdisp synth --seed 1 --days $days)"
echo "load before: $(uptime)"
run() {  # run ROUND CASE COMMAND...
    local r=$1 c=$2; shift 2
    rm -f cat.sqlite*
    case $c in stats*) cp base.sqlite cat.sqlite ;; esac
    /usr/bin/time -f "%e %U %S %M" -o t.txt "$@" >/dev/null 2>err.txt || true
    read -r e u s m < <(tail -n 1 t.txt)
    echo "$r $c $e $(awk -v u="$u" -v s="$s" 'BEGIN {print u + s}') $(awk -v m="$m" 'BEGIN {printf "%.0f", m / 1024}')" |
        tee -a runs.txt
}
echo "round case wall_s cpu_s peak_rss_mib"
for r in $(seq "$rounds"); do
    for t in 1 2; do
        run "$r" "ingest-t$t" "$bdisp" ingest --db cat.sqlite "${site[@]}" --threads "$t" --no-progress arch
    done
    for t in 1 2; do
        run "$r" "stats-t$t" "$bdisp" stats --db cat.sqlite --site arbatax --min-pairs 5 --threads "$t"
    done
done
echo "load after: $(uptime)"
median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
n_messages=$(sqlite3 base.sqlite "SELECT sum(n_messages) FROM sources" 2>/dev/null || echo 0)
for what in ingest stats; do
    w1=$(awk -v c="$what-t1" '$2 == c {print $3}' runs.txt | median)
    w2=$(awk -v c="$what-t2" '$2 == c {print $3}' runs.txt | median)
    c1=$(awk -v c="$what-t1" '$2 == c {print $4}' runs.txt | median)
    c2=$(awk -v c="$what-t2" '$2 == c {print $4}' runs.txt | median)
    awk -v w="$what" -v w1="$w1" -v w2="$w2" -v c1="$c1" -v c2="$c2" -v n="$n_messages" 'BEGIN {
        printf "%s: --threads 1 median wall %.2f s (CPU %.2f s), --threads 2 %.2f s (CPU %.2f s): 2 threads %.2fx",
               w, w1, c1, w2, c2, w1 / w2
        if (w == "ingest" && n > 0) printf "; %.0f and %.0f messages/s", n / w1, n / w2
        printf "\n" }'
done
