#!/bin/bash
# This build against a previous version, side by side: builds REV (default:
# the commit in tests/bench/prev_rev) in a git worktree under
# $BUILD/prev/, then renders each scene with both binaries in alternation on
# one thread and compares their process CPU seconds pair by pair (the VM's
# speed drifts between minutes; a back-to-back pair shares the drift).
# Writes the section "## This version against <rev>" of tests/bench/RESULTS.md
# (or the file given as OUT) unless NO_WRITE=1.
#   tests/bench/vs_prev.sh [REV]      (make bench runs it; N=pairs, default 7)
set -eu
cd "$(dirname "$0")/../.."
BUILD=${BUILD:-build}
REV=${1:-$(tr -d ' \n' < tests/bench/prev_rev)}
N=${N:-7}
OUT=${OUT:-tests/bench/RESULTS.md}
cur=$BUILD/rayd
[ -x "$cur" ] || { echo "vs_prev: $cur is missing (make first)" >&2; exit 1; }
sha=$(git rev-parse --short "$REV^{commit}") || { echo "vs_prev: no commit $REV" >&2; exit 1; }
wt=$BUILD/prev/$sha
if [ ! -x "$wt/build/rayd" ]; then
	rm -rf "$wt"
	git worktree prune
	git worktree add --detach -f "$wt" "$sha" >/dev/null
	make -C "$wt" -j"$(nproc)" BUILD=build build/rayd >/dev/null
fi
prev=$wt/build/rayd
# name | scene | size | spp
scenes="builtin:cornell|builtin:cornell|256 256|16
Cornell PCG (cornell-pcg/scene.json)|../shared/scenes/cornell-pcg/scene.json|256 256|16
Stanford bunny|../shared/scenes/stanford-bunny/bun_zipper.ply|256 256|16
Sponza, interior|tests/bench/scenes/sponza_interior.json|128 128|8
Sponza (Dabrovic), its default view|../shared/scenes/sponza-dabrovic/sponza.obj.gz|128 128|8"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cpu() { # binary scene w h spp -> render seconds (--stats "seconds": the
	# ticks on one thread, without scene load and BVH build)
	"$1" render "$2" --width "$3" --height "$4" --spp "$5" --threads 1 --quiet \
		--out "$tmp/o.exr" --stats "$tmp/s.json" 2>/dev/null >/dev/null
	sed -n 's/^ *"seconds": *\([0-9.e+-]*\).*/\1/p' "$tmp/s.json"
}
rows=""
while IFS='|' read -r name scene size spp; do
	[ -e "$scene" ] || [ "${scene#builtin:}" != "$scene" ] || continue
	read -r w h <<<"$size"
	: > "$tmp/pairs"
	for i in $(seq "$N"); do
		a=$(cpu "$prev" "$scene" "$w" "$h" "$spp")
		b=$(cpu "$cur" "$scene" "$w" "$h" "$spp")
		echo "$a $b" >> "$tmp/pairs"
	done
	row=$(awk -v name="$name" -v size="${w}x$h" -v spp="$spp" '
		{ a[NR] = $1; b[NR] = $2; r[NR] = ($2 > 0) ? $1 / $2 : 0 }
		function med(x, n,   i, j, t) {
			for (i = 1; i <= n; i++) for (j = i + 1; j <= n; j++)
				if (x[j] < x[i]) { t = x[i]; x[i] = x[j]; x[j] = t }
			return x[int((n + 1) / 2)]
		}
		END {
			n = NR; lo = 1e9; hi = 0
			for (i = 1; i <= n; i++) { if (r[i] < lo) lo = r[i]; if (r[i] > hi) hi = r[i] }
			printf "| %s | %s | %d | %.2f | %.2f | **%.2fx** (%.2f-%.2f) |\n",
				name, size, spp, med(a, n), med(b, n), med(r, n), lo, hi
		}' "$tmp/pairs")
	echo "$row"
	rows="$rows$row
"
done <<<"$scenes"
[ "${NO_WRITE:-0}" = 1 ] && exit 0
sec="## This version against $sha

\`tests/bench/vs_prev.sh $sha\` ($(date -u '+%Y-%m-%d %H:%M UTC'); \`tests/bench/prev_rev\` names the version compared against): \`rayd render\` of each scene on 1 thread with default settings, the previous build ($sha, built in \`$BUILD/prev/$sha\`) and this one ($(git rev-parse --short HEAD)$(git diff --quiet HEAD -- server || echo ', with uncommitted changes')) in alternation, $N pairs; seconds are the render's (\`--stats\` \`seconds\`: its ticks on the one thread, without scene load and BVH build; medians), *speed-up* the median (and range) of previous / this over the back-to-back pairs. Load average at the end: $(cut -d' ' -f1-3 /proc/loadavg).

| scene | size | spp | previous s | this s | speed-up, paired |
|---|---|--:|--:|--:|--:|
$rows"
/usr/bin/python3 - "$OUT" "$sec" <<'EOF'
import re, sys
path, sec = sys.argv[1], sys.argv[2].rstrip("\n") + "\n\n"
try:
    text = open(path).read()
except FileNotFoundError:
    text = ""
pat = re.compile(r"^## This version against [^\n]*\n.*?(?=^## |\Z)", re.S | re.M)
if pat.search(text):
    text = pat.sub(lambda m: sec, text, count=1)
else:
    m = re.search(r"^## 1\. ", text, re.M)
    text = text[:m.start()] + sec + text[m.start():] if m else text + "\n" + sec
open(path, "w").write(text)
EOF
echo "vs_prev: written to $OUT"
