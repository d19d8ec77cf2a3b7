#!/usr/bin/env bash
# Reproduces the README's quality tables: classifies every labelled CMU capture (and the bundled
# sample) with each mode, at K = number of labels and with the default K sweep, over seeds 1-3,
# scores every result with `repertoire eval`, and prints markdown rows of the means.
#
# Usage: benches/quality.sh [MODE ...]   where MODE is a quoted set of classify options, e.g.
#        benches/quality.sh "" "--baseline uniform"
#   QUALITY_SEEDS   the seeds (default "1 2 3"; "4 5" for the seeds no choice was made on)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
mkdir -p target/quality
# A copy, so that a rebuild while this runs cannot change the binary under it.
cp target/release/repertoire target/quality/repertoire
bin=target/quality/repertoire
out=target/quality
mkdir -p "$out"
data=${REPERTOIRE_DATA:-tests/data}
captures=(cmu86/86_01 cmu_exercise/13_29 cmu_exercise/13_30 cmu_exercise/14_14)
if (($# == 0)); then set -- ""; fi

mean() { awk '{ s += $1; n++ } END { printf "%.3f", s / n }'; }

printf '| capture | mode | K | strict purity | strict Hungarian | strict NMI | tolerant purity | tolerant Hungarian | tolerant NMI |\n'
printf '|---|---|---|---|---|---|---|---|---|\n'
for mode in "$@"; do
    tag=$(echo "${mode:-default}" | tr -c 'a-zA-Z0-9' '_')
    for c in "${captures[@]}" sample; do
        if [[ $c == sample ]]; then bvh=assets/sample.bvh; labels=assets/sample.labels.csv
        else bvh=$data/$c.bvh; labels=$data/$c.labels.csv; fi
        name=$(basename "$c")
        nlabels=$(tail -n +2 "$labels" | cut -d, -f3 | grep -v '^~' | sort -u | wc -l)
        for kspec in "--k $nlabels" "sweep"; do
            rows=()
            for seed in ${QUALITY_SEEDS:-1 2 3}; do
                json=$out/${name}_${tag}_${kspec// /}_$seed.json
                # shellcheck disable=SC2086
                if [[ $kspec == sweep ]]; then
                    $bin classify "$bvh" $mode --seed $seed --quiet --json "$json" >/dev/null
                else
                    $bin classify "$bvh" $mode $kspec --seed $seed --quiet --json "$json" >/dev/null
                fi
                rows+=("$($bin eval "$json" "$labels" --json | python3 -c '
import json, sys
s = json.load(sys.stdin)
k = json.load(open(sys.argv[1]))["k"]
print(k, *(f"{s[m][x]:.4f}" for m in ("strict", "tolerant") for x in ("purity", "hungarian", "nmi")))
' "$json")")
            done
            cols=()
            for i in 1 2 3 4 5 6 7; do
                cols+=("$(printf '%s\n' "${rows[@]}" | awk -v i=$i '{ print $i }' | mean)")
            done
            ks=$(printf '%s\n' "${rows[@]}" | awk '{ print $1 }' | paste -sd/)
            label=$([[ $kspec == sweep ]] && echo "sweep: $ks" || echo "$nlabels")
            printf '| %s | %s | %s | %s | %s | %s | %s | %s | %s |\n' "$name" "${mode:-default}" "$label" \
                "${cols[1]}" "${cols[2]}" "${cols[3]}" "${cols[4]}" "${cols[5]}" "${cols[6]}"
        done
    done
done
