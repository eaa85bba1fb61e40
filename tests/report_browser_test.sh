#!/usr/bin/env bash
# report.html (notebooks-data/report.py) of a compare, a reproduction, a controller comparison and a sweep, opened in
# headless Chromium.
#
#   bash tests/report_browser_test.sh TUNEBENCH ARTEFACT_DIR
#
# Makes a small compare (two problems), a reproduction, a compare-controllers and a tiny sweep in a temporary folder,
# runs /usr/bin/python3 -I notebooks-data/report.py on each, and checks every report.html:
#   - statically: no resource outside the page (no <link>, <iframe>, <object>, <embed>, no src
#     or href other than an <a> link, '#id' or a data:image/ URI, no url() or @import to
#     anything outside it), no duplicate element ids, every '#id' link has its target;
#   - in Chromium (--dump-dom, with a NetLog and every host name unresolvable): no console
#     message or uncaught error (the page's own error flag is not set either), no network
#     request from the page, and in the rendered DOM one <figure> per figure of the folder (each
#     stem with a .svg, .png or .pdf), an inline <svg> for every .svg file, one <table class=md>
#     per Markdown table of SUMMARY.md / REPORT.md / COMPARISON.md (a sweep: its runs.csv and *_summary.csv as
#     tables and a row per run of study_runs.csv);
#   - a screenshot of each page (1280 × 2400) is kept as ARTEFACT_DIR/<kind>.png.
# Also: report.py refuses a symbolic link planted at report.html (pointing at a file or at
# nothing) and writes nothing through it; a folder with a truncated SVG, an SVG carrying a
# script, an on* handler and external references, and a symbolic link as a figure gets a report
# that names the unusable files, shows the PNG instead and carries none of the hostile parts;
# a folder that is not a study folder is refused (exit 2). Negative controls prove the checks
# are real: a copy of a report with an injected script error, and one with an external image,
# must each be caught.
# Exit 77 (skipped) without chromium / chromium-browser or without matplotlib in
# /usr/bin/python3.
set -u

TUNEBENCH=${1:?usage: report_browser_test.sh TUNEBENCH ARTEFACT_DIR}
ARTEFACTS=${2:?usage: report_browser_test.sh TUNEBENCH ARTEFACT_DIR}
HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
ROOT=$(cd "$HERE/.." && pwd)
REPORT_PY=$ROOT/notebooks-data/report.py
PY=/usr/bin/python3

skip() { echo "report_browser: SKIPPED: $*"; exit 77; }
failures=0
fail() { echo "report_browser: FAIL: $*" >&2; failures=$((failures + 1)); }
die() { echo "report_browser: FAIL: $*" >&2; exit 1; }
step() { echo "report_browser: $* ($((SECONDS - START)) s)"; }
START=$SECONDS

CHROME=$(command -v chromium || command -v chromium-browser || true)
[ -n "$CHROME" ] || skip "no chromium or chromium-browser on PATH"
[ -x "$PY" ] && "$PY" -c "import matplotlib, pandas" 2>/dev/null ||
    skip "$PY lacks matplotlib or pandas (apt-get install python3-matplotlib python3-pandas)"
[ -x "$TUNEBENCH" ] || die "no tunebench program at $TUNEBENCH"
[ -f "$REPORT_PY" ] || die "no $REPORT_PY"
TUNEBENCH=$(cd "$(dirname "$TUNEBENCH")" && pwd)/$(basename "$TUNEBENCH")
mkdir -p "$ARTEFACTS" || die "cannot create $ARTEFACTS"
ARTEFACTS=$(cd "$ARTEFACTS" && pwd)

T=$(mktemp -d "${TMPDIR:-/tmp}/report_browser.XXXXXX") || die "mktemp failed"
trap 'rm -rf "$T"' EXIT
export TUNEBENCH_FIGURE_WORKERS=2 MPLCONFIGDIR=$T/mpl

# ------------------------------------------------------------------------------ the checker
cat > "$T/check.py" <<'PYEOF'
"""Checks of a report.html and of Chromium's view of it (see report_browser_test.sh)."""
import html.parser
import json
import os
import re
import sys

