"""Tables of benches/library.sh: reads the manifest the script writes and prints markdown.

Usage: python3 benches/library.py OUTDIR

OUTDIR/manifest.tsv has one line per run, tab-separated:
    table  group  seed  tag  wall  status  labels (comma-separated, in the captures' order)
and OUTDIR/TAG.json is the result, OUTDIR/TAG.eval.json what `repertoire eval ... --json` printed
(empty when it failed), OUTDIR/TAG.err the stderr of the run.

Every score is computed here too, from the result's segments and the label files, by the
definitions of src/eval (strict labels: a `~` window's first floor(len/2) frames take the label
before it, the rest the label after it; labels unified by name across captures; Hungarian accuracy
by an exact assignment). Where `eval --json` printed a figure, that figure is shown, and if this
script's own disagrees by more than 1e-9 it says so on stderr and marks the cell with `!`. Where
eval printed none (the cross-capture consistency, or per-capture scores, before eval reports them),
this script's own is shown, marked `*`.
"""

import json
import os
import sys
from collections import defaultdict

TOL = 1e-9


def load_labels(path):
    """Strict label of every frame of one label file."""
    spans = []
    with open(path, encoding="utf-8") as f:
        lines = f.read().lstrip("\ufeff").splitlines()
    for line in lines[1:]:
        if line.strip():
            start, end, label = (x.strip() for x in line.split(","))
            spans.append((int(start), int(end), label))
    out = []
    for i, (start, end, label) in enumerate(spans):
        if label.startswith("~"):
            half = (end - start) // 2
            out += [spans[i - 1][2]] * half + [spans[i + 1][2]] * (end - start - half)
        else:
            out += [label] * (end - start)
    return out


def capture_classes(result, capture):
    out = []
    for s in result["segments"]:
        if s.get("capture", 0) == capture:
            out += [s["class"]] * (s["end_frame"] - s["start_frame"])
    return out


def assignment(counts, classes, labels):
    """Most frames matched by a one-to-one class-to-label mapping (exact, DP over label subsets)."""
    if len(labels) > 16:
        raise SystemExit(f"library.py: {len(labels)} labels is too many for the exact assignment")
    index = {l: i for i, l in enumerate(labels)}
    best = {0: 0}
    for c in classes:
        row = [(index[l], n) for (cc, l), n in counts.items() if cc == c]
        nxt = dict(best)
        for mask, v in best.items():
            for j, n in row:
                if not mask >> j & 1:
                    m = mask | 1 << j
                    if nxt.get(m, -1) < v + n:
                        nxt[m] = v + n
        best = nxt
    return max(best.values())


def metrics(pairs):
    """Strict purity and Hungarian accuracy of (class, label) frame pairs."""
    counts = defaultdict(int)
    for p in pairs:
        counts[p] += 1
    classes = sorted({c for c, _ in counts})
    labels = sorted({l for _, l in counts})
    total = sum(counts.values())
    majority = sum(max(n for (cc, _), n in counts.items() if cc == c) for c in classes)
    return majority / total, assignment(counts, classes, labels) / total


def consistency(parts):
    """(share, label, capture) for each label in two or more captures (see src/eval)."""
    overall = defaultdict(int)
    per = defaultdict(lambda: defaultdict(int))
    for capture, pairs in enumerate(parts):
        for c, l in pairs:
            overall[(c, l)] += 1
            per[(l, capture)][c] += 1
    out = []
    for label in sorted({l for _, l in overall}):
        captures = sorted(k for (l, k) in per if l == label)
        if len(captures) < 2:
            continue
        cls = min(
            (c for (c, l) in overall if l == label),
            key=lambda c: (-overall[(c, label)], c),
        )
        for k in captures:
            n = sum(per[(label, k)].values())
            out.append((per[(label, k)][cls] / n, label, k))
    return out


def differs(a, b):
    return a is not None and b is not None and abs(a - b) > TOL


