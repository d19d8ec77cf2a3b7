#!/usr/bin/env bash
# The ablation behind docs/quality.md: the default mode with one departure from the paper undone
# at a time, scored at K = number of labels (strict Hungarian accuracy, mean of seeds 1-3), and the
# ways of choosing K (strict and tolerant purity and strict NMI at the chosen K, mean of seeds 1-3).
#
# Usage: benches/ablation.sh [all|loo|k]   (default all; loo: the first table only, k: the second)
set -euo pipefail
part=${1:-all}
case $part in all | loo | k) ;; *) echo "usage: $0 [all|loo|k]" >&2; exit 2 ;; esac
cd "$(dirname "$0")/.."
cargo build --release --quiet
out=target/ablation
mkdir -p "$out"
cp target/release/repertoire "$out/repertoire"
bin=$out/repertoire
data=${REPERTOIRE_DATA:-tests/data}
captures=(cmu86/86_01 cmu_exercise/13_29 cmu_exercise/13_30 cmu_exercise/14_14 sample)

paths() {
    if [[ $1 == sample ]]; then echo "assets/sample.bvh assets/sample.labels.csv"
    else echo "$data/$1.bvh $data/$1.labels.csv"; fi
}

# score CAPTURE METRIC_EXPR OPTIONS...: mean over seeds 1-3 of the given scores.
score() {
    local c=$1 fields=$2; shift 2
    read -r bvh labels < <(paths "$c")
    local tag
    tag=$(echo "$c $*" | tr -c 'a-zA-Z0-9' '_')
    for seed in 1 2 3; do
        $bin classify "$bvh" "$@" --seed $seed --quiet --json "$out/$tag$seed.json" >/dev/null
        $bin eval "$out/$tag$seed.json" "$labels" --json | python3 -c "
import json, sys
s = json.load(sys.stdin)
k = json.load(open('$out/$tag$seed.json'))['k']
print(k, ' '.join('%.4f' % eval(f, {}, {'s': s}) for f in sys.argv[1].split(',')))
" "$fields"
    done | awk '{ k = k (NR > 1 ? "/" : "") $1; for (i = 2; i <= NF; i++) t[i] += $i; n = NF }
        END { printf "%s", k; for (i = 2; i <= n; i++) printf " %.3f", t[i] / 3; printf "\n" }'
}

nlabels() {
    read -r _ labels < <(paths "$1")
    tail -n +2 "$labels" | cut -d, -f3 | grep -v '^~' | sort -u | wc -l
}

if [[ $part != k ]]; then
echo "## Strict Hungarian accuracy at K = number of labels, mean of seeds 1-3"
printf '| variant |'; for c in "${captures[@]}"; do printf ' %s |' "$(basename "$c")"; done; printf ' mean |\n'
printf '|---|'; for _ in "${captures[@]}"; do printf -- '---|'; done; printf -- '---|\n'
variants=("" "--context-secs 0" "--refine-secs 0" "--context-secs 0 --refine-secs 0"
    "--segment-distance utw --mirror false" "--mirror false" "--velocity-weight 0.01"
    "--kmedoids paper" "--objective paper" "--cut-every-secs 1" "--merge-short-tail true" "--faithful")
for v in "${variants[@]}"; do
    printf '| %s |' "${v:-default}"
    total=0
    for c in "${captures[@]}"; do
        # shellcheck disable=SC2086
        h=$(score "$c" "s['strict']['hungarian']" --k "$(nlabels "$c")" $v | awk '{ print $2 }')
        printf ' %s |' "$h"
        total=$(awk -v a="$total" -v b="$h" 'BEGIN { print a + b }')
    done
    printf ' %s |\n' "$(awk -v t="$total" -v n=${#captures[@]} 'BEGIN { printf "%.3f", t / n }')"
done
echo
fi
[[ $part == loo ]] && exit 0

echo "## Choosing K over the default sweep 2..20: chosen K per seed, strict purity, tolerant purity, strict NMI"
printf '| --k-select |'; for c in "${captures[@]}"; do printf ' %s (%s labels) |' "$(basename "$c")" "$(nlabels "$c")"; done; printf '\n'
printf '|---|'; for _ in "${captures[@]}"; do printf -- '---|'; done; printf '\n'
for sel in log-knee knee silhouette fitness; do
    printf '| %s |' "$sel"
    for c in "${captures[@]}"; do
        r=$(score "$c" "s['strict']['purity'],s['tolerant']['purity'],s['strict']['nmi']" --k-select $sel)
        printf ' %s |' "$(echo "$r" | awk '{ printf "K %s: %s, %s / %s", $1, $2, $3, $4 }')"
    done
    printf '\n'
done
