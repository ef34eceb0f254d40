#!/bin/sh
# Runs the benchmarks (make bench sets BUILD) and writes tests/bench/RESULTS.md.
BUILD=${BUILD:-build}
out=tests/bench/RESULTS.md
bin="$BUILD/tests/bench/bench_render"
if [ ! -x "$bin" ]; then
	echo "run.sh: $bin is missing (build it with make bench)" >&2
	exit 1
fi
load=$(cut -d' ' -f1 /proc/loadavg)
echo "bench: load average $load before the run"
if awk -v l="$load" 'BEGIN { exit !(l > 1.5) }'; then
	echo "bench: the machine is busy; the numbers will be noisy (see uptime)"
fi
"$bin" "$out" || { echo "run.sh: $bin failed" >&2; exit 1; }
# this build against the previous version (tests/bench/prev_rev), side by
# side; replaces only its own section
BUILD="$BUILD" OUT="$out" bash tests/bench/vs_prev.sh || { echo "run.sh: vs_prev.sh failed" >&2; exit 1; }
# the colour-pipeline bench replaces only its own section
color="$BUILD/tests/bench/bench_color"
if [ -x "$color" ]; then
	"$color" "$out" || { echo "run.sh: $color failed" >&2; exit 1; }
fi
# the many-light bench replaces only its own section of the file
lights="$BUILD/tests/bench/bench_lights"
if [ -x "$lights" ]; then
	"$lights" "$out" || { echo "run.sh: $lights failed" >&2; exit 1; }
fi
# the frame-encoding bench replaces only its own section
framepack="$BUILD/tests/bench/bench_framepack"
if [ -x "$framepack" ]; then
	"$framepack" "$out" || { echo "run.sh: $framepack failed" >&2; exit 1; }
fi
# the spectral reference bench (issue 7) replaces its section of tests/bench/ACCURACY.md
[ ! -x "$BUILD/tests/bench/bench_spectral" ] || "$BUILD/tests/bench/bench_spectral" tests/bench/ACCURACY.md || { echo "run.sh: bench_spectral failed" >&2; exit 1; }
# the service bench starts its own daemon and replaces its own section
if [ -x /usr/bin/python3 ] && [ -x "$BUILD/rayd" ]; then
	/usr/bin/python3 tests/bench/bench_service.py "$out" || { echo "run.sh: bench_service failed" >&2; exit 1; }
fi
echo "bench: results written to $out"
