#!/bin/sh
# `rayd color`: display signals for stdin lines, its options, PQ encode and
# decode, exit status 2 with one stderr line naming the bad input line, and
# line-by-line answers (stdout flushed while stdin waits).
BUILD=${BUILD:-build}
RAYD="$BUILD/rayd"
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0
ok() { echo "ok $1"; pass=$((pass + 1)); }
bad() { echo "FAIL $1: $2"; fail=$((fail + 1)); }

# same NAME GOT WANT
same() {
	if [ "$2" = "$3" ]; then ok "$1"; else bad "$1" "got '$2', wanted '$3'"; fi
}

# near NAME GOT WANT TOL: every number of GOT within TOL of WANT's
near() {
	if echo "$2 | $3" | awk -v tol="$4" '{
		n = split($0, s, "|"); a = split(s[1], x, " "); b = split(s[2], y, " ");
		if (a != b || a == 0) exit 1;
		for (i = 1; i <= a; i++) { d = x[i] - y[i]; if (d < 0) d = -d; if (d > tol) exit 1 }
	}'; then ok "$1"; else bad "$1" "got '$2', wanted '$3' within $4"; fi
}

# expect_fail NAME NEEDLE INPUT -- ARGS: exit 2, one stderr line with NEEDLE
expect_fail() {
	name=$1; needle=$2; input=$3; shift 4
	printf "$input" | "$RAYD" color "$@" >"$T/out" 2>"$T/err"
	rc=$?
	lines=$(wc -l <"$T/err")
	if [ "$rc" -ne 2 ]; then bad "$name" "exit $rc, wanted 2 ($(cat "$T/err"))"
	elif [ "$lines" -ne 1 ]; then bad "$name" "$lines lines on stderr: $(cat "$T/err")"
	elif ! grep -qF -- "$needle" "$T/err"; then bad "$name" "stderr lacks '$needle': $(cat "$T/err")"
	else ok "$name"; fi
}

run() { input=$1; shift; printf "$input" | "$RAYD" color "$@" 2>&1; }

# The note's sanity values (shared/notes/color.md): AP0 grey
same srgb_grey "$(run '0.18 0.18 0.18\n' --from ap0 --display sdr-srgb)" \
	"0.355954275 0.355954275 0.355954275"
near rec709_grey "$(run '0.18 0.18 0.18\n' --from ap0 --display sdr-rec709)" "0.38953012 0.38953012 0.38953012" 5e-8
for d in hdr10-1000 hdr10-2000 hdr10-4000 p3d65-pq-1000; do
	near "${d}_grey" "$(run '0.18 0.18 0.18\n' --from ap0 --display $d)" "0.3325901 0.3325901 0.3325901" 5e-8
done
near pq1000_white "$(run '1 1 1\n' --from ap0 --display hdr10-1000)" "0.5152951 0.5152951 0.5152951" 2e-7
# scRGB: 1.0 = 80 nit; ACES 1.0 is 107.44 nit on hdr10-1000
near scrgb_white "$(run '1 1 1\n' --from ap0 --display scrgb)" "1.343 1.343 1.343" 0.001

# Several lines; blank, comment and CRLF lines; the default space is rec709
out=$(run '0.1 0.2 0.3\n\n# a comment\n  1\t2   3  \r\n0 0 0\n' --display sdr-srgb)
same lines_in_lines_out "$(echo "$out" | wc -l | tr -d ' ')" 3
same black_is_zero "$(echo "$out" | tail -n 1)" "0 0 0"
same commas_and_equals "$(run '0.1,0.2, 0.3\n' --display=sdr-srgb --from=rec709)" \
	"$(run '0.1 0.2 0.3\n' --display sdr-srgb)"
same default_from_is_rec709 "$(run '0.1 0.2 0.3\n' --display sdr-srgb)" \
	"$(run '0.1 0.2 0.3\n' --from rec709 --display sdr-srgb)"
[ "$(run '0.1 0.2 0.3\n' --from acescg --display sdr-srgb)" != "$(run '0.1 0.2 0.3\n' --display sdr-srgb)" ] &&
	ok from_changes_result || bad from_changes_result "acescg gave the rec709 result"

# --exposure S multiplies by 2^S; --blue-fix F blends the LMT in
same exposure_one_stop "$(run '0.09 0.045 0.02\n' --display hdr10-2000 --exposure 1)" \
	"$(run '0.18 0.09 0.04\n' --display hdr10-2000)"
same blue_fix_zero "$(run '0.1 0.1 5\n' --display sdr-srgb --blue-fix 0)" "$(run '0.1 0.1 5\n' --display sdr-srgb)"
[ "$(run '0.1 0.1 5\n' --display sdr-srgb --blue-fix 1)" != "$(run '0.1 0.1 5\n' --display sdr-srgb)" ] &&
	ok blue_fix_acts || bad blue_fix_acts "no change on a bright blue"

# --display-primaries: identity for the display's own, a change for AdobeRGB
same remap_identity "$(run '0.5 0.1 0.05\n' --display hdr10-1000 \
	--display-primaries 0.708,0.292,0.170,0.797,0.131,0.046,0.3127,0.3290)" \
	"$(run '0.5 0.1 0.05\n' --display hdr10-1000)"
