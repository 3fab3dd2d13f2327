#!/usr/bin/env bash
# bdisp montecarlo of the demo (1,000 runs at 29.5 km on the 18 h forecast of the demo archive, LinCov
# and the gas-mass mixture included) on 1 and 2 threads, interleaved in rounds, with the load (uptime)
# before and after, and optionally a second binary in the same rounds (docs/benchmarks.md, "Monte Carlo").
# The error models are the archive's truth (--models truth.json, what the demo's stats step estimates)
# rather than the catalog's fits, so that a binary of another catalog schema runs the same case.
#   bench/montecarlo-threads.sh BDISP [ROUNDS] [RUNS] [BASELINE_BDISP]
# Builds the demo's archive and catalog once (`bdisp demo --runs 10`), then in each round runs the
# demo's montecarlo step with --threads 1 and --threads 2 (and the baseline's, when given). Prints one
# line per run (round, case, wall s, user+sys s, peak RSS MiB), then per case the median wall and CPU
# time and the ratio of the 1-thread median wall to the 2-thread one.
set -euo pipefail
bdisp=$(realpath "${1:?usage: bench/montecarlo-threads.sh BDISP [ROUNDS] [RUNS] [BASELINE_BDISP]}")
rounds=${2:-3}
runs=${3:-1000}
baseline=${4:+$(realpath "$4")}
samples=$(cd "$(dirname "$0")/../samples" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$bdisp" demo --runs 10 --samples "$samples" --out demo --no-progress >/dev/null 2>&1
echo "load before: $(uptime)"
args=(montecarlo --models demo/archive/truth.json --lead-h 18 --balloon "$samples/balloon-dtft1.json"
    --launch 2007-02-24T06:00Z --forecast demo/archive/fc --base 2007-02-23T12:00Z --runs "$runs" --seed 1
    --altitudes-m 29500 --no-plots --no-progress --force --out out)
run() {  # run ROUND CASE BDISP THREADS: one line "round case wall_s cpu_s peak_rss_mib" (CPU = user + sys)
    /usr/bin/time -f "%e %U %S %M" -o t.txt "$3" "${args[@]}" --threads "$4" >/dev/null 2>err.txt ||
        { cat err.txt >&2; exit 1; }
    tail -n 1 t.txt | awk -v r="$1" -v c="$2" '{ printf "%s %s %s %.2f %.0f\n", r, c, $1, $2 + $3, $4 / 1024 }' |
        tee -a runs.txt
}
printf 'round case wall_s cpu_s peak_rss_mib\n'
bins=("this:$bdisp")
[ -n "$baseline" ] && bins+=("baseline:$baseline")
for r in $(seq "$rounds"); do
    for t in 1 2; do
        for b in "${bins[@]}"; do run "$r" "${b%%:*}-t$t" "${b#*:}" "$t"; done
    done
done
echo "load after: $(uptime)"
# Per case, the medians of wall and CPU over the rounds, and the 1-thread to 2-thread wall ratio.
sort -k2,2 -k3,3n runs.txt | awk -v n="$runs" '
    { wall[$2] = wall[$2] " " $3; cpu[$2] = cpu[$2] " " $4 }
    function med(list,   v, k, i, j, t) {
        k = split(list, v, " ")
        for (i = 2; i <= k; i++) for (j = i; j > 1 && v[j - 1] + 0 > v[j] + 0; j--) { t = v[j]; v[j] = v[j - 1]; v[j - 1] = t }
        return k % 2 ? v[(k + 1) / 2] : (v[k / 2] + v[k / 2 + 1]) / 2
    }
    END {
        for (c in wall) if (c ~ /-t1$/) {
            b = substr(c, 1, length(c) - 3); c2 = b "-t2"
            printf "%s (%d runs): --threads 1 median wall %.2f s (CPU %.2f s), --threads 2 %.2f s (CPU %.2f s): 2 threads %.2fx\n",
                   b, n, med(wall[c]), med(cpu[c]), med(wall[c2]), med(cpu[c2]), med(wall[c]) / med(wall[c2])
        }
    }'
