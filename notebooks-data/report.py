#!/usr/bin/python3
"""report.html of a tunebench study folder: one self-contained page to read or print.

    /usr/bin/python3 -I notebooks-data/report.py FOLDER

FOLDER is the output folder of `tunebench compare` (SUMMARY.md), `tunebench reproduce`
(REPORT.md), `tunebench compare-controllers` (COMPARISON.md) or `tunebench sweep`
(study_runs.csv and runs/, merged or not). The page holds every table and paragraph of
SUMMARY.md / REPORT.md / COMPARISON.md (or, for a sweep, its merged runs.csv and
*_summary.csv), every figure inline as SVG (the PNG as a data: URI when a figure has no usable
SVG) with its caption, the set-up (config.toml, the seeds, the manifest's settings), the versions
(manifest.json: tunebench, the build and its dependencies), the run ids and the folder's files,
with a table of contents. No network: no external scripts, styles, fonts or images.

Every file is untrusted: read without following symbolic links, size-limited before it is read,
an SVG parsed as XML and cleaned (no <script>, no on* attributes, no reference outside the figure
or to anything but a data:image/ URI; ids prefixed per figure so two figures never clash). A
file that cannot be used is named on the page (and on stderr) instead of stopping the report.

Writes FOLDER/report.html atomically (a temporary file in FOLDER renamed over it; a symbolic
link or other non-regular file at report.html is refused, never written through) and prints
`report: FOLDER/report.html`. Exit 0 on success, 1 when report.html cannot be written, 2 when
FOLDER is not a study folder this script knows (or cannot be read). Only the standard library.
"""
import base64
import csv
import errno
import html
import io
import json
import os
import re
import secrets
import stat
import sys
import xml.etree.ElementTree as ET

REPORT = "report.html"

# Size limits, checked on the open file before reading it.
LIMIT_SVG = 20 << 20
LIMIT_PNG = 20 << 20
LIMIT_MARKDOWN = 8 << 20
LIMIT_TEXT = 4 << 20  # config.toml, manifest.json, .figures.json
LIMIT_CSV = 16 << 20
MAX_TABLE_ROWS = 1000  # rows of a CSV table shown (all are in the file)
MAX_RUN_MANIFESTS = 2000  # a sweep's run manifests read for the runs table
MAX_FILES_LISTED = 400

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_NS = "http://www.w3.org/1999/xlink"
XML_NS = "http://www.w3.org/XML/1998/namespace"

esc = html.escape


class Unusable(Exception):
    """A file that exists but cannot be used (link, not regular, too large, damaged)."""


# ------------------------------------------------------------------------------- the folder

class Folder:
    """The study folder, read through a directory descriptor, never following a symbolic link
    inside it. Files that exist but cannot be used are collected in `problems`."""

    def __init__(self, path):
        self.path = path
        self.fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
        self.problems = []  # (name, reason)
        self._noted = set()

    def note(self, name, reason):
        if name not in self._noted:
            self._noted.add(name)
            self.problems.append((name, reason))
            print(f"report.py: {os.path.join(self.path, name)}: {reason}; not used", file=sys.stderr)

    def _open_dir(self, parts):
        fd = self.fd
        opened = []
        try:
            for part in parts:
                fd = os.open(part, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=fd)
                opened.append(fd)
        except BaseException:
            for d in opened:
                os.close(d)
            raise
        return fd, opened

    def lstat(self, rel):
        """os.lstat of rel inside the folder (None when absent), without following links."""
        parts = rel.split("/")
        try:
            fd, opened = self._open_dir(parts[:-1])
        except OSError:
            return None
        try:
            return os.stat(parts[-1], dir_fd=fd, follow_symlinks=False)
        except OSError:
            return None
        finally:
            for d in opened:
                os.close(d)

    def exists(self, rel):
        return self.lstat(rel) is not None

    def is_dir(self, rel):
        st = self.lstat(rel)
        return st is not None and stat.S_ISDIR(st.st_mode)

    def listdir(self, rel=""):
        parts = [p for p in rel.split("/") if p]
        try:
            fd, opened = self._open_dir(parts)
        except OSError:
            return []
        try:
            return sorted(os.listdir(fd))
        except OSError:
            return []
        finally:
            for d in opened:
                os.close(d)

    def read(self, rel, limit, quiet_missing=True):
        """The bytes of rel, or None when it is absent; raises Unusable (after noting it) when it
        is a link, not a regular file, larger than limit or unreadable."""
        parts = rel.split("/")
        try:
            dfd, opened = self._open_dir(parts[:-1])
        except FileNotFoundError:
            return None
        except OSError as e:
            self.note(rel, _os_reason(e, "a folder on its path"))
            raise Unusable(rel) from None
        try:
            try:
                fd = os.open(parts[-1], os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_NOCTTY,
                             dir_fd=dfd)
            except FileNotFoundError:
                if not quiet_missing:
                    self.note(rel, "missing")
                return None
            except OSError as e:
                self.note(rel, _os_reason(e))
                raise Unusable(rel) from None
            try:
                st = os.fstat(fd)
                if not stat.S_ISREG(st.st_mode):
                    self.note(rel, "not a regular file")
                    raise Unusable(rel)
                if st.st_size > limit:
                    self.note(rel, f"{st.st_size} bytes, more than the limit of {limit}")
                    raise Unusable(rel)
                chunks, total = [], 0
                while True:
                    chunk = os.read(fd, 1 << 20)
                    if not chunk:
                        break
                    total += len(chunk)
                    if total > limit:
                        self.note(rel, f"grew past the limit of {limit} bytes while read")
                        raise Unusable(rel)
                    chunks.append(chunk)
                return b"".join(chunks)
            except OSError as e:
                self.note(rel, _os_reason(e))
                raise Unusable(rel) from None
            finally:
                os.close(fd)
        finally:
            for d in opened:
                os.close(d)

    def text(self, rel, limit=LIMIT_TEXT):
        """read() decoded as UTF-8; None when absent or unusable (noted)."""
        try:
            data = self.read(rel, limit)
        except Unusable:
            return None
        if data is None:
            return None
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError as e:
            self.note(rel, f"not UTF-8 text ({e.reason} at byte {e.start})")
            return None

    def json(self, rel):
        text = self.text(rel)
        if text is None:
            return None
        try:
            return json.loads(text)
        except ValueError as e:
            self.note(rel, f"not valid JSON ({e})")
            return None


def _os_reason(e, what="it"):
    if e.errno == errno.ELOOP:
        return "a symbolic link (not followed)" if what == "it" else f"{what} is a symbolic link (not followed)"
    if e.errno == errno.ENOTDIR:
        return f"{what} is not a folder"
    return f"cannot be read ({e.strerror})"


# ----------------------------------------------------------------------------- HTML helpers

class Ids:
    """Unique element ids for anchors."""

    def __init__(self):
        self.used = set()

    def make(self, text, prefix=""):
        slug = re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")[:60] or "section"
        slug = prefix + slug
        candidate, n = slug, 2
        while candidate in self.used:
            candidate, n = f"{slug}-{n}", n + 1
        self.used.add(candidate)
        return candidate


_NUMBER = re.compile(r"^[−+-]?(\d[\d  ]*)?(\.\d+)?([eE][−+-]?\d+)?( ?%)?$|^[−+-]?∞$")


def is_number(text):
    t = text.strip()
    return bool(t) and any(c.isdigit() or c == "∞" for c in t) and _NUMBER.match(t) is not None


def cell_class(text):
    return ' class="num"' if is_number(text) else ""


def column_classes(rows, ncols):
    """Per column: "num" (right-aligned) when every non-empty cell is a number."""
    classes = []
    for j in range(ncols):
        cells = [r[j].strip() for r in rows if j < len(r) and r[j].strip()]
        classes.append("num" if cells and all(is_number(c) for c in cells) else "")
    return classes


