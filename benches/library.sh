#!/usr/bin/env bash
# One set of classes over several captures: classifies the four labelled CMU captures (86_01,
# 13_29, 13_30, 14_14) together, at `--k 11` (the labels of the four together) and at automatic K,
# seeds 1-3, and scores each result with `repertoire eval RESULT L1 L2 L3 L4 --json`: strict
# Hungarian accuracy and purity over all frames, the smallest cross-capture consistency, and each
# capture's strict Hungarian accuracy under the joint classes. Then, on 86_01, 13_29 and 14_14
# alone at K = that capture's number of labels, the hierarchical search (`--hierarchical on
# --chunk-secs 30`, and 15) against the direct one (`--hierarchical off`), seeds 1-3. Then pairs
# of synthetic performances (`repertoire synth --seed A` and `--seed B`, 90 s each, written as
# a.bvh and b.bvh) classified together at automatic K, seeds 1-3, scored the same way.
#
# Usage: benches/library.sh BINARY [joint|hier|synth]   (default all three tables)
#   LIBRARY_SEEDS     the seeds (default "1 2 3")
#   LIBRARY_CHUNK_SECS  the chunk lengths of the hierarchical rows (default "30 15"). A capture
#                     is cut into ceil(length / chunk) chunks: 86_01, 13_29 and 14_14 (38-39 s)
#                     into 2 at 30 s and 3 at 15 s
#   LIBRARY_SYNTH_PAIRS  the synthetic pairs, as A,B seeds of `synth` (default "3,4 5,6 7,8")
#   LIBRARY_ARGS      more classify options for every run (default none), such as
#                     "--compare-joints directions"; results go to target/library/ARGS/
#   LIBRARY_REUSE=1   keep a result already in target/library/ rather than classify again
#   REPERTOIRE_DATA   the data folder (default tests/data)
# Needs python3 (benches/library.py prints the tables and checks eval's figures against the
# definitions). Results stay in target/library/.
set -euo pipefail
if (($# < 1 || $# > 2)); then
    echo "usage: $0 BINARY [joint|hier|synth]" >&2
    exit 2
fi
bin_given=$1
part=${2:-all}
case $part in all | joint | hier | synth) ;; *) echo "usage: $0 BINARY [joint|hier|synth]" >&2; exit 2 ;; esac
[[ -x $bin_given && -f $bin_given ]] || { echo "$0: $bin_given: not an executable file" >&2; exit 2; }
command -v python3 >/dev/null || { echo "$0: needs python3" >&2; exit 2; }
cd "$(dirname "$0")/.."
data=${REPERTOIRE_DATA:-tests/data}
seeds=${LIBRARY_SEEDS:-1 2 3}
chunk_secs=${LIBRARY_CHUNK_SECS:-30 15}
synth_pairs=${LIBRARY_SYNTH_PAIRS:-3,4 5,6 7,8}
read -r -a extra <<<"${LIBRARY_ARGS:-}"
out=target/library
if ((${#extra[@]})); then out=$out/$(echo "${extra[*]}" | tr -c 'a-zA-Z0-9\n' '_'); fi
mkdir -p "$out"
# A copy, so that a rebuild while this runs cannot change the binary under it.
cp -- "$bin_given" "$out/repertoire"
bin=$out/repertoire
manifest=$out/manifest.tsv
: >"$manifest"

captures=(cmu86/86_01 cmu_exercise/13_29 cmu_exercise/13_30 cmu_exercise/14_14)
for c in "${captures[@]}"; do
    for f in "$data/$c.bvh" "$data/$c.labels.csv"; do
        [[ -f $f ]] || { echo "$0: $f: no such file" >&2; exit 2; }
    done
done
label_names() { tail -q -n +2 "$@" | cut -d, -f3 | tr -d '\r ' | grep -v '^~' | grep -v '^$' | sort -u; }

# ordered_labels RESULT LABELS: LABELS (comma-separated) reordered to the result's captures,
# capture X.bvh taking X.labels.csv.
ordered_labels() {
    python3 - "$1" "$2" <<'EOF'
import json, os, sys
result = json.load(open(sys.argv[1]))
given = {os.path.basename(l)[: -len(".labels.csv")]: l for l in sys.argv[2].split(",")}
out = []
for c in result["captures"]:
    stem = os.path.splitext(os.path.basename(c["path"]))[0]
    if stem not in given:
        sys.exit(f"{sys.argv[1]}: capture {c['path']} has no labels file among {sys.argv[2]}")
    out.append(given.pop(stem))
if given:
    sys.exit(f"{sys.argv[1]}: no capture for {', '.join(given.values())}")
print(",".join(out))
EOF
}

# classify TABLE GROUP SEED TAG LABELS CLASSIFY_ARGS...: one run, its eval, one manifest line.
classify() {
    local table=$1 group=$2 seed=$3 tag=$4 labels=$5
    shift 5
    local json=$out/$tag.json status=ok wall=0
    if [[ ${LIBRARY_REUSE:-} == 1 && -s $json ]]; then
        wall=$(cat "$out/$tag.wall" 2>/dev/null || echo 0)
    else
        rm -f -- "$json"
        local t0 t1 rc=0
        t0=$(date +%s.%N)
        "$bin" classify "$@" ${extra[@]+"${extra[@]}"} --seed "$seed" --json "$json" -q \
            >/dev/null 2>"$out/$tag.err" || rc=$?
        t1=$(date +%s.%N)
        wall=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.1f", b - a }')
        echo "$wall" >"$out/$tag.wall"
        ((rc == 0)) || status="failed($rc)"
    fi
    if [[ $status == ok ]]; then
        # The result lists its captures in its own order (classify sorts them by file name), and
        # eval takes one labels file per capture in that order: match them up by file name.
        if labels=$(ordered_labels "$json" "$labels" 2>>"$out/$tag.err"); then
            local -a lf
            IFS=, read -r -a lf <<<"$labels"
            "$bin" eval "$json" "${lf[@]}" --json >"$out/$tag.eval.json" 2>"$out/$tag.eval.err" ||
                : >"$out/$tag.eval.json"
        else
            status="unmatched-captures"
        fi
    fi
    printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$table" "$group" "$seed" "$tag" "$wall" "$status" \
        "$labels" >>"$manifest"
    echo "  $tag: $status, ${wall} s" >&2
}

echo "binary: $bin_given; options: ${LIBRARY_ARGS:-none}; $(nproc) cores; $(date -u '+%Y-%m-%d %H:%M UTC'); load $(cut -d' ' -f1-3 /proc/loadavg)"
echo

if [[ $part == all || $part == joint ]]; then
    bvhs=() labels=()
    for c in "${captures[@]}"; do
        bvhs+=("$data/$c.bvh")
        labels+=("$data/$c.labels.csv")
    done
    all_labels=$(IFS=,; echo "${labels[*]}")
    k_all=$(label_names "${labels[@]}" | wc -l)
    for seed in $seeds; do
        classify joint "--k $k_all" "$seed" "joint_k${k_all}_$seed" "$all_labels" "${bvhs[@]}" --k "$k_all"
    done
    for seed in $seeds; do
        classify joint "auto" "$seed" "joint_auto_$seed" "$all_labels" "${bvhs[@]}"
    done
fi

if [[ $part == all || $part == hier ]]; then
    for c in cmu86/86_01 cmu_exercise/13_29 cmu_exercise/14_14; do
        name=$(basename "$c")
        k=$(label_names "$data/$c.labels.csv" | wc -l)
        for seed in $seeds; do
            for secs in $chunk_secs; do
                classify hier "$name|$k|hierarchical, $secs s chunks" "$seed" \
                    "${name}_hier${secs}_$seed" "$data/$c.labels.csv" "$data/$c.bvh" --k "$k" \
                    --hierarchical on --chunk-secs "$secs"
            done
            classify hier "$name|$k|direct" "$seed" "${name}_direct_$seed" \
                "$data/$c.labels.csv" "$data/$c.bvh" --k "$k" --hierarchical off
        done
    done
fi

if [[ $part == all || $part == synth ]]; then
    for pair in $synth_pairs; do
        IFS=, read -r sa sb <<<"$pair"
        [[ $sa =~ ^[0-9]+$ && $sb =~ ^[0-9]+$ ]] ||
            { echo "$0: LIBRARY_SYNTH_PAIRS: $pair is not two seeds A,B" >&2; exit 2; }
        dir=$out/synth_${sa}_$sb
        mkdir -p "$dir"
        # Each performance in its own name, as a.bvh and b.bvh, with a.labels.csv and b.labels.csv.
        "$bin" synth "$dir/a.bvh" --seed "$sa" >/dev/null
        "$bin" synth "$dir/b.bvh" --seed "$sb" >/dev/null
        for seed in $seeds; do
            classify synth "seeds $sa and $sb" "$seed" "synth_${sa}_${sb}_auto_$seed" \
                "$dir/a.labels.csv,$dir/b.labels.csv" "$dir/a.bvh" "$dir/b.bvh"
        done
    done
fi

# Group the hierarchical and direct rows of a capture together, in the order they were run.
python3 - "$manifest" <<'EOF'
import sys
lines = open(sys.argv[1]).read().splitlines()
order = {}
for l in lines:
    f = l.split("\t")
    order.setdefault((f[0], f[1]), len(order))
lines.sort(key=lambda l: order[tuple(l.split("\t")[:2])])
open(sys.argv[1], "w").write("".join(l + "\n" for l in lines))
EOF
python3 benches/library.py "$out"
echo
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
