#!/usr/bin/env bash
# The whole-process timings of benches/README.md ("Engines and speed"): each row is one
# `repertoire classify` of CMU 86_01 (or the bundled sample), timed by /usr/bin/time, with the
# split the binary's own `--timings` prints. Run it on an idle machine: the figures are wall times.
#
#   benches/speed.sh            # every row
#   benches/speed.sh quick      # leave out the two reference-engine rows (about a minute each)
set -euo pipefail
cd "$(dirname "$0")/.."
data=${REPERTOIRE_DATA:-tests/data}
cargo build --release --locked --quiet
bin=$(mktemp -d)/repertoire
cp target/release/repertoire "$bin"
capture="$data/cmu86/86_01.bvh"

# One row: a label, the capture, then the options.
row() {
    local label=$1 file=$2
    shift 2
    local out
    out=$( { /usr/bin/time -f "wall %e %M" "$bin" classify "$file" "$@" --timings -q; } 2>&1)
    local wall mem table search
    wall=$(awk '/^wall/ { print $2 }' <<<"$out")
    mem=$(awk '/^wall/ { printf "%d", $3 / 1024 }' <<<"$out")
    table=$(awk '/distance table:/ { print $4 }' <<<"$out")
    search=$(awk '/search:/ { print $3 }' <<<"$out")
    printf '| %s | %s s (tables %s, GA %s) | %s MiB |\n' "$label" "$wall" "$table" "$search" "$mem"
}

echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "| command | wall time | peak memory |"
echo "|---|---|---|"
row '`--k 8` (default mode), 120 fps' "$capture" --analysis-fps 120 --k 8
row 'sweep 2..20 (default mode), 120 fps' "$capture" --analysis-fps 120
row '`--faithful --k 8`, 120 fps' "$capture" --analysis-fps 120 --faithful --k 8
row 'sweep 5..20 `--faithful`, 120 fps' "$capture" --analysis-fps 120 --faithful
row 'sweep 2..20 (default mode), 30 fps' "$capture"
row '`--k 8 --generations 100 --patience 0`, 30 fps' "$capture" --k 8 --generations 100 --patience 0
row 'sweep 2..20 (default mode), the bundled sample' assets/sample.bvh
if [[ ${1:-} != quick ]]; then
    row '`--faithful --k 8 --engine reference`, 120 fps' "$capture" --analysis-fps 120 --faithful --k 8 --engine reference
    row '`--k 8 --generations 100 --patience 0 --engine reference`, 30 fps' "$capture" --k 8 --generations 100 --patience 0 --engine reference
fi
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
rm -rf "$(dirname "$bin")"