def td(text_html, raw, column_class):
    """A table cell: numbers right-aligned, short cells without spaces kept on one line."""
    if column_class:
        cls = f' class="{column_class}"'
    elif raw and len(raw) <= 32 and not any(c.isspace() for c in raw.strip()):
        cls = ' class="nw"'
    else:
        cls = ""
    return f"<td{cls}>{text_html}</td>"


def safe_href(url):
    """A link target that is safe on a local page: an anchor, a relative path in the folder or
    an http(s) page (a link, not a resource the page loads); None otherwise."""
    url = url.strip()
    if not url or any(ord(c) < 32 for c in url):
        return None
    if url.startswith("#"):
        return url
    low = url.lower()
    if low.startswith(("http://", "https://")):
        return url
    if ":" in url.split("/", 1)[0] or url.startswith("//") or url.startswith("\\"):
        return None  # another scheme (javascript:, data:, file:, ...)
    return url


def fmt_value(text):
    """A CSV value for display: floats to 6 significant digits."""
    t = text.strip()
    if re.fullmatch(r"[-+]?\d+\.\d{7,}([eE][-+]?\d+)?|[-+]?\d\.?\d*[eE][-+]?\d+", t):
        try:
            return f"{float(t):.6g}"
        except ValueError:
            pass
    return text


# --------------------------------------------------------------------------- Markdown subset

class Markdown:
    """Headings, paragraphs, lists (nested by indentation), tables, fenced code, block quotes,
    code spans, links, images (figures of the folder) and emphasis; everything else is text.
    All text is escaped."""

    def __init__(self, page):
        self.page = page

    # inline ------------------------------------------------------------------------------
    _INLINE = re.compile(r"(`+)(.+?)\1|!\[([^\]]*)\]\(([^)\s]*)\)|\[([^\]]+)\]\(([^)\s]*)\)")

    def inline(self, text, links=True):
        out, pos = [], 0
        for m in self._INLINE.finditer(text):
            out.append(self._emphasis(text[pos:m.start()]))
            if m.group(1):
                out.append(f"<code>{esc(m.group(2).strip() if m.group(2).strip() else m.group(2))}</code>")
            elif m.group(4) is not None and m.group(3) is not None and m.group(0).startswith("!"):
                out.append(self.page.figure_link(m.group(3), m.group(4)))
            else:
                label = self.inline(m.group(5), links=False)
                href = safe_href(m.group(6)) if links else None
                out.append(f'<a href="{esc(href)}">{label}</a>' if href else label)
            pos = m.end()
        out.append(self._emphasis(text[pos:]))
        return "".join(out)

    @staticmethod
    def _emphasis(text):
        t = esc(text, quote=False)
        t = re.sub(r"\*\*(?=\S)(.+?)(?<=\S)\*\*", r"<strong>\1</strong>", t)
        t = re.sub(r"(?<![\w*])\*(?=[^\s*])(.+?)(?<=[^\s*])\*(?![\w*])", r"<em>\1</em>", t)
        t = re.sub(r"(?<![\w_])_(?=[^\s_])(.+?)(?<=[^\s_])_(?![\w_])", r"<em>\1</em>", t)
        return t

    # blocks ------------------------------------------------------------------------------
    _HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
    _SEPARATOR = re.compile(r"^\s*\|?\s*:?-{1,}:?\s*(\|\s*:?-{1,}:?\s*)*\|?\s*$")
    _ITEM = re.compile(r"^(\s*)([-*+]|\d{1,9}[.)])\s+(.*)$")
    _FENCE = re.compile(r"^\s*(```+|~~~+)(.*)$")
    _IMAGE_ONLY = re.compile(r"^\s*!\[([^\]]*)\]\(([^)\s]*)\)\s*$")

    def _starts_block(self, lines, i):
        line = lines[i]
        return (not line.strip() or self._HEADING.match(line) or self._FENCE.match(line)
                or self._ITEM.match(line) or line.lstrip().startswith(">")
                or self._is_table(lines, i))

    def _is_table(self, lines, i):
        return ("|" in lines[i] and i + 1 < len(lines) and "|" in lines[i + 1] + lines[i]
                and self._SEPARATOR.match(lines[i + 1]) is not None and "-" in lines[i + 1])

    @staticmethod
    def split_row(line):
        line = line.strip()
        if line.startswith("|"):
            line = line[1:]
        if line.endswith("|") and not line.endswith("\\|"):
            line = line[:-1]
        cells, cur, in_code, i = [], [], 0, 0
        while i < len(line):
            c = line[i]
            if c == "\\" and i + 1 < len(line) and line[i + 1] == "|":
                cur.append("|")
                i += 2
                continue
            if c == "`":
                in_code ^= 1
            if c == "|" and not in_code:
                cells.append("".join(cur).strip())
                cur = []
            else:
                cur.append(c)
            i += 1
        cells.append("".join(cur).strip())
        return cells

    def table(self, header, align, rows, source):
        wide = " wide" if len(header) >= 10 else ""
        out = [f'<div class="table-wrap"><table class="md{wide}" data-source="{esc(source)}"><thead><tr>']
        for j, cell in enumerate(header):
            a = f' style="text-align:{align[j]}"' if j < len(align) and align[j] else ""
            out.append(f"<th{a}>{self.inline(cell)}</th>")
        out.append("</tr></thead><tbody>")
        classes = column_classes(rows, len(header))
        for row in rows:
            out.append("<tr>")
            for j in range(len(header)):
                cell = row[j] if j < len(row) else ""
                if j < len(align) and align[j]:
                    out.append(f'<td style="text-align:{align[j]}">{self.inline(cell)}</td>')
                else:
                    out.append(td(self.inline(cell), cell, classes[j]))
            out.append("</tr>")
        out.append("</tbody></table></div>")
        return "".join(out)

    def render(self, text, source, skip_title=True):
        """HTML of the Markdown text; headings are registered with the page (for the contents)."""
        lines = text.replace("\r\n", "\n").replace("\r", "\n").split("\n")
        return self._blocks(lines, source, skip_title)

    def _blocks(self, lines, source, skip_title=False):
        out, i, n = [], 0, len(lines)
        while i < n:
            line = lines[i]
            if not line.strip():
                i += 1
                continue
            m = self._FENCE.match(line)
            if m:
                fence, body = m.group(1), []
                i += 1
                while i < n and not lines[i].strip().startswith(fence):
                    body.append(lines[i])
                    i += 1
                i += 1
                out.append(f"<pre><code>{esc(chr(10).join(body))}</code></pre>")
                continue
            m = self._HEADING.match(line)
            if m:
                level, title = len(m.group(1)), m.group(2)
                if level == 1 and skip_title and self.page.title is None:
                    self.page.title = title
                    skip_title = False
                else:
                    out.append(self.page.heading(min(level + (1 if level == 1 else 0), 6),
                                                 self.inline(title), plain=_plain(title)))
                i += 1
                continue
            if self._is_table(lines, i):
                header = self.split_row(line)
                align = []
                for cell in self.split_row(lines[i + 1]):
                    c = cell.strip()
                    align.append("center" if c.startswith(":") and c.endswith(":") else
                                 "right" if c.endswith(":") else "left" if c.startswith(":") else "")
                rows, i = [], i + 2
                while i < n and lines[i].strip() and "|" in lines[i]:
                    rows.append(self.split_row(lines[i]))
                    i += 1
                out.append(self.table(header, align, rows, source))
                continue
            if line.lstrip().startswith(">"):
                quoted = []
                while i < n and lines[i].lstrip().startswith(">"):
                    quoted.append(re.sub(r"^\s*>\s?", "", lines[i]))
                    i += 1
                out.append(f"<blockquote>{self._blocks(quoted, source)}</blockquote>")
                continue
            if self._ITEM.match(line):
                items, i = self._list_items(lines, i)
                out.append(self._list(items, source))
                continue
            m = self._IMAGE_ONLY.match(line)
            if m and (i + 1 >= n or not lines[i + 1].strip()):
                out.append(self.page.figure_block(m.group(1), m.group(2)))
                i += 1
                continue
            para = [line.strip()]
            i += 1
            while i < n and not self._starts_block(lines, i):
                para.append(lines[i].strip())
                i += 1
            out.append(f"<p>{self.inline(' '.join(para))}</p>")
        return "\n".join(out)

    def _list_items(self, lines, i):
        """[(indent, ordered, text)] of the list starting at lines[i], continuation lines joined."""
        items, n = [], len(lines)
        while i < n:
            line = lines[i]
            m = self._ITEM.match(line)
            if m:
                items.append([len(m.group(1).expandtabs(4)), m.group(2)[0].isdigit(), m.group(3)])
                i += 1
                continue
            if line.strip() and items and (line[:1].isspace()) and not self._HEADING.match(line):
                items[-1][2] += " " + line.strip()
                i += 1
                continue
            break
        return items, i

    def _list(self, items, source):
        """Nested <ul>/<ol> from (indent, ordered, text) items. A list whose every item is
        "`stem`: caption" of a figure of the folder becomes those figures."""
        figures = [self.page.caption_item(text) for _, _, text in items]
        if items and all(figures) and all(ind == items[0][0] for ind, _, _ in items):
            return "\n".join(self.page.figure_html(stem, caption) for stem, caption in figures)
        html_out, stack = [], []  # stack of (indent, tag)
        for indent, ordered, text in items:
            tag = "ol" if ordered else "ul"
            if not stack or indent > stack[-1][0]:
                html_out.append(f"<{tag}>")
                stack.append((indent, tag))
            else:
                while len(stack) > 1 and indent < stack[-1][0]:
                    html_out.append(f"</li></{stack.pop()[1]}>")
                html_out.append("</li>")
            html_out.append(f"<li>{self.inline(text)}")
        while stack:
            html_out.append(f"</li></{stack.pop()[1]}>")
        return "".join(html_out)


