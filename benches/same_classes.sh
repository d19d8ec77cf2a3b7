#!/usr/bin/env bash
# Checks that a change left the classes alone: classifies 86_01, 13_29, 14_14 and the bundled
# sample with seeds 1-3 in both modes (the default sweep), with two builds, and diffs the
# segments and classes of every result. Anything else in the JSON (timings, params, schema) may
# differ. Exits 1 and names the results that differ.
#
# Usage: benches/same_classes.sh OLD_BINARY [NEW_BINARY]
#   NEW_BINARY defaults to this tree's release build (built first). Results land in
#   target/same-classes/{old,new}/.
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1
new=${2:-}
if [[ -z $new ]]; then
    cargo build --release --locked --quiet
    mkdir -p target/same-classes
    cp target/release/repertoire target/same-classes/repertoire
    new=target/same-classes/repertoire
fi
data=${REPERTOIRE_DATA:-tests/data}
captures=("$data/cmu86/86_01.bvh" "$data/cmu_exercise/13_29.bvh" "$data/cmu_exercise/14_14.bvh"
    assets/sample.bvh)
status=0
for side in old new; do mkdir -p "target/same-classes/$side"; done
for bvh in "${captures[@]}"; do
    name=$(basename "$bvh" .bvh)
    for mode in default faithful; do
        flag=""
        [[ $mode == faithful ]] && flag=--faithful
        for seed in 1 2 3; do
            tag=${name}_${mode}_$seed
            for side in old new; do
                bin=$old
                [[ $side == new ]] && bin=$new
                json=target/same-classes/$side/$tag.json
                # shellcheck disable=SC2086
                [[ -s $json && $side == old ]] ||
                    "$bin" classify "$bvh" $flag --seed "$seed" --quiet --json "$json" >/dev/null
            done
            # Segments as frames and class: results before several captures name no capture.
            shape='[.k, (.segments | map({start_frame, end_frame, class})), .classes]'
            a=$(jq -c "$shape" "target/same-classes/old/$tag.json")
            b=$(jq -c "$shape" "target/same-classes/new/$tag.json")
            if [[ $a == "$b" ]]; then
                echo "same     $tag (K = $(jq .k "target/same-classes/new/$tag.json"))"
            else
                echo "DIFFERENT $tag"
                status=1
            fi
        done
    done
done
exit "$status"
