#!/usr/bin/env bash
# The default run on CMU 86_01 (load to JSON, default settings) timed for two builds, in turn,
# three times each, by /usr/bin/time: for "no slower than the build before" on one machine.
# Run it on an idle machine: the figures are wall times.
#
# Usage: benches/ab.sh OLD_BINARY NEW_BINARY
#   AB_RUNS           runs of each (default 3)
#   REPERTOIRE_DATA   the data folder (default tests/data)
set -euo pipefail
if (($# != 2)); then
    echo "usage: $0 OLD_BINARY NEW_BINARY" >&2
    exit 2
fi
for b in "$1" "$2"; do
    [[ -x $b && -f $b ]] || { echo "$0: $b: not an executable file" >&2; exit 2; }
done
[[ -x /usr/bin/time ]] || { echo "$0: needs /usr/bin/time (GNU time)" >&2; exit 2; }
cd "$(dirname "$0")/.."
capture=${REPERTOIRE_DATA:-tests/data}/cmu86/86_01.bvh
tmp=$(mktemp -d)
trap 'rm -rf -- "$tmp"' EXIT
cp -- "$1" "$tmp/old"
cp -- "$2" "$tmp/new"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| run | old wall s | old peak MiB | new wall s | new peak MiB |"
echo "|---|---|---|---|---|"
for i in $(seq "${AB_RUNS:-3}"); do
    row="| $i |"
    for b in old new; do
        out=$( { /usr/bin/time -f "%e %M" "$tmp/$b" classify "$capture" -q --json "$tmp/$b.json"; } 2>&1 | tail -1)
        read -r wall kb <<<"$out"
        row="$row $wall | $((kb / 1024)) |"
    done
    echo "$row"
done
