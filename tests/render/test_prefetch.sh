#!/bin/sh
# The renderer's software prefetches are in the object code. GCC deletes
# the calls of a helper that only loads and prefetches (it finds it free
# of side effects) unless the helper was inlined first: prefetch_hit ran
# for a session as no instruction at all. This reads integrator.o's
# disassembly, with the inlined function each instruction came from, and
# counts the prefetches of each helper. Ends with "N passed, N failed".
BUILD=${BUILD:-build}
OBJ="$BUILD/obj/server/render/integrator.o"
passed=0; failed=0
if [ ! -f "$OBJ" ] || ! command -v objdump >/dev/null 2>&1; then
	echo "FAIL prefetch: $OBJ or objdump is missing"
	echo "0 passed, 1 failed"
	exit 1
fi
counts=$(objdump -dl --no-show-raw-insn "$OBJ" |
	awk '/^[a-z_0-9]+\(\):$/ { fn = $1 } /\tprefetch/ { n[fn]++ } END { for (f in n) print f, n[f] }')
check() { # helper, minimum count
	got=$(echo "$counts" | awk -v f="$1():" '$1 == f { print $2 }')
	if [ "${got:-0}" -ge "$2" ]; then
		echo "ok prefetch $1: ${got} prefetches"; passed=$((passed + 1))
	else
		echo "FAIL prefetch $1: ${got:-0} prefetches, want >= $2"; failed=$((failed + 1))
	fi
}
# the triangle record, 3 vertex normals (two lines each), 3 tangents
check prefetch_hit 8
# the first lines of the sum, sum of squares, half B sum and both counts
check rd_accum_prefetch 5
check split_hits 1
check new_paths 1
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