SEPARATOR = re.compile(r"^\s*\|?\s*:?-+:?\s*(\|\s*:?-+:?\s*)+\|?\s*$")


class Doc(html.parser.HTMLParser):
    """Tags with their attributes and a stack, enough to count and check the page."""

    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.tags = []  # (tag, attrs dict, ancestors tuple)
        self.stack = []
        self.table_classes = []  # the class of each open <table>
        self.row_tables = []  # per <tr> in a <tbody>: its table's class
        self.style_text = []
        self.in_style = False

    VOID = {"meta", "link", "img", "br", "hr", "input", "source", "wbr", "area", "base", "col",
            "embed", "param", "track"}

    def handle_starttag(self, tag, attrs):
        self.tags.append((tag, dict(attrs), tuple(self.stack)))
        if tag == "table":
            self.table_classes.append(dict(attrs).get("class") or "")
        if tag == "tr" and "tbody" in self.stack and self.table_classes:
            self.row_tables.append(self.table_classes[-1])
        if tag == "style":
            self.in_style = True
        if tag not in self.VOID:
            self.stack.append(tag)

    def handle_startendtag(self, tag, attrs):
        self.tags.append((tag, dict(attrs), tuple(self.stack)))

    def handle_endtag(self, tag):
        if tag == "table" and self.table_classes:
            self.table_classes.pop()
        if tag == "style":
            self.in_style = False
        if tag in self.stack:
            while self.stack and self.stack.pop() != tag:
                pass

    def handle_data(self, data):
        if self.in_style:
            self.style_text.append(data)


def parse(path):
    d = Doc()
    with open(path, encoding="utf-8") as f:
        d.feed(f.read())
    return d


def external_refs(d):
    """Everything in the page that would load something from outside it."""
    bad = []
    url = re.compile(r"url\(\s*['\"]?\s*([^)'\"\s]*)", re.I)
    for tag, attrs, _ in d.tags:
        if tag in ("link", "iframe", "object", "embed", "frame", "base", "audio", "video",
                   "source", "track"):
            bad.append(f"<{tag}>")
        for key, value in attrs.items():
            value = (value or "").strip()
            if key in ("src", "href", "xlink:href", "srcset", "poster", "data", "action",
                       "formaction", "background"):
                if tag == "a" and key in ("href", "xlink:href"):
                    continue  # a link is followed only when clicked
                if not (value.startswith("#") or value.lower().startswith("data:image/")):
                    bad.append(f"<{tag} {key}={value[:60]!r}>")
            if key.startswith("on"):
                bad.append(f"<{tag} {key}>")
            for m in url.finditer(value):
                if not m.group(1).startswith("#"):
                    bad.append(f"<{tag} {key}: url({m.group(1)[:60]})>")
    css = "".join(d.style_text)
    if "@import" in css.lower():
        bad.append("@import in a stylesheet")
    for m in url.finditer(css):
        if not m.group(1).startswith("#") and not m.group(1).lower().startswith("data:"):
            bad.append(f"url({m.group(1)[:60]}) in a stylesheet")
    return bad


def static(path):
    d = parse(path)
    problems = [f"external resource {b}" for b in external_refs(d)]
    ids = {}
    for tag, attrs, _ in d.tags:
        if "id" in attrs:
            ids[attrs["id"]] = ids.get(attrs["id"], 0) + 1
    problems += [f"id {i!r} used {n} times" for i, n in ids.items() if n > 1]
    for tag, attrs, _ in d.tags:
        for key in ("href", "xlink:href"):
            v = attrs.get(key) or ""
            if v.startswith("#") and len(v) > 1 and v[1:] not in ids:
                problems.append(f"<{tag} {key}={v!r}> has no target")
    with open(path, encoding="utf-8") as f:
        text = f.read()
    if re.search(r"(?i)(src|href)\s*=\s*['\"]?\s*(https?:)?//", text.replace('<a href="http', "")):
        problems.append("an http(s):// or //host reference in an attribute")
    return problems


def markdown_tables(text):
    lines, n, fence = text.split("\n"), 0, False
    for i, line in enumerate(lines):
        if line.strip().startswith(("```", "~~~")):
            fence = not fence
        elif not fence and "|" in line and i + 1 < len(lines) and SEPARATOR.match(lines[i + 1]):
            n += 1
    return n


