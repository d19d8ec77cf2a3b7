#!/usr/bin/env bash
# How a classification scales with the length of the capture: CMU 86_01 alone, then its motion
# repeated end to end (benches/make_long.sh) to about 2.5, 5, 10, 20 and 30 minutes, each
# classified with the default settings (automatic K, `--hierarchical auto`) under
# `/usr/bin/time -v`. Prints a markdown table: minutes, repeats, frames, wall seconds (and per
# minute of capture), peak RSS, the path the search took and its chunks (`search` in the result),
# the chosen K, and each wall time over the previous row's.
#
# Usage: benches/scale.sh BINARY [k8]
#   k8                also time `--k 8` at every length, in columns of its own
#   SCALE_MINUTES     the lengths, in minutes (default "2.5 5 10 20 30"); each is rounded to a
#                     whole number of repeats of 86_01 (38.2 s)
#   SCALE_RUNS        run every length this many times (default 1), in rounds over all the
#                     lengths, and report the least wall time of each (times on a shared
#                     machine vary by 20 % and more between runs; the least is the one least
#                     slowed by the rest of the machine) and every run's; the peak RSS is the
#                     largest
#   SCALE_TIMEOUT     give up on one run after this many seconds (default: never)
#   REPERTOIRE_DATA   the data folder (default tests/data)
# Reads JSON with python3, or jq when there is no python3. Needs nothing else beyond the binary
# and the repository. The long captures (up to 160 MB each, 0.6 GB in all) are written to a
# temporary folder first and removed at the end. Run it on an idle machine: the figures are wall
# times.
set -euo pipefail
if (($# < 1 || $# > 2)) || { (($# == 2)) && [[ $2 != k8 ]]; }; then
    echo "usage: $0 BINARY [k8]" >&2
    exit 2
fi
bin_given=$1
k8=${2:-}
[[ -x $bin_given && -f $bin_given ]] || { echo "$0: $bin_given: not an executable file" >&2; exit 2; }
cd "$(dirname "$0")/.."
data=${REPERTOIRE_DATA:-tests/data}
src=$data/cmu86/86_01.bvh
minutes_list=${SCALE_MINUTES:-2.5 5 10 20 30}
timeout_secs=${SCALE_TIMEOUT:-}
runs=${SCALE_RUNS:-1}
[[ $runs =~ ^[1-9][0-9]?$ ]] || { echo "$0: SCALE_RUNS must be 1 to 99, not $runs" >&2; exit 2; }
[[ -f $src ]] || { echo "$0: $src: no such file" >&2; exit 2; }
[[ -x /usr/bin/time ]] || { echo "$0: needs /usr/bin/time (GNU time)" >&2; exit 2; }

tmp=$(mktemp -d)
trap 'rm -rf -- "$tmp"' EXIT
# A copy, so that a rebuild while this runs cannot change the binary under it.
cp -- "$bin_given" "$tmp/repertoire"
bin=$tmp/repertoire

if command -v python3 >/dev/null; then
    json_fields() {
        python3 -c '
import json, sys
r = json.load(open(sys.argv[1]))
s = r.get("search") or {}
print(s.get("path", "?"), len(s.get("chunks") or []), r.get("k", "?"))
print(s.get("why", "") or "-")' "$1"
    }
elif command -v jq >/dev/null; then
    json_fields() {
        jq -r '"\(.search.path // "?") \(.search.chunks // [] | length) \(.k // "?")",
            (.search.why // "-" | if . == "" then "-" else . end)' "$1"
    }
else
    echo "$0: needs python3 or jq to read the results" >&2
    exit 2
fi

# The source's frames and seconds per frame, from its header.
read -r src_frames frame_time < <(awk '
    /^[ \t]*Frames:/ { f = $2 }
    /^[ \t]*Frame Time:/ { print f, $3; exit }' "$src" | tr -d '\r')
src_secs=$(awk -v f="$src_frames" -v t="$frame_time" 'BEGIN { printf "%.3f", f * t }')

# run FILE OPTIONS...: one classify under /usr/bin/time -v. Prints one line:
#   wall_secs rss_gib path chunks k status
# and the search's `why` on a second line.
run() {
    local file=$1
    shift
    local out=$tmp/out.json
    rm -f -- "$out"
    local cmd=("$bin" classify "$file" "$@" --json "$out" -q)
    if [[ -n $timeout_secs ]]; then cmd=(timeout "$timeout_secs" "${cmd[@]}"); fi
    local status=0
    /usr/bin/time -v -o "$tmp/time.txt" "${cmd[@]}" >"$tmp/stdout.txt" 2>"$tmp/stderr.txt" || status=$?
    local wall rss
    wall=$(awk -F': ' '/Elapsed \(wall clock\) time/ {
        n = split($2, p, ":"); s = 0; for (i = 1; i <= n; i++) s = s * 60 + p[i]; printf "%.2f", s }' "$tmp/time.txt")
    rss=$(awk -F': ' '/Maximum resident set size/ { printf "%.2f", $2 / 1048576 }' "$tmp/time.txt")
    if ((status == 0)) && [[ -s $out ]]; then
        local fields why
        { read -r fields; read -r why; } < <(json_fields "$out")
        echo "${wall:-?} ${rss:-?} $fields ok"
        echo "$why"
    else
        local reason="failed($status)"
        ((status == 124)) && [[ -n $timeout_secs ]] && reason="timeout(${timeout_secs}s)"
        echo "${wall:-?} ${rss:-?} - - - $reason"
        tail -n 3 "$tmp/stderr.txt" | tr '\n' ' '
        echo
    fi
}

ratio() {
    awk -v a="$1" -v b="$2" 'BEGIN { if (a + 0 > 0 && b + 0 > 0) printf "%.2f", b / a; else printf "-" }'
}

echo "binary: $bin_given; $(nproc) cores; $(date -u '+%Y-%m-%d %H:%M UTC')"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "source: $src, $src_frames frames at $(awk -v t="$frame_time" 'BEGIN { printf "%.0f", 1 / t }') fps ($src_secs s)"
if ((runs > 1)); then
    echo "each length run $runs times, in rounds over every length; wall s is the least of them"
fi
echo
header='| minutes | repeats | frames | wall s | wall s per capture minute | peak RSS GiB | path | chunks | K | time / previous |'
rule='|---|---|---|---|---|---|---|---|---|---|'
if ((runs > 1)); then
    header+=' every run wall s |'
    rule+='---|'
fi
if [[ -n $k8 ]]; then
    # shellcheck disable=SC2016  # the backquotes are markdown
    header+=' `--k 8` wall s | `--k 8` s per minute | `--k 8` peak RSS GiB | `--k 8` path | `--k 8` chunks | `--k 8` time / previous |'
    rule+='---|---|---|---|---|---|'
fi

per_minute() {
    awk -v w="$1" -v m="$2" 'BEGIN { if (w + 0 > 0 && m + 0 > 0) printf "%.1f", w / m; else printf "-" }'
}

# The lengths: 86_01 alone, then each of SCALE_MINUTES as whole repeats, all written first so
# that the rounds can go over them in turn.
labels=("$(awk -v s="$src_secs" 'BEGIN { printf "%.2f", s / 60 }') (86_01 alone)")
counts=(1)
files=("$src")
for minutes in $minutes_list; do
    repeats=$(awk -v m="$minutes" -v s="$src_secs" 'BEGIN { r = int(m * 60 / s + 0.5); print (r < 1 ? 1 : r) }')
    long=$tmp/86_01x$repeats.bvh
    [[ -f $long ]] || benches/make_long.sh "$src" "$repeats" "$long"
    labels+=("$(awk -v r="$repeats" -v s="$src_secs" 'BEGIN { printf "%.1f", r * s / 60 }')")
    counts+=("$repeats")
    files+=("$long")
done
n=${#files[@]}

# result[i] is "wall rss path chunks k status" of length i's best run so far (least wall time);
# walls[i] every run's wall time; why[i] the search's reason; the same for `--k 8`.
declare -a result walls why result8 why8
# better OLD NEW: NEW if it succeeded with a smaller wall time than OLD (or OLD failed), else OLD.
better() {
    local old=$1 new=$2
    # shellcheck disable=SC2086
    set -- $old
    local old_wall=${1:-} old_status=${6:-}
    # shellcheck disable=SC2086
    set -- $new
    if [[ -z $old ]] || { [[ ${6:-} == ok ]] && { [[ $old_status != ok ]] ||
        awk -v a="$1" -v b="$old_wall" 'BEGIN { exit !(a + 0 < b + 0) }'; }; }; then
        echo "$new"
    else
        echo "$old"
    fi
}
peak() {
    awk -v a="$1" -v b="$2" 'BEGIN { if (a == "" || b + 0 > a + 0) print b; else print a }'
}
declare -a rss rss8
for ((r = 1; r <= runs; r++)); do
    for ((i = 0; i < n; i++)); do
        { read -r a; read -r w; } < <(run "${files[i]}")
        result[i]=$(better "${result[i]:-}" "$a")
        walls[i]="${walls[i]:+${walls[i]} / }${a%% *}"
        rss[i]=$(peak "${rss[i]:-}" "$(cut -d' ' -f2 <<<"$a")")
        why[i]=$w
        if [[ -n $k8 ]]; then
            { read -r a; read -r w; } < <(run "${files[i]}" --k 8)
            result8[i]=$(better "${result8[i]:-}" "$a")
            rss8[i]=$(peak "${rss8[i]:-}" "$(cut -d' ' -f2 <<<"$a")")
            why8[i]=$w
        fi
    done
done

echo "$header"
echo "$rule"
notes=()
prev=""
prev8=""
for ((i = 0; i < n; i++)); do
    frames=$((counts[i] * src_frames))
    mins=$(awk -v f="$frames" -v t="$frame_time" 'BEGIN { printf "%.4f", f * t / 60 }')
    # shellcheck disable=SC2086
    set -- ${result[i]}
    line="| ${labels[i]} | ${counts[i]} | $frames | $1 | $(per_minute "$1" "$mins") | ${rss[i]} | $3 | $4 | $5 | $(ratio "$prev" "$1") |"
    [[ $6 == ok ]] && prev=$1 || prev=""
    ((runs > 1)) && line+=" ${walls[i]} |"
    notes+=("${labels[i]} min: $6; why: ${why[i]}")
    if [[ -n $k8 ]]; then
        # shellcheck disable=SC2086
        set -- ${result8[i]}
        line+=" $1 | $(per_minute "$1" "$mins") | ${rss8[i]} | $3 | $4 | $(ratio "$prev8" "$1") |"
        [[ $6 == ok ]] && prev8=$1 || prev8=""
        notes+=("${labels[i]} min, --k 8: $6; why: ${why8[i]}")
    fi
    echo "$line"
done
echo
for note in "${notes[@]}"; do echo "- $note"; done
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
