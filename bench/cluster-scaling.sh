#!/usr/bin/env bash
# bdisp ingest on 1 and 2 MPI ranks against the serial run, --sites against separate runs of each
# site, and bdisp stats on 1 and 2 ranks against the serial run, in interleaved rounds on one
# archive (docs/benchmarks.md, "Ingest and stats on MPI ranks").
#   bench/cluster-scaling.sh BDISP [DAYS] [ROUNDS] [all|ingest|stats]
# Prints one line per run (round, case, wall s, user+sys s of the command and its children), then
# the median wall time of each case and its ratio to the serial run.
set -euo pipefail
bdisp=$(realpath "${1:?usage: bench/cluster-scaling.sh BDISP [DAYS] [ROUNDS]}")
days=${2:-9}
rounds=${3:-3}
what=${4:-all}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$bdisp" synth --seed 1 --days "$days" --out arch >/dev/null 2>&1
n_files=$(find arch -name '*.grib*' -o -name '*.grb' | wc -l)
printf 'name,lat_deg,lon_deg\narbatax,39.93,9.70\nnorth,41.0,10.5\nwest,39.0,8.5\nsouth,38.5,9.9\n' >sites.csv
export OMPI_MCA_btl_vader_single_copy_mechanism=none
mpirun=(mpirun -q --allow-run-as-root --oversubscribe)
site=(--site arbatax --lat-deg 39.93 --lon-deg 9.70)
run() {  # run ROUND CASE COMMAND...
    local r=$1 c=$2; shift 2
    rm -f cat.sqlite*
    case $c in stats*) cp stats-base.sqlite cat.sqlite ;; esac
    /usr/bin/time -f "%e %U %S" -o t.txt "$@" >/dev/null 2>err.txt || { cat err.txt >&2; true; }
    read -r e u s < <(tail -n 1 t.txt)  # GNU time says "Command exited with non-zero status" first
    echo "$r $c $e $(awk -v u="$u" -v s="$s" 'BEGIN {print u + s}')" | tee -a runs.txt
}
separate() {  # the four sites of sites.csv, one run each, into one catalog
    tail -n +2 sites.csv | while IFS=, read -r name lat lon; do
        "$bdisp" ingest --db cat.sqlite --site "$name" --lat-deg "$lat" --lon-deg "$lon" --threads 1 --no-progress arch
    done
}
export -f separate
export bdisp
"$bdisp" ingest --db stats-base.sqlite "${site[@]}" --no-progress arch 2>/dev/null
stats=(stats --db cat.sqlite --site arbatax --leads-h 6,18,30,42,54,66 --bootstrap 200 --min-pairs 5)
echo "archive: $n_files files, $days days (bdisp synth --seed 1 --days $days); round case wall_s cpu_s"
for r in $(seq "$rounds"); do
  if [ "$what" != stats ]; then
    run "$r" serial-t1 "$bdisp" ingest --db cat.sqlite "${site[@]}" --threads 1 --no-progress arch
    run "$r" np1-t1 "${mpirun[@]}" -np 1 "$bdisp" ingest --db cat.sqlite "${site[@]}" --threads 1 --no-progress arch
    run "$r" np2-t1 "${mpirun[@]}" -np 2 "$bdisp" ingest --db cat.sqlite "${site[@]}" --threads 1 --no-progress arch
    run "$r" sites4-t1 "$bdisp" ingest --db cat.sqlite --sites sites.csv --threads 1 --no-progress arch
    run "$r" separate4-t1 bash -c separate
  fi
  if [ "$what" != ingest ]; then
    run "$r" stats-serial "$bdisp" "${stats[@]}"
    run "$r" stats-np2 "${mpirun[@]}" -np 2 "$bdisp" "${stats[@]}"
  fi
done
median() { sort -n | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2] + a[NR/2+1]) / 2}'; }
for c in serial-t1 np1-t1 np2-t1 sites4-t1 separate4-t1 stats-serial stats-np2; do
    grep -q " $c " runs.txt || continue
    case $c in serial-t1 | stats-serial) base=$(awk -v c=$c '$2 == c {print $3}' runs.txt | median) ;; esac
    m=$(awk -v c=$c '$2 == c {print $3}' runs.txt | median)
    awk -v c="$c" -v m="$m" -v b="$base" 'BEGIN {printf "%s median wall %s s, serial/this %.2f\n", c, m, b / m}'
done
