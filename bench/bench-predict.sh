#!/usr/bin/env bash
# bdisp predict from the real IFS model-level file (550 messages, 13 x 13 lattice), and a launch-window
# sweep that reuses one decode, against ecCodes' grib_ls over the same file in the same rounds.
#   bench/bench-predict.sh BDISP [ROUNDS] [GRIB]
# Each round runs, one after the other: grib_ls FILE (the baseline: ecCodes reads every message's
# header keys), bdisp predict (worker process, the default), bdisp predict --no-isolation, and bdisp
# window over 1 and over 25 launches (every 15 min, 09-15 UTC) --no-isolation. Prints the median
# wall and CPU (user + sys of the process and its children, GNU time) of each case over the rounds,
# the ratio of each to grib_ls, the peak RSS, and the sweep's cost per launch:
# (window of 25 - window of 1) / 24.
set -euo pipefail
bdisp=${1:?usage: bench/bench-predict.sh BDISP [ROUNDS] [GRIB]}
rounds=${2:-5}
here=$(cd "$(dirname "$0")/.." && pwd)
grib=${3:-${BDISP_REALDATA:-$here/../shared/realdata}/ecmwf__metview-python__forecast_ml.grib}
[ -f "$grib" ] || { echo "bench-predict: the real GRIB file $grib is absent (give it as GRIB)" >&2; exit 1; }
command -v grib_ls >/dev/null || { echo "bench-predict: grib_ls (libeccodes-tools) is not installed" >&2; exit 1; }
balloon=$here/samples/balloon-dtft1.json
models=$here/samples/truth-example.json
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
times=$work/times.txt

run() {  # case command...
    local name=$1
    shift
    /usr/bin/time -f "$name %e %U %S %M" -a -o "$times" "$@" >/dev/null 2>"$work/err" ||
        { echo "bench-predict: $name failed:" >&2; cat "$work/err" >&2; exit 1; }
}

predict=(predict --balloon "$balloon" --launch 2018-11-15T12:00Z --forecast "$grib" --force)
window=(window --forecast "$grib" --balloon "$balloon" --models "$models" --from 2018-11-15T09:00Z --every 15min
    --drop-altitude-m 25000 --no-plots --force --no-isolation)
echo "load before: $(uptime)"
for r in $(seq "$rounds"); do
    run grib_ls grib_ls "$grib"
    run predict "$bdisp" "${predict[@]}" --out "$work/p.csv"
    run predict_no_isolation "$bdisp" "${predict[@]}" --no-isolation --out "$work/q.csv"
    run window_1 "$bdisp" "${window[@]}" --to 2018-11-15T09:00Z --out "$work/w1"
    run window_25 "$bdisp" "${window[@]}" --to 2018-11-15T15:00Z --out "$work/w25"
done
echo "load after:  $(uptime)"
python3 - "$times" <<'EOF'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    f = line.split()
    if len(f) != 5 or f[0].startswith("Command"):
        continue
    rows.setdefault(f[0], []).append((float(f[1]), float(f[2]) + float(f[3]), int(f[4])))
med = {k: (statistics.median(r[0] for r in v), statistics.median(r[1] for r in v), max(r[2] for r in v))
       for k, v in rows.items()}
base_wall, base_cpu, _ = med["grib_ls"]
n = len(rows["grib_ls"])
print(f"{n} rounds; median of each case; ratio = case / grib_ls of the same rounds")
print(f"{'case':24} {'wall s':>8} {'CPU s':>8} {'wall ratio':>10} {'CPU ratio':>10} {'peak RSS MiB':>13}")
for k in ["grib_ls", "predict", "predict_no_isolation", "window_1", "window_25"]:
    w, c, m = med[k]
    print(f"{k:24} {w:8.3f} {c:8.3f} {w / base_wall:10.3f} {c / base_cpu:10.3f} {m / 1024:13.1f}")
per_wall = (med["window_25"][0] - med["window_1"][0]) / 24
per_cpu = (med["window_25"][1] - med["window_1"][1]) / 24
print(f"sweep, per launch (window 25 - window 1) / 24: wall {per_wall * 1000:.1f} ms, CPU {per_cpu * 1000:.1f} ms")
EOF
