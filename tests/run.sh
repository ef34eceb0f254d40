#!/bin/sh
# Runs every test binary under $BUILD/tests and every tests/*/*.sh script,
# adds up their "N passed, N failed" lines, and prints the total last.
BUILD=${BUILD:-build}
export BUILD
passed=0; failed=0; broken=""
log=$(mktemp); trap 'rm -f "$log"' EXIT

run_one() {
	name=$1; shift
	echo "== $name"
	"$@" >"$log" 2>&1
	rc=$?
	cat "$log"
	line=$(grep -E '^[0-9]+ passed, [0-9]+ failed' "$log" | tail -n 1)
	if [ -z "$line" ]; then
		echo "FAIL $name: exited $rc without a summary line"
		failed=$((failed + 1)); broken="$broken $name"; return
	fi
	p=$(echo "$line" | sed -E 's/^([0-9]+) passed.*/\1/')
	f=$(echo "$line" | sed -E 's/^[0-9]+ passed, ([0-9]+) failed.*/\1/')
	passed=$((passed + p)); failed=$((failed + f))
	if [ "$rc" -ne 0 ] && [ "$f" -eq 0 ]; then
		echo "FAIL $name: exited $rc"
		failed=$((failed + 1))
	fi
	[ "$f" -gt 0 ] && broken="$broken $name"
}

for t in $(find "$BUILD/tests" -type f -name 'test_*' | sort); do
	run_one "$t" "$t"
done
for s in $(find tests -name 'test_*.sh' | sort); do
	run_one "$s" sh "$s"
done
[ -n "$broken" ] && echo "failing:$broken"
echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
