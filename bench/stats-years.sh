#!/usr/bin/env bash
# bdisp stats end to end on a catalog of YEARS years made from a catalog of one (docs/benchmarks.md,
# "Stats at 10 years"), against a baseline binary in the same rounds, with the load (uptime).
#   bench/stats-years.sh BDISP BASELINE_BDISP CATALOG [YEARS] [THREADS] [ROUNDS]
# CATALOG: a catalog whose profiles span less than 365 days (e.g. `bdisp synth --days 365` ingested).
# Its profiles are copied YEARS - 1 times with base and valid times moved by k x 365 days (the values
# repeat, so the statistics are those of one year; the work per pair is that of distinct data).
# The site's values (not read by stats) are left out. Each round runs both binaries on fresh copies;
# prints one line per run (round, binary, wall s, user+sys s, peak RSS MiB) and whether the stored
# models, curves and temporal models of the two are the same bytes (sqlite3 .dump).
set -euo pipefail
bdisp=$(realpath "${1:?usage: bench/stats-years.sh BDISP BASELINE_BDISP CATALOG [YEARS] [THREADS] [ROUNDS]}")
base=$(realpath "$2")
catalog=$(realpath "$3")
years=${4:-10}
threads=${5:-2}
rounds=${6:-1}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
sqlite3 "$catalog" ".backup y.sqlite"
site=$(sqlite3 y.sqlite "SELECT name FROM sites ORDER BY site_id LIMIT 1")
# The site's values (not read by stats): site_values before schema v6, site_value_sets from it on.
values=$(sqlite3 y.sqlite "SELECT name FROM sqlite_master WHERE type = 'table' AND name IN ('site_value_sets', 'site_values')")
sqlite3 y.sqlite "
DELETE FROM $values WHERE 1;
WITH RECURSIVE k(n) AS (SELECT 1 UNION ALL SELECT n + 1 FROM k WHERE n < $years - 1)
INSERT INTO profiles (site_id, kind, base_time, step_h, ensemble_number, valid_time, level_type, n_levels, levels)
SELECT site_id, kind, base_time + n * 365 * 86400, step_h, ensemble_number, valid_time + n * 365 * 86400,
       level_type, n_levels, levels
FROM profiles, k WHERE profile_id <= (SELECT max(profile_id) FROM profiles);
VACUUM;"
echo "catalog: $(sqlite3 y.sqlite 'SELECT count(*) FROM profiles') profiles, $years years, site $site; threads $threads"
echo "round binary wall_s cpu_s peak_rss_mib load_before"
run() {  # run ROUND NAME BINARY
    rm -f c.sqlite*
    cp y.sqlite c.sqlite
    local load
    load=$(uptime | sed 's/.*load average: //')
    /usr/bin/time -f "%e %U %S %M" -o t.txt "$3" stats --db c.sqlite --site "$site" --threads "$threads" \
        >"$2.out" 2>/dev/null || true
    read -r e u s m < <(tail -n 1 t.txt)
    echo "$1 $2 $e $(awk -v u="$u" -v s="$s" 'BEGIN {print u + s}') $(awk -v m="$m" 'BEGIN {printf "%.0f", m / 1024}') $load"
    for t in error_models acf error_summaries error_profiles temporal_models temporal_acf; do
        sqlite3 c.sqlite ".dump $t" | grep '^INSERT'
    done >"$2.dump"
}
for r in $(seq "$rounds"); do
    run "$r" baseline "$base"
    run "$r" bdisp "$bdisp"
done
echo "load after: $(uptime | sed 's/.*load average: //')"
if cmp -s baseline.out bdisp.out && cmp -s baseline.dump bdisp.dump; then
    echo "stdout and the stored models, curves, summaries and temporal models: the same bytes"
else
    echo "stdout or the stored rows DIFFER"
fi
