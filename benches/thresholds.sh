#!/usr/bin/env bash
# The leave-one-capture-out figures of the two thresholds chosen for Quality II: the pose
# context (--context-secs) and how far cuts move once the search is done (--refine-secs). Runs
# the default mode over a grid of both, at K = number of labels, seeds 1-3, on every labelled
# CMU capture and the sample, and prints:
#   - the grid: strict Hungarian accuracy per capture (mean of the seeds) and the mean;
#   - for each capture held out, the setting with the best mean on the others, and the held-out
#     capture's figure under it (for both thresholds together and for each with the other at
#     its default).
#
# Usage: benches/thresholds.sh          (about 25 minutes on 2 cores)
#   THRESHOLD_CONTEXT  the context values (default "0 0.25 0.5 0.75 1.0")
#   THRESHOLD_REFINE   the refine values (default "0 0.25 0.5 1.0")
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
out=target/thresholds
mkdir -p "$out"
cp target/release/repertoire "$out/repertoire"
bin=$out/repertoire
data=${REPERTOIRE_DATA:-tests/data}
captures=(cmu86/86_01 cmu_exercise/13_29 cmu_exercise/13_30 cmu_exercise/14_14 sample)
contexts=${THRESHOLD_CONTEXT:-0 0.25 0.5 0.75 1.0}
refines=${THRESHOLD_REFINE:-0 0.25 0.5 1.0}
grid=$out/grid.tsv
: >"$grid"
for c in "${captures[@]}"; do
    if [[ $c == sample ]]; then bvh=assets/sample.bvh; labels=assets/sample.labels.csv
    else bvh=$data/$c.bvh; labels=$data/$c.labels.csv; fi
    name=$(basename "$c")
    k=$(tail -n +2 "$labels" | cut -d, -f3 | grep -v '^~' | sort -u | wc -l)
    for ctx in $contexts; do
        for ref in $refines; do
            for seed in 1 2 3; do
                json=$out/${name}_${ctx}_${ref}_$seed.json
                "$bin" classify "$bvh" --k "$k" --context-secs "$ctx" --refine-secs "$ref" \
                    --seed "$seed" --quiet --json "$json" >/dev/null
                h=$("$bin" eval "$json" "$labels" --json |
                    python3 -c 'import json, sys; print(json.load(sys.stdin)["strict"]["hungarian"])')
                printf '%s\t%s\t%s\t%s\t%s\n' "$name" "$ctx" "$ref" "$seed" "$h" >>"$grid"
            done
        done
    done
done
python3 - "$grid" <<'PY'
import collections, sys
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    name, ctx, ref, seed, h = line.split("\t")
    runs[(float(ctx), float(ref), name)].append(float(h))
score = {key: sum(v) / len(v) for key, v in runs.items()}
caps = list(dict.fromkeys(k[2] for k in score))
settings = sorted({k[:2] for k in score})
mean = lambda s, on: sum(score[(*s, c)] for c in on) / len(on)
print("| --context-secs | --refine-secs | " + " | ".join(caps) + " | mean |")
print("|---|---|" + "---|" * (len(caps) + 1))
for s in settings:
    print(f"| {s[0]:g} | {s[1]:g} | " + " | ".join(f"{score[(*s, c)]:.3f}" for c in caps)
          + f" | {mean(s, caps):.3f} |")
# Ties go to the smaller value, context first.
best = lambda cands, on: max(cands, key=lambda s: (round(mean(s, on), 9), -s[0], -s[1]))
chosen = best(settings, caps)
print(f"\nchosen on every capture: --context-secs {chosen[0]:g} --refine-secs {chosen[1]:g}\n")
print("| held out | " + " | ".join(caps) + " |")
print("|---|" + "---|" * len(caps))
rows = [("both", settings),
        (f"context (refine {chosen[1]:g})", [s for s in settings if s[1] == chosen[1]]),
        (f"refine (context {chosen[0]:g})", [s for s in settings if s[0] == chosen[0]])]
for name, cands in rows:
    cells = []
    for held in caps:
        s = best(cands, [c for c in caps if c != held])
        cells.append(f"{s[0]:g} / {s[1]:g}: {score[(*s, held)]:.3f}")
    print(f"| {name} | " + " | ".join(cells) + " |")
PY