def _plain(markdown_text):
    """Markdown inline text as plain text (for the contents and ids)."""
    t = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", markdown_text)
    t = re.sub(r"[`*]", "", t)
    return t


# ------------------------------------------------------------------------------------- SVG

_ALLOWED_SVG = {
    "svg", "g", "defs", "path", "rect", "circle", "ellipse", "line", "polyline", "polygon",
    "text", "tspan", "textPath", "use", "symbol", "clipPath", "mask", "pattern", "marker",
    "linearGradient", "radialGradient", "stop", "image", "style", "title", "desc", "filter",
    "feGaussianBlur", "feOffset", "feBlend", "feFlood", "feComposite", "feMerge", "feMergeNode",
    "feColorMatrix", "switch",
}
_URL = re.compile(r"url\(\s*(['\"]?)\s*([^)'\"]*?)\s*\1\s*\)", re.I)
_CSS_RULE = re.compile(r"\s*([^{}@]+)\{([^{}]*)\}\s*")


def _clean_css(text, prefix):
    """Declarations (or rules) with url(#id) references prefixed; None when the text refers to
    anything outside the figure or could run something."""
    low = text.lower()
    if "@import" in low or "expression(" in low or "javascript:" in low or "behavior" in low:
        return None
    for m in _URL.finditer(text):
        if not m.group(2).startswith("#"):
            return None
    return _URL.sub(lambda m: f"url(#{prefix}{m.group(2)[1:]})", text)


def _scope_stylesheet(text, prefix, root_id):
    """A <style> element's rules, each selector scoped to this figure's <svg>; None when the
    sheet is not plain rules (at-rules, nesting) or refers outside the figure."""
    cleaned = _clean_css(re.sub(r"/\*.*?\*/", "", text, flags=re.S), prefix)
    if cleaned is None:
        return None
    rules, pos = [], 0
    for m in _CSS_RULE.finditer(cleaned):
        if m.start() != pos:
            return None
        selectors = ", ".join(f"#{root_id} {s.strip()}" for s in m.group(1).split(",") if s.strip())
        rules.append(f"{selectors} {{{m.group(2).strip()}}}")
        pos = m.end()
    if cleaned[pos:].strip():
        return None
    return "\n".join(rules)


def sanitize_svg(data, prefix, label):
    """The SVG bytes as markup to inline in HTML: parsed as XML (root <svg>), with only SVG
    elements kept (no script, foreignObject, animation, metadata), no on* attributes, no
    reference that is not '#id' or a data:image/ URI, every id (and reference to it) prefixed.
    Returns (markup, [what was removed]). Raises ValueError when it is not a usable SVG."""
    if b"<!ENTITY" in data:
        raise ValueError("declares XML entities")
    try:
        root = ET.fromstring(data)
    except ET.ParseError as e:
        raise ValueError(f"not well-formed XML ({e})") from None
    if root.tag != f"{{{SVG_NS}}}svg":
        raise ValueError(f"its root element is {root.tag!r}, not <svg>")
    removed = {}

    def drop(what):
        removed[what] = removed.get(what, 0) + 1

    root_id = prefix + "svg"

    def fix_ref(value):
        return "#" + prefix + value[1:]

    def clean(el):
        for child in list(el):
            tag = child.tag if isinstance(child.tag, str) else ""
            ns, _, local = tag[1:].partition("}") if tag.startswith("{") else ("", "", tag)
            if ns != SVG_NS or local not in _ALLOWED_SVG:
                if local not in ("metadata",):
                    drop(f"<{local or 'non-element'}>")
                el.remove(child)
                continue
            if local == "style":
                scoped = _scope_stylesheet(child.text or "", prefix, root_id)
                if scoped is None or len(child):
                    drop("<style> referring outside the figure")
                    el.remove(child)
                    continue
                child.text = scoped
                child.attrib.clear()
                continue
            clean(child)
        for key in list(el.attrib):
            value = el.attrib[key]
            ns, _, local = key[1:].partition("}") if key.startswith("{") else ("", "", key)
            if (ns not in ("", XLINK_NS, XML_NS) or local.lower().startswith("on")
                    or ns == XML_NS and local not in ("space", "lang")):
                drop(f"{local} attribute")
                del el.attrib[key]
                continue
            if local == "href":
                v = value.strip()
                if v.startswith("#"):
                    el.attrib[key] = fix_ref(v)
                elif v.lower().startswith("data:image/"):
                    el.attrib[key] = v
                else:
                    drop("external href")
                    del el.attrib[key]
                continue
            if local == "id":
                el.attrib[key] = prefix + value
                continue
            if "url(" in value.lower() or local == "style" or ":" in value and "script" in value.lower():
                cleaned = _clean_css(value, prefix)
                if cleaned is None:
                    drop(f"{local} attribute referring outside the figure")
                    del el.attrib[key]
                else:
                    el.attrib[key] = cleaned

    clean(root)
    for key in [k for k in root.attrib if k in ("x", "y")]:
        del root.attrib[key]
    width = _css_length_px(root.get("width"))
    if width is None:
        box = (root.get("viewBox") or "").replace(",", " ").split()
        width = float(box[2]) if len(box) == 4 and _is_float(box[2]) else None
    if width:
        root.set("style", f"width:{min(width * SCREEN_SCALE, 4000):.0f}px")
    else:
        root.attrib.pop("style", None)
    root.set("id", root_id)
    root.set("role", "img")
    root.set("aria-label", label)
    ET.register_namespace("", SVG_NS)
    ET.register_namespace("xlink", XLINK_NS)
    markup = ET.tostring(root, encoding="unicode", short_empty_elements=True)
    # HTML knows the SVG and XLink namespaces: the declarations are not needed inline.
    head_end = markup.index(">")
    head = re.sub(r'\s+xmlns(:xlink)?="[^"]*"', "", markup[:head_end])
    markup = head + markup[head_end:]
    if not markup.startswith("<svg"):
        raise ValueError("does not serialise as an <svg> element")
    return markup, [f"{what} ×{n}" if n > 1 else what for what, n in removed.items()]


PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

# Figures are drawn at journal sizes (3.5 in, 7.2 in wide, 7-8 pt text): on screen they are
# shown this much larger (at most the page's width), so their text reads like the page's.
SCREEN_SCALE = 1.4


def _is_float(text):
    try:
        float(text)
        return True
    except (TypeError, ValueError):
        return False


def _css_length_px(text):
    """An SVG width ("515.3pt", "400px", "400", "5in") in CSS pixels, or None."""
    m = re.fullmatch(r"\s*([0-9]*\.?[0-9]+)\s*(px|pt|in|cm|mm|pc)?\s*", text or "")
    if not m:
        return None
    per = {"px": 1, None: 1, "pt": 4 / 3, "in": 96, "cm": 96 / 2.54, "mm": 96 / 25.4, "pc": 16}
    value = float(m.group(1)) * per[m.group(2)]
    return value if value > 0 else None


def png_width_px(data):
    """A PNG's width in CSS pixels at its recorded resolution (pHYs; 300 dpi when absent)."""
    import struct

    width = struct.unpack(">I", data[16:20])[0] if len(data) >= 24 else 0
    dpi, pos = 300.0, 8
    while pos + 8 <= len(data) and pos < 1 << 16:
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        if kind == b"pHYs" and length == 9 and pos + 17 <= len(data):
            ppu, _, unit = struct.unpack(">IIB", data[pos + 8:pos + 17])
            if unit == 1 and ppu > 0:
                dpi = ppu * 0.0254
            break
        if kind == b"IDAT":
            break
        pos += 12 + length
    return width / dpi * 96 if width else None


# ------------------------------------------------------------------------------------ page

KIND_TITLES = {"compare": "Tuner comparison", "reproduce": "Paper reproduction", "sweep": "Sweep",
               "controllers": "Controller comparison"}


class Page:
    def __init__(self, folder, kind):
        self.folder = folder
        self.kind = kind
        self.ids = Ids()
        self.ids.used.update(("top", "unusable-files", "folder-contents"))
        self.title = None
        self.toc = [(2, "top", "Overview")]  # (level, id, plain text); level 9: a figure
        self.figures = self._find_figures()  # stem -> {formats}
        self.fig_ids = {stem: self.ids.make(stem, "fig-") for stem in sorted(self.figures)}
        self.placed = []  # stems in page order
        self.stamp = self._read_stamp()

    # figures ------------------------------------------------------------------------------
    def _find_figures(self):
        figures = {}
        for name in self.folder.listdir():
            stem, dot, ext = name.rpartition(".")
            if dot and not stem.startswith(".") and ext.lower() in ("svg", "png", "pdf") and stem:
                figures.setdefault(stem, set()).add(ext.lower())
        return figures

    def _read_stamp(self):
        """Captions from .figures.json: {"figures": {stem: {"caption": ...}}} or
        {"captions": {stem: ...}}; a malformed stamp is named and ignored."""
        stamp = self.folder.json(".figures.json")
        captions = {}
        if stamp is None:
            return captions
        if not isinstance(stamp, dict):
            self.folder.note(".figures.json", "not a JSON object")
            return captions
        entries = stamp.get("figures")
        if isinstance(entries, dict):
            for stem, entry in entries.items():
                if isinstance(entry, dict):
                    for key in ("caption", "title"):
                        if isinstance(entry.get(key), str) and entry[key].strip():
                            captions[stem] = entry[key]
                            break
        if isinstance(stamp.get("captions"), dict):
            for stem, text in stamp["captions"].items():
                if isinstance(text, str) and text.strip():
                    captions.setdefault(stem, text)
        return captions

    def stem_of(self, src):
        base = src.split("?")[0].split("#")[0].rsplit("/", 1)[-1]
        stem, dot, ext = base.rpartition(".")
        stem = stem if dot else base
        return stem if stem in self.figures else None

    def caption_item(self, text):
        """(stem, caption) when a list item reads "`stem`: caption" for a figure of the folder."""
        m = re.match(r"^`([^`]+)`\s*[:—–-]\s*(.+)$", text.strip(), re.S)
        if m:
            stem = self.stem_of(m.group(1))
            if stem and stem not in self.placed:
                return stem, m.group(2)
        return None

    def figure_link(self, alt, src):
        stem = self.stem_of(src)
        if stem is None:
            return esc(alt or src)  # not an image of the folder: never loaded
        return f'<a href="#{self.fig_ids[stem]}">{esc(alt or stem)}</a>'

    def figure_block(self, alt, src):
        stem = self.stem_of(src)
        if stem is None or stem in self.placed:
            return f"<p>{self.figure_link(alt, src)}</p>"
        return self.figure_html(stem, alt)

    def figure_html(self, stem, md_caption=None):
        """One <figure>: the SVG inline, else the PNG as a data: URI, else a note."""
        self.placed.append(stem)
        n = len(self.placed)
        formats = self.figures[stem]
        caption_md = self.stamp.get(stem) or md_caption or ""
        plain_caption = _plain(caption_md) or stem
        fig_id = self.fig_ids[stem]
        self.toc.append((9, fig_id, f"Figure {n}: {_short(plain_caption)}"))
        notes, body, fmt = [], None, "none"
        if "svg" in formats:
            try:
                data = self.folder.read(f"{stem}.svg", LIMIT_SVG)
                if data is not None:
                    body, removed = sanitize_svg(data, f"f{n}_", f"Figure {n}: {plain_caption}")
                    fmt = "svg"
                    if removed:
                        notes.append(f"removed from {stem}.svg: {', '.join(removed)}")
            except Unusable:
                notes.append(f"{stem}.svg is unusable ({self._reason(stem + '.svg')})")
            except ValueError as e:
                self.folder.note(f"{stem}.svg", str(e))
                notes.append(f"{stem}.svg is unusable ({e})")
        if body is None and "png" in formats:
            try:
                data = self.folder.read(f"{stem}.png", LIMIT_PNG)
                if data is not None and data.startswith(PNG_MAGIC):
                    w = png_width_px(data)
                    size = f' style="width:{min(w * SCREEN_SCALE, 4000):.0f}px"' if w else ""
                    body = (f'<img src="data:image/png;base64,{base64.b64encode(data).decode()}"'
                            f'{size} alt="{esc("Figure " + str(n) + ": " + plain_caption)}">')
                    fmt = "png"
                    if "svg" not in formats:
                        notes.append(f"no {stem}.svg: the 300 dpi PNG is shown")
                    else:
                        notes.append("the PNG is shown instead")
                elif data is not None:
                    self.folder.note(f"{stem}.png", "not a PNG file")
                    notes.append(f"{stem}.png is unusable (not a PNG file)")
            except Unusable:
                notes.append(f"{stem}.png is unusable ({self._reason(stem + '.png')})")
        if body is None:
            body = '<div class="missing">No usable SVG or PNG of this figure.</div>'
        links = " · ".join(f'<a href="{esc(stem)}.{ext}">{ext.upper()}</a>'
                           for ext in ("pdf", "svg", "png") if ext in formats
                           and self._regular(f"{stem}.{ext}"))
        caption_html = Markdown(self).inline(caption_md) if caption_md else "<span class=\"muted\">(no caption recorded)</span>"
        note_html = "".join(f'<span class="note">{esc(t)}</span>' for t in notes)
        return (f'<figure class="figure" id="{esc(fig_id)}" data-figure="{esc(stem)}" '
                f'data-format="{fmt}"><div class="figure-body">{body}</div>'
                f'<figcaption><b>Figure {n}.</b> {caption_html} '
                f'<span class="files"><code>{esc(stem)}</code> {links}</span>{note_html}'
                f'</figcaption></figure>')

    def _reason(self, name):
        for n, reason in self.folder.problems:
            if n == name:
                return reason
        return "unreadable"

    def _regular(self, rel):
        st = self.folder.lstat(rel)
        return st is not None and stat.S_ISREG(st.st_mode)

    def unplaced(self):
        return [stem for stem in self.figures if stem not in self.placed]

    def remaining_figures(self):
        order = sorted(self.figures, key=lambda s: (s not in self.stamp, s))
        return [self.figure_html(stem) for stem in order if stem not in self.placed]

    # structure ----------------------------------------------------------------------------
    def heading(self, level, inner_html, plain):
        hid = self.ids.make(plain)
        self.toc.append((level, hid, plain))
        return f'<h{level} id="{hid}">{inner_html}<a class="anchor" href="#{hid}" aria-label="link to this section">#</a></h{level}>'

    def section(self, title, body):
        """An h2 section; body may be a function (called after the heading is registered, so
        the figures it places come under it in the contents)."""
        head = self.heading(2, esc(title), title)
        if callable(body):
            body = body()
        return f'<section>{head}\n{body}</section>'

    def toc_html(self):
        """Nested contents: h2, h3 under it, figures under the section that holds them."""
        out, cur, section_depth = [], -1, 0
        for level, hid, text in self.toc:
            if level == 9:
                depth = section_depth + 1
            else:
                depth = max(0, min(level - 2, 2))
                section_depth = depth
            depth = min(depth, cur + 1)
            if depth > cur:
                out.append("<ol>")
            elif depth == cur:
                out.append("</li>")
            else:
                out.append("</li></ol>" * (cur - depth) + "</li>")
            cur = depth
            cls = ' class="toc-fig"' if level == 9 else ""
            out.append(f'<li{cls}><a href="#{esc(hid)}">{esc(_short(text, 48 if level == 9 else 70))}</a>')
        out.append("</li></ol>" * (cur + 1))
        return "".join(out)