def score_run(outdir, tag, label_files):
    """Figures of one run: a dict, or the reason it has none."""
    path = os.path.join(outdir, tag + ".json")
    result = json.load(open(path))
    parts = []
    for i, lf in enumerate(label_files):
        truth = load_labels(lf)
        classes = capture_classes(result, i)
        if len(classes) != len(truth):
            return f"capture {i}: {len(classes)} classified frames but {lf} covers {len(truth)}"
        parts.append(list(zip(classes, truth)))
    purity, hungarian = metrics([p for part in parts for p in part])
    per_capture = [metrics(part)[1] for part in parts]
    cons = consistency(parts)
    mine = {
        "purity": purity,
        "hungarian": hungarian,
        "per_capture": per_capture,
        "min_consistency": min(cons) if cons else None,
    }

    ev = {}
    eval_path = os.path.join(outdir, tag + ".eval.json")
    if os.path.exists(eval_path) and os.path.getsize(eval_path) > 0:
        try:
            ev = json.load(open(eval_path))
        except json.JSONDecodeError:
            ev = {}
    fig = {"source": {}}

    def take(name, theirs, own):
        bad = differs(theirs, own)
        if bad:
            print(f"library.py: {tag}: eval's {name} {theirs} but the definitions give {own}",
                  file=sys.stderr)
        if theirs is None:
            fig["source"][name] = "*"
            return own
        fig["source"][name] = "!" if bad else ""
        return theirs

    strict = ev.get("strict") or {}
    fig["purity"] = take("purity", strict.get("purity"), purity)
    fig["hungarian"] = take("hungarian", strict.get("hungarian"), hungarian)
    theirs_caps = ev.get("captures") if isinstance(ev.get("captures"), list) else None
    if len(label_files) == 1 and theirs_caps is None:
        theirs_caps = [ev] if strict else None
    fig["per_capture"] = []
    for i, own in enumerate(per_capture):
        theirs = None
        if theirs_caps and i < len(theirs_caps):
            theirs = (theirs_caps[i].get("strict") or {}).get("hungarian")
        fig["per_capture"].append(take(f"capture {i} hungarian", theirs, own))
        fig["source"][f"cap{i}"] = fig["source"].pop(f"capture {i} hungarian")
    theirs_min = ev.get("min_consistency") if "min_consistency" in ev else None
    own_min = mine["min_consistency"]
    fig["min_consistency"] = take(
        "min_consistency", theirs_min, own_min[0] if own_min else None
    )
    fig["min_where"] = (own_min[1], own_min[2]) if own_min else None
    fig["consistency"] = cons
    search = result.get("search") or {}
    fig["k"] = result.get("k")
    fig["path"] = search.get("path", "?")
    fig["chunks"] = len(search.get("chunks") or [])
    fig["eval_ok"] = bool(strict)
    return fig


