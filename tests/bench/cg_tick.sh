#!/bin/bash
# Instructions of the render ticks only (scene load and BVH build left out),
# on one thread, for three scenes: deterministic, so an A/B of two builds
# on this noisy VM can see a 1 % change. Not run by make bench or make
# test; needs valgrind (Debian: apt-get install valgrind).
#   tests/bench/cg_tick.sh [RAYD] [--cache]   (default RAYD: build/rayd)
# --cache adds callgrind's cache simulation (1 MiB last level) and prints
# the misses too. Prints: scene, instructions (and D1/LL misses), relMSE
# estimate (equal for two builds that render the same image).
BIN=${1:-build/rayd}
CACHE=; [ "${2:-}" = --cache ] && CACHE="--cache-sim=yes --LL=1048576,16,64"
out=$(mktemp -d); trap 'rm -rf "$out"' EXIT
run() {
	name=$1; shift
	valgrind --tool=callgrind $CACHE --toggle-collect=rd_renderer_tick_part \
		--callgrind-out-file="$out/$name.cg" "$BIN" render "$@" --threads 1 --quiet \
		--out "$out/$name.png" --stats "$out/$name.json" >/dev/null 2>&1 || { echo "$name: failed"; return; }
	tot=$(callgrind_annotate "$out/$name.cg" 2>/dev/null | grep 'PROGRAM TOTALS' | sed 's/ (100.0%)//g; s/ PROGRAM TOTALS//')
	rel=$(grep -o '"relmse_estimate": [0-9.e+-]*' "$out/$name.json" | cut -d' ' -f2)
	echo "$name $tot relmse $rel"
}
run cornell builtin:cornell --width 128 --height 128 --spp 8
run bunny ../shared/scenes/stanford-bunny/bun_zipper.ply --width 256 --height 256 --spp 8
run sponza_interior tests/bench/scenes/sponza_interior.json --width 128 --height 128 --spp 4