def _short(text, n=80):
    text = " ".join(text.split())
    return text if len(text) <= n else text[: n - 1].rstrip() + "…"


# ---------------------------------------------------------------------------- sections

def kv_table(rows, cls="kv"):
    out = [f'<div class="table-wrap"><table class="{cls}"><tbody>']
    for k, v in rows:
        out.append(f"<tr><th>{esc(str(k))}</th><td>{v}</td></tr>")
    out.append("</tbody></table></div>")
    return "".join(out)


def json_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return esc(f"{v:.10g}")
    if isinstance(v, (list, tuple)) and all(not isinstance(x, (dict, list)) for x in v):
        return esc(", ".join(json_value_plain(x) for x in v))
    if isinstance(v, (dict, list)):
        return f"<code>{esc(json.dumps(v, ensure_ascii=False)[:400])}</code>"
    return esc(str(v))


def json_value_plain(v):
    return f"{v:.10g}" if isinstance(v, float) else str(v)


def csv_table(folder, rel, source_class="csv", columns=None, max_rows=MAX_TABLE_ROWS):
    """A CSV file of the folder as a table (floats to 6 digits), or None when absent/unusable."""
    text = folder.text(rel, LIMIT_CSV)
    if text is None:
        return None, 0
    try:
        rows = list(csv.reader(io.StringIO(text)))
    except csv.Error as e:
        folder.note(rel, f"not a valid CSV file ({e})")
        return None, 0
    if not rows:
        return '<p class="muted">(empty)</p>', 0
    header, body = rows[0], rows[1:]
    keep = [i for i, h in enumerate(header) if columns is None or h in columns]
    wide = " wide" if len(keep) >= 10 else ""
    out = [f'<div class="table-wrap"><table class="{source_class}{wide}" data-source="{esc(rel)}"><thead><tr>']
    out += [f"<th>{breakable(header[i])}</th>" for i in keep]
    out.append("</tr></thead><tbody>")
    shown = [[fmt_value(row[i]) if i < len(row) else "" for i in keep] for row in body[:max_rows]]
    classes = column_classes(shown, len(keep))
    for row in shown:
        out.append("<tr>" + "".join(td(esc(v), v, classes[j]) for j, v in enumerate(row)) + "</tr>")
    out.append("</tbody></table></div>")
    if len(body) > max_rows:
        out.append(f'<p class="muted">The first {max_rows} of {len(body)} rows; all are in '
                   f'<a href="{esc(rel)}"><code>{esc(rel)}</code></a>.</p>')
    return "".join(out), len(body)


def breakable(name):
    """A column name that may wrap after its dots (tuner.ift.step_a)."""
    return esc(name).replace(".", ".<wbr>")


def find_seeds(config, prefix=""):
    """(key, value) of every key naming a seed in a parsed TOML table."""
    found = []
    if isinstance(config, dict):
        for k, v in config.items():
            key = f"{prefix}{k}"
            if isinstance(v, dict):
                found += find_seeds(v, key + ".")
            elif "seed" in k.lower():
                found.append((key, v))
    return found


def parse_toml(folder, rel, text):
    try:
        import tomllib
    except ImportError:  # Python < 3.11: the text is shown, the seeds are not extracted
        return None
    try:
        return tomllib.loads(text)
    except (tomllib.TOMLDecodeError, ValueError) as e:
        folder.note(rel, f"does not parse as TOML ({e})")
        return None


def config_section(page, rel, heading_note=""):
    """Seeds and config.toml (collapsed; opened for printing)."""
    folder = page.folder
    text = folder.text(rel)
    if text is None:
        return f'<p class="muted">No usable <code>{esc(rel)}</code>.</p>'
    parsed = parse_toml(folder, rel, text)
    out = []
    if heading_note:
        out.append(f"<p>{heading_note}</p>")
    if parsed is not None:
        seeds = find_seeds(parsed)
        if seeds:
            out.append("<p>Seeds:</p>")
            out.append(kv_table([(k, esc(str(v))) for k, v in seeds]))
    lines = text.count("\n") + 1
    out.append(f'<details class="config"><summary><code>{esc(rel)}</code> ({lines} lines, '
               f'every key of the effective configuration)</summary><pre><code>{esc(text)}</code></pre></details>')
    return "\n".join(out)


def build_section(build):
    """Versions of the build and its dependencies from a manifest's build object."""
    if not isinstance(build, dict):
        return '<p class="muted">The manifest records no build.</p>'
    rows = []
    for key, label in (("tunebench_version", "tunebench"), ("git_commit", "git commit"),
                       ("git_dirty", "uncommitted changes"), ("build_type", "build type"),
                       ("compiler", "compiler")):
        if key in build:
            rows.append((label, json_value(build[key])))
    deps = build.get("dependencies")
    if isinstance(deps, dict):
        for name in sorted(deps):
            rows.append((name, json_value(deps[name])))
    for key in sorted(build):
        if key not in ("tunebench_version", "git_commit", "git_dirty", "build_type", "compiler",
                       "dependencies"):
            rows.append((key, json_value(build[key])))
    return kv_table(rows)


def manifest_settings(manifest, skip=("build", "instances", "files", "checksum")):
    rows = []
    for key in sorted(manifest):
        if key in skip:
            continue
        rows.append((key, json_value(manifest[key])))
    return kv_table(rows)