[ "$(run '0.5 0.1 0.05\n' --display sdr-srgb --display-primaries 0.64,0.33,0.21,0.71,0.15,0.06,0.3127,0.329)" != \
	"$(run '0.5 0.1 0.05\n' --display sdr-srgb)" ] && ok remap_adobe || bad remap_adobe "no change"

# --y-max: a very bright grey peaks at Y_MAX (green/blue; red is limited
# before the CAT)
peak=$(run '1e5 1e5 1e5\n' --from ap0 --display hdr10-1000 --y-max 600 --y-mid 12 | awk '{print $2}')
near y_max_600 "$(printf '%s\n' "$peak" | "$RAYD" color --pq-decode)" 600 0.05

# PQ encode / decode (colour-science test_st_2084.py)
same pq_encode "$(run '0\n100\n400\n10000\n' --pq-encode | tr '\n' ' ')" \
	"7.30955903e-07 0.508078422 0.652578598 1 "
near pq_decode "$(run '0.508078421517399\n1\n0\n' --pq-decode | tr '\n' ' ')" "100 10000 0" 1e-6

# Bad usage and bad lines
expect_fail no_display "needs --display" '' --
expect_fail unknown_display "--display" '' -- --display hdr9
expect_fail unknown_space "--from" '' -- --from xyz --display sdr-srgb
expect_fail unknown_option "unknown option --fast" '' -- --display sdr-srgb --fast
expect_fail blue_fix_range "--blue-fix" '' -- --display sdr-srgb --blue-fix 2
expect_fail exposure_text "--exposure" '' -- --display sdr-srgb --exposure lots
expect_fail y_on_sdr "--y-max applies only" '' -- --display sdr-rec709 --y-max 600
expect_fail y_range "Y_MAX" '' -- --display hdr10-1000 --y-max 20
expect_fail primaries_count "--display-primaries" '' -- --display sdr-srgb --display-primaries 0.64,0.33
expect_fail primaries_degenerate "primaries" '' -- --display sdr-srgb --display-primaries 0.1,0.1,0.2,0.2,0.3,0.3,0.3127,0.329
expect_fail pq_both "exclude each other" '' -- --pq-encode --pq-decode
expect_fail flag_value "--pq-encode takes no value" '' -- --pq-encode=1
expect_fail empty_value "bad value \"\" for --display" '' -- --display=
expect_fail pq_with_display "takes no other option" '' -- --pq-encode --display sdr-srgb
expect_fail two_numbers "stdin line 2: expected 3 numbers" '0.1 0.2 0.3\n0.1 0.2\n' -- --display sdr-srgb
expect_fail four_numbers "stdin line 1: expected 3 numbers" '1 2 3 4\n' -- --display sdr-srgb
expect_fail nan_text "stdin line 3: \"nan\" is not a finite number" '1 1 1\n\n1 nan 1\n' -- --display hdr10-1000
expect_fail inf_text "stdin line 1: \"inf\" is not a finite number" 'inf 0 0\n' -- --display scrgb
expect_fail huge_text "stdin line 1: \"1e999\" is not a finite number" '1e999 0 0\n' -- --display sdr-srgb
expect_fail word "stdin line 1: \"red\" is not a number" 'red 0 0\n' -- --display sdr-srgb
expect_fail pq_negative "stdin line 2: -5 cd/m^2 is negative" '5\n-5\n' -- --pq-encode
expect_fail pq_signal_range "stdin line 1: PQ signal 1.5 is outside 0..1" '1.5\n' -- --pq-decode
# the good lines before a bad one are answered
printf '0 0 0\nx\n' | "$RAYD" color --display sdr-srgb >"$T/out" 2>/dev/null
same answered_before_error "$(cat "$T/out")" "0 0 0"

# Help
"$RAYD" color --help >"$T/help" 2>&1 && grep -q -- "--display-primaries" "$T/help" &&
	ok color_help || bad color_help "no usage text"
"$RAYD" --help | grep -q "rayd color" && ok main_help_names_color || bad main_help_names_color "not in rayd --help"

# Line by line: an answer comes before stdin is closed (a rayd that does
# not flush is killed by the watchdog; writes to it then fail, not kill us)
trap '' PIPE
mkfifo "$T/in" "$T/out.fifo"
"$RAYD" color --from ap0 --display sdr-srgb <"$T/in" >"$T/out.fifo" 2>"$T/err" &
pid=$!
exec 3>"$T/in"
exec 4<"$T/out.fifo"
(sleep 10; kill "$pid" 2>/dev/null) 3>&- 4<&- &
watchdog=$!
printf '0.18 0.18 0.18\n' >&3
read -r first <&4
printf '1 1 1\n' >&3
read -r second <&4
exec 3>&-
wait "$pid"
rc=$?
exec 4<&-
kill "$watchdog" 2>/dev/null
same interactive_first "$first" "0.355954275 0.355954275 0.355954275"
same interactive_second "$second" "0.811970733 0.811970733 0.811970733"
same interactive_exit "$rc" 0

echo "$pass passed, $fail failed"
[ "$fail" -eq 0 ]