def dom(dom_path, folder, kind):
    """Counts in the DOM Chromium rendered against what the folder holds."""
    d = parse(dom_path)
    problems = []
    root = [a for t, a, _ in d.tags if t == "html"]
    if root and root[0].get("data-script-errors"):
        problems.append("the page flagged a script error (data-script-errors)")
    names = [n for n in os.listdir(folder) if not n.startswith(".")]
    stems = {n.rsplit(".", 1)[0] for n in names if n.rsplit(".", 1)[-1] in ("svg", "png", "pdf")
             and "." in n}
    svgs = {n[:-4] for n in names if n.endswith(".svg")}
    figures = [a for t, a, _ in d.tags if t == "figure" and "figure" in (a.get("class") or "").split()]
    shown = {a.get("data-figure") for a in figures}
    if len(figures) != len(stems) or shown != stems:
        problems.append(f"{len(figures)} figures on the page ({sorted(shown)}), the folder holds "
                        f"{len(stems)} ({sorted(stems)})")
    inline_svg = {}
    for t, a, anc in d.tags:
        if t == "svg" and "figure" in anc:
            inline_svg[a.get("id")] = a
    svg_figures = [a for a in figures if a.get("data-format") == "svg"]
    if {a.get("data-figure") for a in svg_figures} != svgs:
        problems.append(f"inline SVG figures {sorted(a.get('data-figure') for a in svg_figures)}, "
                        f".svg files {sorted(svgs)}")
    if len(inline_svg) != len(svgs):
        problems.append(f"{len(inline_svg)} <svg> elements inside figures, {len(svgs)} .svg files")
    for a in figures:
        if a.get("data-format") == "none":
            problems.append(f"figure {a.get('data-figure')} shows neither SVG nor PNG")
    imgs = [a for t, a, anc in d.tags if t == "img" and "figure" in anc]
    if len(imgs) != len([a for a in figures if a.get("data-format") == "png"]):
        problems.append("PNG figures and <img> elements differ in number")
    tables = [a for t, a, _ in d.tags if t == "table"]
    md = [a for a in tables if "md" in (a.get("class") or "").split()]
    want = 0
    for name in ("SUMMARY.md", "REPORT.md", "COMPARISON.md"):
        if name in names:
            with open(os.path.join(folder, name), encoding="utf-8") as f:
                want += markdown_tables(f.read())
    if len(md) != want:
        problems.append(f"{len(md)} Markdown tables on the page, {want} in the folder's Markdown")
    if kind == "sweep":
        csv_tables = sorted(a.get("data-source") for a in tables if "csv" in (a.get("class") or "").split())
        want_csv = sorted(n for n in names if n == "runs.csv" or n.endswith("_summary.csv"))
        if csv_tables != want_csv:
            problems.append(f"CSV tables {csv_tables}, expected {want_csv}")
        with open(os.path.join(folder, "study_runs.csv"), encoding="utf-8") as f:
            runs = len(f.read().strip().split("\n")) - 1
        run_rows = sum(1 for c in d.row_tables if "runs" in c.split())
        if run_rows != runs:
            problems.append(f"{run_rows} rows in the runs table, {runs} runs in study_runs.csv")
    if kind == "compare" and not any("runs" in (a.get("class") or "").split() for a in tables):
        problems.append("no runs table")
    for section in ("Versions",):
        if not any(t == "h2" and a.get("id", "").startswith(section.lower()) for t, a, _ in d.tags):
            problems.append(f"no {section} section")
    if not any(t == "nav" for t, a, _ in d.tags):
        problems.append("no table of contents")
    print(f"  {len(figures)} figures ({len(svg_figures)} inline SVG), {len(md)} Markdown tables, "
          f"{len(tables)} tables in all")
    return problems