def raw_json(rel, value):
    return (f'<details><summary><code>{esc(rel)}</code></summary><pre><code>'
            f'{esc(json.dumps(value, indent=1, ensure_ascii=False, sort_keys=True))}</code></pre></details>')


def files_section(page):
    folder = page.folder
    names = [n for n in folder.listdir() if n != REPORT and not n.startswith(".report-")]
    rows = []
    for name in names[:MAX_FILES_LISTED]:
        st = folder.lstat(name)
        if st is None:
            continue
        if stat.S_ISLNK(st.st_mode):
            what = "symbolic link (not followed)"
            link = esc(name)
        elif stat.S_ISDIR(st.st_mode):
            what = "folder"
            link = f'<a href="{esc(name)}/">{esc(name)}/</a>'
        elif stat.S_ISREG(st.st_mode):
            what = _size(st.st_size)
            link = f'<a href="{esc(name)}">{esc(name)}</a>'
        else:
            what = "not a regular file"
            link = esc(name)
        rows.append(f'<tr><td><code>{link}</code></td><td class="num">{esc(what)}</td></tr>')
    more = (f'<p class="muted">{len(names) - MAX_FILES_LISTED} more not listed.</p>'
            if len(names) > MAX_FILES_LISTED else "")
    return ('<details><summary>' + str(len(names)) + ' entries</summary><div class="table-wrap">'
            '<table class="files"><thead><tr><th>name</th><th>size</th></tr></thead><tbody>'
            + "".join(rows) + "</tbody></table></div>" + more + "</details>")


def _size(n):
    for unit in ("bytes", "KB", "MB", "GB"):
        if n < 1024 or unit == "GB":
            return f"{n} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024


# ----------------------------------------------------------------------------- the kinds

def detect(folder):
    names = set(folder.listdir())
    if "REPORT.md" in names:
        return "reproduce"
    if "SUMMARY.md" in names:
        return "compare"
    if "COMPARISON.md" in names:
        return "controllers"
    if "study_runs.csv" in names or ("runs.csv" in names and folder.is_dir("runs")):
        return "sweep"
    return None


def markdown_body(page, name):
    text = page.folder.text(name, LIMIT_MARKDOWN)
    if text is None:
        return f'<p class="problem">{esc(name)} is unusable: {esc(page._reason(name))}.</p>'
    return Markdown(page).render(text, name)


def markdown_study_sections(page, manifest, markdown, setup_title, say_other=False):
    """A study written up in Markdown: its text (figures placed where it names them), the
    figures it does not name (under "Other figures" when say_other and the text placed some),
    the set-up (the manifest's settings and config.toml) and the versions."""
    out = [markdown_body(page, markdown)]
    if page.unplaced():
        title = "Other figures" if say_other and page.placed else "Figures"
        out.append(page.section(title, lambda: "\n".join(page.remaining_figures())))
    setup = []
    if manifest is not None:
        setup.append(manifest_settings(manifest))
    setup.append(config_section(page, "config.toml"))
    out.append(page.section(setup_title, "\n".join(setup)))
    out.append(page.section("Versions", versions_html(manifest)))
    return out


def compare_sections(page, manifest):
    out = markdown_study_sections(page, manifest, "SUMMARY.md", "Set-up")
    runs = []
    if isinstance(manifest, dict) and isinstance(manifest.get("instances"), list):
        rows = [i for i in manifest["instances"] if isinstance(i, dict)]
        if rows:
            cols = [c for c in ("problem", "instance", "instance_key", "J_ref", "J_star",
                                "precision", "lambda", "noise_sigma", "reference")
                    if any(c in r for r in rows)]
            t = ['<div class="table-wrap"><table class="instances"><thead><tr>']
            t += [f"<th>{esc(c)}</th>" for c in cols] + ["</tr></thead><tbody>"]
            for r in rows[:MAX_TABLE_ROWS]:
                t.append("<tr>" + "".join(f"<td{cell_class(json_value(r.get(c, '')))}>"
                                          f"{json_value(r.get(c, ''))}</td>" for c in cols) + "</tr>")
            t.append("</tbody></table></div>")
            runs.append("<p>Problem instances (the instance key identifies an instance's "
                        "reference):</p>" + "".join(t))
    table, count = csv_table(page.folder, "runs.csv", "runs",
                             columns={"problem", "instance", "tuner", "repetition", "experiments",
                                      "recommended_J", "recommended_gap", "reason", "diverged"})
    if table:
        runs.append(f"<p>Each run is identified by its problem, instance, tuner and repetition "
                    f"(the repetition seeds it): {count} runs.</p>"
                    f"<details><summary>runs.csv</summary>{table}</details>")
    if runs:
        out.append(page.section("Runs", "\n".join(runs)))
    return out


def reproduce_sections(page, manifest):
    return markdown_study_sections(page, manifest, "REPORT.md", "Configuration", say_other=True)


def controllers_sections(page, manifest):
    return markdown_study_sections(page, manifest, "COMPARISON.md", "Configuration")