def fmt(x, mark=""):
    return "-" if x is None else f"{x:.3f}{mark}"


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def main():
    outdir = sys.argv[1]
    runs = []
    with open(os.path.join(outdir, "manifest.tsv"), encoding="utf-8") as f:
        for line in f:
            table, group, seed, tag, wall, status, labels = line.rstrip("\n").split("\t")
            runs.append(dict(table=table, group=group, seed=seed, tag=tag, wall=wall,
                             status=status, labels=labels.split(",")))
    names = None
    eval_missing = set()

    cache = {}

    def figures(run):
        if run["tag"] not in cache:
            cache[run["tag"]] = compute(run)
        return cache[run["tag"]]

    def compute(run):
        if run["status"] != "ok":
            err = os.path.join(outdir, run["tag"] + ".err")
            tail = open(err).read().strip().splitlines()[-1:] if os.path.exists(err) else []
            return f"{run['status']}: {' '.join(tail)}"
        fig = score_run(outdir, run["tag"], run["labels"])
        if isinstance(fig, dict) and not fig["eval_ok"]:
            eval_missing.add(run["tag"])
        return fig

    def joint_table(runs, names, first):
        """The table of runs over several captures named `names`, a row per run and a mean row
        per group (`first` heads the group column)."""
        print(f"| {first} | seed | K chosen | path | chunks | strict Hungarian | strict purity "
              "| min consistency (label, capture) | "
              + " | ".join(f"{n} Hungarian" for n in names) + " | wall s |")
        print("|---" * (9 + len(names)) + "|")
        for group in dict.fromkeys(r["group"] for r in runs):
            figs = []
            for r in (r for r in runs if r["group"] == group):
                fig = figures(r)
                if isinstance(fig, str):
                    print(f"| {group} | {r['seed']} | {fig} |")
                    continue
                figs.append((fig, r))
                src = fig["source"]
                where = (f" ({fig['min_where'][0]}, {names[fig['min_where'][1]]})"
                         if fig["min_where"] else "")
                print(f"| {group} | {r['seed']} | {fig['k']} | {fig['path']} | {fig['chunks']} "
                      f"| {fmt(fig['hungarian'], src['hungarian'])} "
                      f"| {fmt(fig['purity'], src['purity'])} "
                      f"| {fmt(fig['min_consistency'], src['min_consistency'])}{where} | "
                      + " | ".join(fmt(h, src[f"cap{i}"]) for i, h in enumerate(fig["per_capture"]))
                      + f" | {r['wall']} |")
            if len(figs) > 1:
                ks = "/".join(str(f["k"]) for f, _ in figs)
                print(f"| {group} | mean | {ks} | | "
                      f"| {fmt(mean([f['hungarian'] for f, _ in figs]))} "
                      f"| {fmt(mean([f['purity'] for f, _ in figs]))} "
                      f"| {fmt(mean([f['min_consistency'] for f, _ in figs]))} | "
                      + " | ".join(fmt(mean([f["per_capture"][i] for f, _ in figs]))
                                   for i in range(len(names)))
                      + f" | {mean([float(r['wall']) for _, r in figs]):.1f} |")

    joint = [r for r in runs if r["table"] == "joint"]
    if joint:
        names = [os.path.basename(l).split(".")[0] for l in joint[0]["labels"]]
        print("## The four labelled CMU captures classified together")
        print()
        print("Strict scores over all frames of the four; the per-capture columns are the strict "
              "Hungarian accuracy of the same joint result against each capture's labels alone; "
              "min consistency is the smallest share, over labels found in two or more captures "
              "and the captures they are in, of a label's frames falling in the class that holds "
              "most of that label's frames overall.")
        print()
        joint_table(joint, names, "K")
        print()
        # The consistency of every label of the first run of each group, for the record.
        for group in dict.fromkeys(r["group"] for r in joint):
            r = next(r for r in joint if r["group"] == group)
            fig = figures(r)
            if isinstance(fig, dict) and fig["consistency"]:
                shares = ", ".join(f"{l}@{names[k]} {s:.3f}" for s, l, k in fig["consistency"])
                print(f"- consistency, {group}, seed {r['seed']}: {shares}")
        print()

    hier = [r for r in runs if r["table"] == "hier"]
    if hier:
        print("## Hierarchical (`--hierarchical on --chunk-secs S`) against direct "
              "(`--hierarchical off`), one capture at K = its labels")
        print()
        print("| capture | K | search | path | chunks | strict Hungarian, seeds | "
              "mean strict Hungarian | mean strict purity | mean wall s |")
        print("|---|---|---|---|---|---|---|---|---|")
        for group in dict.fromkeys(r["group"] for r in hier):
            rows = [r for r in hier if r["group"] == group]
            figs = [(figures(r), r) for r in rows]
            good = [(f, r) for f, r in figs if isinstance(f, dict)]
            bad = [f for f, _ in figs if isinstance(f, str)]
            capture, k, search = group.split("|")
            if not good:
                print(f"| {capture} | {k} | {search} | {'; '.join(bad)} |")
                continue
            seeds = "/".join(fmt(f["hungarian"], f["source"]["hungarian"]) for f, _ in good)
            paths = "/".join(dict.fromkeys(f["path"] for f, _ in good))
            chunks = "/".join(dict.fromkeys(str(f["chunks"]) for f, _ in good))
            print(f"| {capture} | {k} | {search} | {paths} | {chunks} | {seeds} "
                  f"| {fmt(mean([f['hungarian'] for f, _ in good]))} "
                  f"| {fmt(mean([f['purity'] for f, _ in good]))} "
                  f"| {mean([float(r['wall']) for _, r in good]):.1f} |"
                  + (f" {'; '.join(bad)}" if bad else ""))
        print()
    synth = [r for r in runs if r["table"] == "synth"]
    if synth:
        print("## Pairs of synthetic performances classified together, automatic K")
        print()
        print("Each pair is `repertoire synth --seed A` and `--seed B` (90 s each, the sample's "
              "six movements in blocks of 4 to 7 s), strict scores over both; per-capture "
              "columns as above.")
        print()
        joint_table(synth, ["a", "b"], "pair")
        print()
    if eval_missing:
        print(f"- `eval --json` printed no scores for {len(eval_missing)} run(s) "
              f"(e.g. {sorted(eval_missing)[0]}): their figures are this script's own.")
    print("- `*`: computed by benches/library.py from the result and the label files, "
          "because `eval --json` did not print it; `!`: eval's figure, which disagrees with "
          "benches/library.py's (see stderr).")


if __name__ == "__main__":
    main()