def net(path):
    """Requests the page made (the NetLog's URL requests started in the file:// page's
    network isolation key); Chromium's own background requests are not the page's."""
    with open(path, encoding="utf-8") as f:
        text = f.read()
    try:
        log = json.loads(text)
    except ValueError:  # Chromium killed before closing the log: close it
        log = json.loads(text.rstrip().rstrip(",") + "]}")
    types = {v: k for k, v in log["constants"]["logEventTypes"].items()}
    urls = set()
    for e in log.get("events", []):
        p = e.get("params") or {}
        if types.get(e.get("type")) == "URL_REQUEST_START_JOB" and "url" in p:
            if str(p.get("network_isolation_key", "")).startswith("file://") \
                    and not p["url"].startswith(("file:", "data:")):
                urls.add(p["url"])
    return [f"the page requested {u}" for u in sorted(urls)]


def main():
    what = sys.argv[1]
    if what == "static":
        problems = static(sys.argv[2])
    elif what == "dom":
        problems = dom(sys.argv[2], sys.argv[3], sys.argv[4])
    elif what == "net":
        problems = net(sys.argv[2])
    else:
        sys.exit(f"unknown check {what}")
    for p in problems:
        print(f"  {p}")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
PYEOF

# ------------------------------------------------------------------------------ Chromium
CHROME_FLAGS=(--headless --no-sandbox --disable-gpu --no-first-run --disable-extensions
              --disable-background-networking --disable-component-update --disable-sync
              --disable-default-apps --mute-audio "--host-resolver-rules=MAP * ~NOTFOUND"
              --enable-logging=stderr --v=0)