def sweep_sections(page, manifest):
    folder = page.folder
    out = []
    for md in ("SUMMARY.md", "REPORT.md"):
        if folder.exists(md):
            out.append(markdown_body(page, md))
    # What the study ran: study_runs.csv (index, run_id, axes) with each run's manifest.
    index_text = folder.text("study_runs.csv", LIMIT_CSV)
    study = []
    if index_text is not None:
        try:
            study = [r for r in csv.DictReader(io.StringIO(index_text))]
        except csv.Error as e:
            folder.note("study_runs.csv", f"not a valid CSV file ({e})")
    run_ids = [r.get("run_id", "") for r in study] or [
        n for n in folder.listdir("runs") if re.fullmatch(r"[0-9A-Za-z_-]+", n)]
    manifests = {}
    for rid in run_ids[:MAX_RUN_MANIFESTS]:
        if re.fullmatch(r"[0-9A-Za-z_-]{1,64}", rid or "") and folder.is_dir(f"runs/{rid}"):
            m = folder.json(f"runs/{rid}/manifest.json")
            if isinstance(m, dict):
                manifests[rid] = m
    summaries = []
    for name in folder.listdir():
        if name.endswith("_summary.csv") or name == "summary.csv":
            table, _ = csv_table(folder, name)
            if table:
                summaries.append(f"<h3 class=\"csv-title\"><code>{esc(name)}</code></h3>{table}")
    table, count = csv_table(folder, "runs.csv")
    body = []
    if table:
        body.append(f"<p>The merged runs (<code>runs.csv</code>, from <code>tunebench merge</code>):"
                    f" {count} runs.</p>{table}")
    else:
        body.append('<p class="muted">No merged <code>runs.csv</code> yet '
                    '(<code>tunebench merge FOLDER</code> writes it).</p>')
    body += summaries
    complete = sum(1 for m in manifests.values() if m.get("status") == "complete")
    lead = (f"<p>{len(run_ids)} runs in the study, {len(manifests)} with a usable manifest, "
            f"{complete} complete.</p>")
    out.insert(0, page.section("Summary", lead + "\n".join(body)))
    if page.unplaced():
        out.append(page.section("Figures", lambda: "\n".join(page.remaining_figures())))
    # Set-up: the study file when the folder holds one, the first run's config and the axes.
    setup = []
    if len(page.figures) == 1:
        page.study_name = next(iter(page.figures))
    for name in folder.listdir():
        if name.endswith(".toml") and name != "config.toml":
            text = folder.text(name)
            parsed = parse_toml(folder, name, text) if text is not None else None
            if isinstance(parsed, dict) and isinstance(parsed.get("name"), str):
                page.study_name = parsed["name"][:100]
            if text is not None:
                setup.append(f'<details class="config" open><summary>study file <code>{esc(name)}'
                             f'</code></summary><pre><code>{esc(text)}</code></pre></details>')
    if folder.exists("config.toml"):
        setup.append(config_section(page, "config.toml"))
    elif run_ids and run_ids[0] in manifests:
        rid = run_ids[0]
        setup.append(config_section(page, f"runs/{rid}/config.toml",
                                    f"The configuration of the first run, <code>{esc(rid)}</code>; "
                                    "the runs differ only in their axes (below)."))
    out.append(page.section("Set-up", "\n".join(setup) or '<p class="muted">No configuration found.</p>'))
    # Versions: the distinct builds of the runs.
    builds = {}
    for rid, m in manifests.items():
        key = json.dumps(m.get("build"), sort_keys=True)
        builds.setdefault(key, []).append(rid)
    if manifests:
        latest = max(manifests.values(), key=lambda m: str(m.get("finished", "")))
        page.meta_manifest = {"finished": latest.get("finished"), "build": latest.get("build")}
    vers = []
    if manifest is not None:
        vers.append(versions_html(manifest))
    for key, rids in builds.items():
        head = (f"<p>All {len(rids)} runs were made by this build:</p>" if len(builds) == 1 else
                f"<p>{len(rids)} runs (e.g. <code>{esc(rids[0])}</code>) were made by:</p>")
        vers.append(head + build_section(json.loads(key)))
    out.append(page.section("Versions", "\n".join(vers) or '<p class="muted">No manifest found.</p>'))
    # Runs: ids, axes, status, seeds.
    rows = []
    for i, rid in enumerate(run_ids[:MAX_TABLE_ROWS]):
        m = manifests.get(rid, {})
        axes = study[i].get("axes", "") if i < len(study) else ""
        if not axes and isinstance(m.get("axes"), dict):
            axes = "; ".join(f"{k} = {v}" for k, v in m["axes"].items())
        seeds = m.get("seeds") if isinstance(m.get("seeds"), dict) else {}
        result = m.get("result") if isinstance(m.get("result"), dict) else {}
        link = (f'<a href="runs/{esc(rid)}/">{esc(rid)}</a>' if rid in manifests else esc(rid))
        rows.append("<tr>" + "".join([
            f'<td class="num">{esc(study[i].get("index", str(i)) if i < len(study) else str(i))}</td>',
            f"<td><code>{link}</code></td>", td(esc(axes), "", "nw" if len(axes) <= 60 else ""),
            f"<td>{esc(str(m.get('status', 'no manifest')))}</td>",
            f"<td class=\"num\">{json_value(result.get('experiments', ''))}</td>",
            f"<td class=\"num\">{json_value(result.get('final_J', ''))}</td>",
            f"<td>{esc(', '.join(f'{k} = {v}' for k, v in sorted(seeds.items())))}</td>"]) + "</tr>")
    if rows:
        more = (f'<p class="muted">The first {MAX_TABLE_ROWS} of {len(run_ids)} runs.</p>'
                if len(run_ids) > MAX_TABLE_ROWS else "")
        out.append(page.section("Runs", (
            '<div class="table-wrap"><table class="runs"><thead><tr><th>index</th><th>run id</th>'
            '<th>axes</th><th>status</th><th>experiments</th><th>final J</th><th>seeds</th></tr>'
            '</thead><tbody>' + "".join(rows) + "</tbody></table></div>" + more)))
    return out


def versions_html(manifest):
    if manifest is None:
        return '<p class="muted">No usable <code>manifest.json</code>.</p>'
    parts = [build_section(manifest.get("build"))]
    parts.append(raw_json("manifest.json", manifest))
    return "\n".join(parts)


# ----------------------------------------------------------------------------- rendering

CSS = """
:root{--fg:#1d2125;--muted:#5f6b76;--line:#d5dbe1;--bg-alt:#f5f7f9;--accent:#0b5cad;--warn:#9a3412}
*{box-sizing:border-box}
html{font-size:15px}
body{margin:0;color:var(--fg);background:#fff;font-family:system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",Arial,sans-serif;line-height:1.5}
.layout{display:flex;align-items:flex-start;max-width:1480px;margin:0 auto}
nav.toc{position:sticky;top:0;flex:0 0 235px;max-height:100vh;overflow:auto;padding:1.2rem 1rem 2rem 1.2rem;font-size:.85rem;border-right:1px solid var(--line);background:#fbfcfd}
nav.toc h2{font-size:.8rem;text-transform:uppercase;letter-spacing:.06em;color:var(--muted);margin:0 0 .5rem;border:0;padding:0}
nav.toc ol{list-style:none;margin:0;padding-left:.8rem}
nav.toc>ol{padding-left:0}
nav.toc li{margin:.15rem 0}
nav.toc a{color:var(--fg);text-decoration:none}
nav.toc a:hover{color:var(--accent);text-decoration:underline}
nav.toc li.toc-fig a{color:var(--muted);font-size:.95em}
main{flex:1 1 auto;min-width:0;padding:1.2rem 1.8rem 3rem;max-width:1200px}
header.top{border-bottom:2px solid var(--fg);margin-bottom:1rem;padding-bottom:.6rem}
header.top .kind{text-transform:uppercase;letter-spacing:.08em;font-size:.78rem;color:var(--muted);margin:0}
h1{font-size:1.7rem;line-height:1.25;margin:.2rem 0 .4rem}
h2{font-size:1.3rem;margin:2rem 0 .6rem;padding-bottom:.2rem;border-bottom:1px solid var(--line)}
h3{font-size:1.1rem;margin:1.5rem 0 .5rem}
h4,h5,h6{font-size:1rem;margin:1.2rem 0 .4rem}
.anchor{visibility:hidden;margin-left:.4rem;color:var(--muted);text-decoration:none;font-weight:normal}
h2:hover .anchor,h3:hover .anchor,h4:hover .anchor{visibility:visible}
.meta{color:var(--muted);font-size:.9rem;margin:0}
p,li{max-width:62rem}
a{color:var(--accent)}
code{font-family:"DejaVu Sans Mono",Menlo,Consolas,monospace;font-size:.86em;background:var(--bg-alt);padding:0 .2em;border-radius:3px}
pre{background:var(--bg-alt);border:1px solid var(--line);border-radius:4px;padding:.7rem;overflow:auto;font-size:.8rem;line-height:1.4;max-height:36rem}
pre code{background:none;padding:0;font-size:inherit}
blockquote{margin:1rem 0;padding:.2rem 1rem;border-left:3px solid var(--line);color:var(--muted)}
.table-wrap{overflow-x:auto;margin:.6rem 0 1.1rem}
table{border-collapse:collapse;font-size:.85rem;font-variant-numeric:tabular-nums}
th,td{padding:.28rem .6rem;border-bottom:1px solid var(--line);text-align:left;vertical-align:top}
thead th{border-bottom:2px solid #9aa5b1;background:var(--bg-alt);vertical-align:bottom}
tbody tr:nth-child(even) td{background:#fafbfc}
td.num{text-align:right;white-space:nowrap}
td.nw{white-space:nowrap}
table.wide{font-size:.78rem}
table.wide th,table.wide td{padding:.25rem .4rem}
table.kv th{font-weight:600;background:none;white-space:nowrap;color:var(--muted)}
figure.figure{margin:1.2rem 0 1.8rem;padding:.8rem;border:1px solid var(--line);border-radius:6px;background:#fff;break-inside:avoid;page-break-inside:avoid}
.figure-body{text-align:center}
figure.figure svg,figure.figure img{max-width:100%;height:auto}
figcaption{font-size:.88rem;margin-top:.5rem;color:#333;max-width:62rem}
figcaption .files{display:block;color:var(--muted);font-size:.8rem;margin-top:.2rem}
figcaption .files a{margin-left:.3rem}
figcaption .note{display:block;color:var(--warn);font-size:.8rem}
.missing{padding:2rem;color:var(--warn);background:#fff7ed}
.problems{border:1px solid #f3b27a;background:#fff7ed;border-radius:6px;padding:.6rem 1rem;margin:1rem 0}
.problems h2{border:0;margin:.2rem 0;font-size:1.05rem;color:var(--warn)}
.muted{color:var(--muted)}
details{margin:.6rem 0}
summary{cursor:pointer;color:var(--accent)}
footer{margin-top:3rem;color:var(--muted);font-size:.8rem;border-top:1px solid var(--line);padding-top:.6rem}
@media (max-width:1100px){.layout{display:block}nav.toc{position:static;max-height:none;border-right:0;border-bottom:1px solid var(--line)}main{padding:1rem}}
@media print{
 html{font-size:10.5pt}
 .layout{display:block}
 nav.toc{position:static;max-height:none;border:0;background:none;padding:0;page-break-after:always}
 nav.toc li.toc-fig{display:none}
 main{padding:0;max-width:none}
 a{color:inherit;text-decoration:none}
 .anchor,summary{display:none}
 pre{max-height:none;white-space:pre-wrap;overflow:visible}
 .table-wrap{overflow:visible}
 table{font-size:8pt}
 th,td,td.num,td.nw{white-space:normal;overflow-wrap:anywhere;padding:.15rem .3rem}
 thead{display:table-header-group}
 tr,figure.figure{break-inside:avoid;page-break-inside:avoid}
 h2,h3{break-after:avoid;page-break-after:avoid}
 figure.figure{border:0;padding:0}
 tbody tr:nth-child(even) td{background:none}
}
"""

