#!/usr/bin/env bash
# Writes a long capture for the scale benchmark: SRC's motion repeated N times end to end, under
# SRC's own header (HIERARCHY, MOTION and Frame Time as they are), with `Frames:` set to N times
# SRC's frame count. Lines keep their endings (LF or CRLF); blank lines after the last frame are
# dropped. awk only: no build needed.
#
# Usage: benches/make_long.sh SRC.bvh N OUT.bvh
#   e.g. benches/make_long.sh tests/data/cmu86/86_01.bvh 47 /tmp/86_01x47.bvh   (~30 min at 120 fps)
# OUT is written whole or not at all (through a temporary file beside it); SRC may be OUT.
set -euo pipefail
if (($# != 3)); then
    echo "usage: $0 SRC.bvh N OUT.bvh" >&2
    exit 2
fi
src=$1 n=$2 out=$3
if ! [[ $n =~ ^[1-9][0-9]{0,5}$ ]]; then
    echo "$0: N must be a whole number from 1 to 999999, not \`$n\`" >&2
    exit 2
fi
if [[ ! -f $src || ! -r $src ]]; then
    echo "$0: $src: not a readable file" >&2
    exit 1
fi
tmp=$(mktemp "$(dirname -- "$out")/.make_long.XXXXXX")
trap 'rm -f -- "$tmp"' EXIT

# state 0: the hierarchy, up to MOTION; 1: looking for Frames:; 2: looking for Frame Time:;
# 3: the frames. The header is kept line by line, the frames in memory, and all printed at the end.
awk -v n="$n" -v src="$src" '
function fail(msg) { printf "%s: %s\n", src, msg > "/dev/stderr"; failed = 1; exit 1 }
{
    cr = sub(/\r$/, "") ? "\r" : ""
    line = $0
    sub(/^[ \t]+/, "", line)
}
state == 0 { header[++nh] = $0 cr; if (line ~ /^MOTION[ \t]*$/) state = 1; next }
state == 1 {
    if (line ~ /^Frames:/) {
        declared = line
        sub(/^Frames:[ \t]*/, "", declared)
        sub(/[ \t]+$/, "", declared)
        if (declared !~ /^[0-9]+$/) fail("line " NR ": `Frames:` is not followed by a number")
        frames_line = ++nh
        frames_cr = cr
        state = 2
        next
    }
    if (line != "") fail("line " NR ": expected `Frames:` after MOTION")
    header[++nh] = $0 cr
    next
}
state == 2 {
    header[++nh] = $0 cr
    if (line ~ /^Frame Time:/) state = 3
    else if (line != "") fail("line " NR ": expected `Frame Time:` after `Frames:`")
    next
}
state == 3 {
    if (line == "") { blank++; next }
    if (blank) fail("line " NR ": a blank line among the frames")
    rows[++nr] = $0 cr
}
END {
    if (failed) exit 1
    if (state < 3) fail("no MOTION block with `Frames:` and `Frame Time:`")
    if (nr != declared + 0) fail("`Frames: " declared "` but " nr " frame lines")
    if (nr == 0) fail("no frames to repeat")
    header[frames_line] = "Frames: " (nr * n) frames_cr
    for (i = 1; i <= nh; i++) print header[i]
    for (k = 1; k <= n; k++) for (i = 1; i <= nr; i++) print rows[i]
}' "$src" >"$tmp"
# mktemp makes the file private; give it the mode a new file would have.
chmod "$(printf '%o' $((0666 & ~$(umask))))" "$tmp"
mv -f -- "$tmp" "$out"
trap - EXIT
