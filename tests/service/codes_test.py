"""The error codes the daemon can send, three ways, must be one list: the
codes in the server's sources (every rd_http_respond_error call and every
error JSON written by hand for the stream), the table of
protocol/PROTOCOL.md "Errors", and the code enum of
protocol/schemas/error.json. Static: reads files, needs no daemon (argv[1]
is taken for svclib and unused). Run by test_service.sh from the root."""
import glob
import json
import re

from svclib import check, summary

SOURCES = sorted(glob.glob("server/**/*.c", recursive=True))
CODE = re.compile(r"^[a-z]+(_[a-z]+)*$")


def strip_comments(src):
    """C source without comments (their line breaks kept), string and char
    literals kept."""
    out, i, n = [], 0, len(src)
    while i < n:
        c = src[i]
        if src.startswith("/*", i):
            j = src.find("*/", i + 2)
            end = n if j < 0 else j + 2
            out.append(" " + "\n" * src.count("\n", i, end))  # lines keep their numbers
            i = end
        elif src.startswith("//", i):
            j = src.find("\n", i)
            i = n if j < 0 else j
        elif c in "\"'":
            j = i + 1
            while j < n and src[j] != c:
                j += 2 if src[j] == "\\" else 1
            out.append(src[i:j + 1])
            i = j + 1
        else:
            out.append(c)
            i += 1
    return "".join(out)


def call_args(src, start):
    """The top-level arguments of the call whose "(" is at start."""
    args, depth, i, cur = [], 0, start, []
    while i < len(src):
        c = src[i]
        if c in "\"'":
            j = i + 1
            while src[j] != c:
                j += 2 if src[j] == "\\" else 1
            cur.append(src[i:j + 1])
            i = j + 1
            continue
        if c == "(":
            depth += 1
            if depth == 1:
                i += 1
                continue
        elif c == ")":
            depth -= 1
            if depth == 0:
                args.append("".join(cur).strip())
                return args
        elif c == "," and depth == 1:
            args.append("".join(cur).strip())
            cur = []
            i += 1
            continue
        cur.append(c)
        i += 1
    return args


def literals(expr):
    return re.findall(r'"((?:[^"\\]|\\.)*)"', expr)


def function_returns(src, name):
    """The string literals a function of this file returns."""
    m = re.search(r"\b%s\s*\([^;{]*\)\s*\{" % re.escape(name), src)
    if not m:
        return None
    depth, i = 1, m.end()
    while depth and i < len(src):
        depth += {"{": 1, "}": -1}.get(src[i], 0)
        i += 1
    return re.findall(r'return\s+"([a-z_]+)"\s*;', src[m.end():i])


sent = {}        # code -> ["file:line", ...]
statuses = {}    # code -> {HTTP statuses given as literals}
unresolved = []
for f in SOURCES:
    src = strip_comments(open(f).read())
    for m in re.finditer(r"\brd_http_respond_error\s*\(", src):
        line = src.count("\n", 0, m.start()) + 1
        before = src[src.rfind("\n", 0, m.start()) + 1:m.start()]
        if re.search(r"\b(void|static)\b", before):
            continue  # the definition or the declaration
        a = call_args(src, m.end() - 1)
        if len(a) < 4:
            unresolved.append("%s:%d (%d arguments)" % (f, line, len(a)))
            continue
        status, code = a[1], a[2]
        got = [c for c in literals(code)]
        if not got:
            fm = re.fullmatch(r"(\w+)\s*\(.*\)", code, re.S)
            got = function_returns(src, fm.group(1)) if fm else None
            if not got:
                unresolved.append("%s:%d %s" % (f, line, code))
                continue
        for c in got:
            sent.setdefault(c, []).append("%s:%d" % (f, line))
            if re.fullmatch(r"\d+", status) and len(got) == 1:
                statuses.setdefault(c, set()).add(int(status))
    # errors written by hand (stream text messages): \"code\":\"NAME\"
    for m in re.finditer(r'\\"code\\":\\"([a-z_]+)\\"', src):
        sent.setdefault(m.group(1), []).append("%s:%d" % (f, src.count("\n", 0, m.start()) + 1))

check("codes_sources_parsed", not unresolved and len(sent) >= 10
      and all(CODE.match(c) for c in sent), (unresolved, sorted(sent)))

# the table of PROTOCOL.md's "Errors" section: | `code` | 400 / 413 | when |
doc = open("protocol/PROTOCOL.md").read()
sec = doc[doc.index("\n## Errors"):]
sec = sec[:sec.index("\n## ", 1)]
table = {m.group(1): {int(x) for x in re.findall(r"\d{3}", m.group(2))}
         for m in re.finditer(r"^\| `([a-z_]+)` \| ([0-9 /]+) \|", sec, re.M)}
schema = json.load(open("protocol/schemas/error.json"))["properties"]["code"]["enum"]

check("codes_sent_are_in_schema", set(sent) <= set(schema),
      {c: sent[c] for c in sorted(set(sent) - set(schema))})
check("codes_sent_are_documented", set(sent) <= set(table),
      {c: sent[c] for c in sorted(set(sent) - set(table))})
check("codes_schema_is_protocol_table", set(schema) == set(table) and len(schema) == len(set(schema)),
      (sorted(set(schema) ^ set(table))))
check("codes_documented_are_sent", set(table) <= set(sent), sorted(set(table) - set(sent)))
wrong = {c: (sorted(st), sorted(table.get(c, ()))) for c, st in statuses.items()
         if table.get(c) is not None and not st <= table[c]}
check("codes_http_status_as_documented", not wrong, wrong)
summary()