# browse NAME FILE [SCREENSHOT]: renders FILE into $T/browser/NAME.{dom,err,net.json} (and a
# 1280 × 2400 screenshot); returns non-zero (having said why) on console messages, uncaught
# errors or network requests of the page.
browse() {
    local name=$1 file=$2 out=$T/browser/$1 rc=0 shot=()
    [ $# -ge 3 ] && shot=(--hide-scrollbars "--screenshot=$3" --window-size=1280,2400)
    mkdir -p "$T/browser"
    timeout 45 "$CHROME" "${CHROME_FLAGS[@]}" --user-data-dir="$T/profile" "${shot[@]}" \
        --log-net-log="$out.net.json" --dump-dom "file://$file" > "$out.dom" 2> "$out.err"
    rc=$?
    [ $rc -eq 0 ] || { echo "  chromium exited with $rc (stderr in $out.err)"; tail -5 "$out.err"; return 1; }
    [ -s "$out.dom" ] || { echo "  chromium dumped no DOM"; return 1; }
    if [ $# -ge 3 ]; then
        head -c 8 "$3" 2>/dev/null | od -An -tx1 | grep -q '89 50 4e 47' ||
            { echo "  no screenshot $3"; return 1; }
    fi
    rc=0
    if grep -E ':CONSOLE[:(]|Uncaught' "$out.err" > "$out.console"; then
        echo "  console messages:"; sed 's/^/    /' "$out.console" | cut -c1-300; rc=1
    fi
    if grep -q 'data-script-errors=' "$out.dom"; then
        echo "  the page flagged a script error"; rc=1
    fi
    "$PY" "$T/check.py" net "$out.net.json" || rc=1
    return $rc
}

report() {  # report FOLDER: runs report.py on it the way the study commands do
    local out
    out=$(cd "$ROOT" && "$PY" -I "$REPORT_PY" "$1" 2> "$T/report.err") ||
        { fail "report.py $1 exited with $?: $(cat "$T/report.err")"; return 1; }
    [ "$out" = "report: $1/report.html" ] || { fail "report.py printed '$out'"; return 1; }
    [ -f "$1/report.html" ] && [ ! -L "$1/report.html" ] || { fail "no $1/report.html"; return 1; }
}

check_report() {  # check_report KIND FOLDER
    local kind=$1 dir=$2
    report "$dir" || return
    "$PY" "$T/check.py" static "$dir/report.html" || fail "$kind: report.html refers outside itself"
    browse "$kind" "$dir/report.html" "$ARTEFACTS/$kind.png" || fail "$kind: errors in Chromium"
    "$PY" "$T/check.py" dom "$T/browser/$kind.dom" "$dir" "$kind" ||
        fail "$kind: the rendered page misses figures or tables"
    step "$kind: report.html $(du -k "$dir/report.html" | cut -f1) KB checked, screenshot $ARTEFACTS/$kind.png"
}

# ------------------------------------------------------------------------------ the studies
step "tunebench compare"
"$TUNEBENCH" compare --tuners random,nlopt-ln_bobyqa,bo --budget 20 --repetitions 2 \
    --problems paper,arc --instances 1 --out "$T/compare" > "$T/compare.log" 2>&1 ||
    { tail -20 "$T/compare.log"; die "tunebench compare failed"; }
check_report compare "$T/compare"

step "tunebench sweep"
cat > "$T/tiny.toml" <<'EOF'
# Three IFT runs of three iterations each: a sweep over the step size a.
name = "tiny"

[config.tuner]
kind = "ift"
max_iterations = 3
budget = 7

[[axes]]
key = "tuner.ift.step_a"
values = [0.3, 1.0, 3.0]
EOF
( "$TUNEBENCH" sweep "$T/tiny.toml" --out "$T/sweep" && "$TUNEBENCH" merge "$T/sweep" ) \
    > "$T/sweep.log" 2>&1 || { tail -20 "$T/sweep.log"; die "tunebench sweep or merge failed"; }
if ! ls "$T/sweep"/*.png > /dev/null 2>&1; then  # the sweep's figure, if the sweep drew none
    (cd "$ROOT" && "$PY" notebooks-data/plot_sweeps.py tiny "$T/sweep") >> "$T/sweep.log" 2>&1 ||
        { tail -20 "$T/sweep.log"; die "plot_sweeps.py failed"; }
fi
check_report sweep "$T/sweep"

step "tunebench reproduce (a 12-point landscape grid; the figures take most of the time)"
"$TUNEBENCH" reproduce --out "$T/reproduce" --truth-dir "$T/truth" --grid 12 \
    > "$T/reproduce.log" 2>&1 || { tail -20 "$T/reproduce.log"; die "tunebench reproduce failed"; }
check_report reproduce "$T/reproduce"

step "tunebench compare-controllers (Figs. 7–9 at given gains; it writes its report.html itself)"
"$TUNEBENCH" compare-controllers --kp 40.32 --kd 1.2 --out "$T/controllers" \
    > "$T/controllers.log" 2>&1 || { tail -20 "$T/controllers.log"; die "tunebench compare-controllers failed"; }
grep -q "^report: .*controllers/report.html" "$T/controllers.log" ||
    fail "compare-controllers did not name its report.html"
check_report controllers "$T/controllers"

# ------------------------------------------------------------------------------ negative controls
# The checks must catch what they look for: a script error and an external resource.
mkdir -p "$T/neg"
sed 's|</body>|<script>window.notDefinedAnywhere.call()</script></body>|' \
    "$T/compare/report.html" > "$T/neg/script-error.html"
if browse neg-script "$T/neg/script-error.html" > "$T/neg/script.out"; then
    fail "an injected script error went unnoticed"
else
    grep -q 'Uncaught' "$T/neg/script.out" || fail "the injected script error was not reported as Uncaught"
fi
sed 's|</body>|<img src="http://report-test.invalid/pixel.png"></body>|' \
    "$T/compare/report.html" > "$T/neg/external.html"
"$PY" "$T/check.py" static "$T/neg/external.html" > /dev/null &&
    fail "the static check missed an external image"
browse neg-net "$T/neg/external.html" > "$T/neg/net.out" &&
    fail "the NetLog check missed the page's request of an external image"
grep -q 'report-test.invalid' "$T/neg/net.out" || fail "the NetLog check did not name the external image"
step "negative controls: an injected script error and an external image are caught"

# ------------------------------------------------------------------------------ symbolic links
dir=$T/compare
echo precious > "$T/precious"
rm -f "$dir/report.html"
ln -s "$T/precious" "$dir/report.html"
if (cd "$ROOT" && "$PY" -I "$REPORT_PY" "$dir") > /dev/null 2> "$T/link.err"; then
    fail "report.py wrote through a symbolic link at report.html"
fi
grep -qi 'symbolic link' "$T/link.err" || fail "report.py did not say why it refused: $(cat "$T/link.err")"
[ "$(cat "$T/precious")" = precious ] || fail "the symbolic link's target was changed"
[ -L "$dir/report.html" ] || fail "the planted symbolic link was replaced"
rm -f "$dir/report.html"
ln -s "$T/nowhere.html" "$dir/report.html"
(cd "$ROOT" && "$PY" -I "$REPORT_PY" "$dir") > /dev/null 2>&1 &&
    fail "report.py wrote through a dangling symbolic link at report.html"
[ -e "$T/nowhere.html" ] && fail "report.py created the dangling link's target"
rm -f "$dir/report.html"
ls -a "$dir" | grep -q '^\.report-' && fail "report.py left a temporary file in $dir"
step "report.html: planted symbolic links refused"

# ------------------------------------------------------------------------------ damaged files
dmg=$T/damaged
cp -r "$T/compare" "$dmg"
if [ -f "$dmg/convergence.svg" ] && [ -f "$dmg/ecdf.svg" ]; then
    head -c 2000 "$T/compare/convergence.svg" > "$dmg/convergence.svg"  # truncated
    "$PY" - "$dmg/ecdf.svg" <<'EOF'
import sys
path = sys.argv[1]
text = open(path, encoding="utf-8").read()
hostile = ('<script>document.title="pwned"</script>'
           '<rect width="5" height="5" onclick="alert(1)" fill="url(https://evil.invalid/#x)"/>'
           '<image href="https://evil.invalid/a.png" width="5" height="5"/>'
           '<use xlink:href="https://evil.invalid/b.svg#c"/>'
           '<a xlink:href="javascript:alert(2)"><rect width="5" height="5"/></a>'
           '<set attributeName="href" to="javascript:alert(3)"/>'
           '<g style="fill:url(https://evil.invalid/p)" xml:base="https://evil.invalid/"/>'
           '<foreignObject><div xmlns="http://www.w3.org/1999/xhtml">hi</div></foreignObject>'
           '<style>@import url(https://evil.invalid/a.css);</style>')
i = text.index(">", text.index("<svg")) + 1
open(path, "w", encoding="utf-8").write(text[:i] + hostile + text[i:])
EOF
    ln -s /etc/hostname "$dmg/linked.svg"
    printf '%s\n' '<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaaaaaaaa">' \
        '<!ENTITY b "&a;&a;&a;&a;&a;&a;&a;&a;&a;&a;">]>' \
        '<svg xmlns="http://www.w3.org/2000/svg"><text>&b;</text></svg>' > "$dmg/entities.svg"
    report "$dmg"
    out=$dmg/report.html
    grep -q 'convergence.svg</code>: not well-formed XML' "$out" ||
        fail "the truncated convergence.svg is not named as unusable"
    grep -q 'linked.svg</code>: a symbolic link' "$out" || fail "the symbolic link linked.svg is not named"
    grep -q 'entities.svg</code>: declares XML entities' "$out" || fail "entities.svg is not refused"
    grep -q 'data-figure="convergence" data-format="png"' "$out" ||
        fail "the truncated SVG's figure does not fall back to its PNG"
    grep -q 'data-figure="ecdf" data-format="svg"' "$out" || fail "the cleaned ecdf.svg is not inline"
    grep -Eq 'pwned|onclick=|evil\.invalid|javascript:|<foreignObject|<set |@import|aaaaaaaaaa' "$out" &&
        fail "hostile parts of ecdf.svg reached the report"
    "$PY" "$T/check.py" static "$out" || fail "damaged: report.html refers outside itself"
    browse damaged "$out" || fail "damaged: errors in Chromium"
    step "damaged files: named, PNG shown instead, hostile parts removed"
else
    echo "report_browser: no .svg figures in the compare folder (plotting.py draws none yet): damaged-SVG checks skipped"
fi

mkdir -p "$T/empty"
(cd "$ROOT" && "$PY" -I "$REPORT_PY" "$T/empty") > /dev/null 2> "$T/empty.err"
rc=$?
[ $rc -eq 2 ] || fail "report.py on a folder that is not a study folder exited with $rc, not 2"
grep -q 'not a study folder' "$T/empty.err" || fail "report.py did not say the folder is not a study folder"
[ -e "$T/empty/report.html" ] && fail "report.py wrote a report into a folder that is not a study folder"

step "done: $failures failure(s)"
[ $failures -eq 0 ] || exit 1
exit 0