# Errors flag the page (the browser test reads it back); printing opens the collapsed parts.
JS_HEAD = ("window.addEventListener('error',function(){document.documentElement"
           ".setAttribute('data-script-errors','1')});")
JS_END = ("window.addEventListener('beforeprint',function(){document.querySelectorAll('details')"
          ".forEach(function(d){d.setAttribute('data-was-open',d.open?'1':'');d.open=true})});"
          "window.addEventListener('afterprint',function(){document.querySelectorAll('details')"
          ".forEach(function(d){d.open=d.getAttribute('data-was-open')==='1'})});")


def render(folder, kind):
    page = Page(folder, kind)
    manifest = None
    if kind != "sweep" or folder.exists("manifest.json"):
        manifest = folder.json("manifest.json")
        if manifest is not None and not isinstance(manifest, dict):
            folder.note("manifest.json", "not a JSON object")
            manifest = None
    sections = {"compare": compare_sections, "reproduce": reproduce_sections,
                "controllers": controllers_sections, "sweep": sweep_sections}[kind](page, manifest)
    name = os.path.basename(os.path.abspath(folder.path))
    if kind == "sweep":
        name = getattr(page, "study_name", None) or name
    title = page.title or (f"Sweep {name}" if kind == "sweep" else KIND_TITLES[kind])
    meta = []
    if manifest is None:
        manifest = getattr(page, "meta_manifest", None)
    if isinstance(manifest, dict):
        build = manifest.get("build") if isinstance(manifest.get("build"), dict) else {}
        if manifest.get("finished") or manifest.get("started"):
            meta.append(f"finished {manifest.get('finished') or '?'}")
        if build.get("tunebench_version"):
            meta.append(f"tunebench {build['tunebench_version']}")
        if build.get("git_commit"):
            meta.append(f"commit {build['git_commit']}" + (" (with uncommitted changes)"
                                                           if build.get("git_dirty") else ""))
    meta.append(f"folder {name}")
    warning, problems = "", ""
    if folder.problems:
        n = len(folder.problems)
        warning = (f'<p class="problems">{n} file{"s" if n > 1 else ""} of this folder could not '
                   f'be used: see <a href="#unusable-files">Unusable files</a>.</p>')
        items = "".join(f"<li><code>{esc(n)}</code>: {esc(r)}</li>" for n, r in folder.problems)
        problems = (f'<section class="problems"><h2 id="unusable-files">Unusable files</h2>'
                    f"<p>These files could not be used and are left out of this page (or shown "
                    f"in another format, as their figure says):</p><ul>{items}</ul></section>")
        page.toc.append((2, "unusable-files", "Unusable files"))
    page.toc.append((2, "folder-contents", "Folder contents"))
    files = (f'<section><h2 id="folder-contents">Folder contents<a class="anchor" '
             f'href="#folder-contents">#</a></h2>{files_section(page)}</section>')
    return f"""<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<meta name="generator" content="tunebench notebooks-data/report.py">
<title>{esc(_plain(title))}</title>
<script>{JS_HEAD}</script>
<style>{CSS}</style>
</head>
<body>
<div class="layout">
<nav class="toc" aria-label="Contents"><h2>Contents</h2>{page.toc_html()}</nav>
<main>
<header class="top" id="top"><p class="kind">{esc(KIND_TITLES[kind])} · tunebench</p>
<h1>{Markdown(page).inline(title)}</h1><p class="meta">{esc(" · ".join(meta))}</p></header>
{warning}
{chr(10).join(sections)}
{problems}
{files}
<footer>Written by <code>notebooks-data/report.py</code> from the files of this folder; every figure and table is inline, nothing is loaded from the network.</footer>
</main>
</div>
<script>{JS_END}</script>
</body>
</html>
"""


def write_report(folder, text):
    """FOLDER/report.html through a temporary file in the folder renamed over it; refuses a
    symbolic link or other non-regular file at report.html."""
    def check():
        try:
            st = os.stat(REPORT, dir_fd=folder.fd, follow_symlinks=False)
        except FileNotFoundError:
            return
        if stat.S_ISLNK(st.st_mode):
            raise PermissionError(f"{os.path.join(folder.path, REPORT)} is a symbolic link; "
                                  f"not writing through it (remove it first)")
        if not stat.S_ISREG(st.st_mode):
            raise PermissionError(f"{os.path.join(folder.path, REPORT)} is not a regular file; "
                                  f"not replacing it (remove it first)")

    check()
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW
    for _ in range(100):
        tmp_name = f".report-{secrets.token_hex(8)}.html.part"
        try:
            fd = os.open(tmp_name, flags, 0o644, dir_fd=folder.fd)
            break
        except FileExistsError:
            continue
    else:
        raise FileExistsError(f"no free temporary name in {folder.path}")
    try:
        os.fchmod(fd, 0o644)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        check()
        os.replace(tmp_name, REPORT, src_dir_fd=folder.fd, dst_dir_fd=folder.fd)
    except BaseException:
        try:
            os.unlink(tmp_name, dir_fd=folder.fd)
        except OSError:
            pass
        raise


def main(argv):
    if len(argv) != 2 or argv[1] in ("-h", "--help"):
        print(__doc__, file=sys.stderr)
        return 2
    path = argv[1]
    try:
        folder = Folder(path)
    except OSError as e:
        print(f"report.py: cannot open the folder {path}: {e.strerror}", file=sys.stderr)
        return 2
    kind = detect(folder)
    if kind is None:
        print(f"report.py: {path} is not a study folder report.py knows: expected SUMMARY.md "
              f"(tunebench compare), REPORT.md (tunebench reproduce), COMPARISON.md (tunebench "
              f"compare-controllers) or study_runs.csv and runs/ "
              f"(tunebench sweep)", file=sys.stderr)
        return 2
    text = render(folder, kind)
    try:
        write_report(folder, text)
    except OSError as e:
        print(f"report.py: cannot write the report: {e}", file=sys.stderr)
        return 1
    print(f"report: {os.path.join(path, REPORT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
