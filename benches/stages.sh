#!/usr/bin/env bash
# Where the time of a long capture goes: the scale benchmark's captures (CMU 86_01 repeated end to
# end, benches/make_long.sh), each run three ways with the default settings: the one-process
# `classify`, then its two stages apart, `classify --chunks-only --out DIR` and `merge DIR/*.json`.
# Prints a markdown table of wall and CPU (user + system) seconds of each, per chunk, and each
# one-process wall time over the previous row's.
#
# Usage: benches/stages.sh BINARY
#   SCALE_MINUTES     the lengths, in minutes (default "10 20 30"); each is rounded to a whole
#                     number of repeats of 86_01 (38.2 s)
#   REPERTOIRE_DATA   the data folder (default tests/data)
# Needs /usr/bin/time (GNU time). The captures and chunk files go to a temporary folder, removed
# at the end. Run it on an idle machine: the figures are times.
set -euo pipefail
if (($# != 1)); then
    echo "usage: $0 BINARY" >&2
    exit 2
fi
bin_given=$1
[[ -x $bin_given && -f $bin_given ]] || { echo "$0: $bin_given: not an executable file" >&2; exit 2; }
cd "$(dirname "$0")/.."
src=${REPERTOIRE_DATA:-tests/data}/cmu86/86_01.bvh
[[ -f $src ]] || { echo "$0: $src: no such file" >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "$0: needs /usr/bin/time (GNU time)" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf -- "$tmp"' EXIT
cp -- "$bin_given" "$tmp/repertoire"
bin=$tmp/repertoire
src_secs=$(awk '/^[ \t]*Frames:/ { f = $2 } /^[ \t]*Frame Time:/ { printf "%.6f", f * $3; exit }' \
    "$src" | tr -d '\r')

# timed NAME COMMAND...: runs COMMAND quietly under GNU time; sets NAME_wall and NAME_cpu.
timed() {
    local name=$1
    shift
    /usr/bin/time -f '%e %U %S' -o "$tmp/time.txt" "$@" >/dev/null 2>"$tmp/stderr.txt" || {
        echo "$0: failed: $*" >&2
        tail -n 3 "$tmp/stderr.txt" >&2
        exit 1
    }
    read -r wall user sys <"$tmp/time.txt"
    printf -v "${name}_wall" '%s' "$wall"
    printf -v "${name}_cpu" '%.2f' "$(awk -v u="$user" -v s="$sys" 'BEGIN { print u + s }')"
}
per() { awk -v a="$1" -v n="$2" 'BEGIN { printf "%.2f", a / n }'; }

echo "binary: $bin_given; $(nproc) cores; $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo '| minutes | repeats | chunks | one process wall s | its CPU s | time / previous | --chunks-only wall s | its CPU s | wall s per chunk | merge wall s | its CPU s | merge wall s per chunk | same JSON |'
echo '|---|---|---|---|---|---|---|---|---|---|---|---|---|'
prev=""
for minutes in ${SCALE_MINUTES:-10 20 30}; do
    repeats=$(awk -v m="$minutes" -v s="$src_secs" 'BEGIN { r = int(m * 60 / s + 0.5); print (r < 1 ? 1 : r) }')
    long=$tmp/long.bvh
    bash benches/make_long.sh "$src" "$repeats" "$long"
    timed one "$bin" classify "$long" --json "$tmp/one.json" -q
    rm -rf -- "$tmp/chunks"
    timed chunks "$bin" classify "$long" --chunks-only --out "$tmp/chunks" -q
    files=("$tmp"/chunks/*.json)
    n=${#files[@]}
    timed merge "$bin" merge "${files[@]}" --json "$tmp/merged.json" -q
    same=no
    cmp -s -- "$tmp/one.json" "$tmp/merged.json" && same=yes
    ratio=$(awk -v a="$prev" -v b="$one_wall" 'BEGIN { if (a + 0 > 0) printf "%.2f", b / a; else printf "-" }')
    prev=$one_wall
    shown=$(awk -v r="$repeats" -v s="$src_secs" 'BEGIN { printf "%.1f", r * s / 60 }')
    echo "| $shown | $repeats | $n | $one_wall | $one_cpu | $ratio | $chunks_wall | $chunks_cpu | $(per "$chunks_wall" "$n") | $merge_wall | $merge_cpu | $(per "$merge_wall" "$n") | $same |"
    rm -f -- "$long"
done
echo
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
