#!/usr/bin/env python3
"""Reads `tunebench compare`'s IOHprofiler export (COMPARE_DIR/ioh/) the way IOHanalyzer's reader
does, independently of tunebench, and checks that IOHanalyzer would load it as it is meant:

    /usr/bin/python3 tests/ioh_check.py COMPARE_DIR      (or the ioh/ folder itself)

Exits 1 after listing every failure as FILE:LINE: what (at most 40); 0 with a one-line summary."""
# What this emulates, read (not copied) from, by repository and path:
#   IOHprofiler/IOHanalyzer R/readFiles.R: scan_index_file (every file named /.(info|json)$/,
#     recursively, of size > 0), read_index_file__IOH (3-line blocks; line 1 through read.csv
#     with quote = c('"', "'"), of which R honours only the first, '"'; each field split at its
#     first '='; maximization/constrained through as.logical, every other value through
#     as.numeric, both on the value still carrying its single quotes, which are then dropped
#     from values left as strings; line 3 split at ',' into the data path, relative to the
#     .info, and instance:evaluations|f entries; entries with evaluations <= 0 dropped;
#     a 'version' >= 0.3.3 switches to read_IOH_v1plus, a 'dynamicAttribute' to f;attr
#     entries), check_format (first line of a data file '"function...' with 2 columns:
#     TWO_COL; any file named /.csv/ or /.txt/ in the folder adds a format: "multiple data
#     formats"), read_dat (fread sep ' '; a row whose first field has no digit is a run's
#     header; columns cut to the header's count).
#   IOHprofiler/IOHanalyzer R/DataSet.R: DataSet (TWO_COL column 2 is best-so-far; the .dat's
#     last line gives maxRT and finalFV, compared with the .info's; maximization taken from the
#     .info and used as a logical: a string "F" fails with "invalid argument type"; the data
#     file is the .info's path with its extension swapped for .dat).
#   IOHprofiler/IOHanalyzer R/DataSetList.R: DataSetList ('%d' for DIM; a DataSet equal to an
#     earlier one with the same instances is dropped as "duplicated instances").
#   IOHprofiler/IOHanalyzer inst/shiny-server/server/upload.R: unzip_fct_recursive (the folders
#     an upload loads: those of every path matching /.info|csv|txt|json/).
#   IOHprofiler/IOHanalyzer R/stats.R: seq_FV (log-scaled targets take only f > 0).
#   Format doc: IOHprofiler/IOHprofiler.github.io IOHanalyzer/data.md (funcId, DIM, algId
#     mandatory; '%' comment line; separation line '"function evaluation" ...'; "Two-Column
#     Format"; a run ends with its last evaluation). Naming: IOHprofiler/IOHexperimenter
#     include/ioh/logger/analyzer.hpp (IOHprofiler_f<id>_<name>.info,
#     data_f<id>_<name>/IOHprofiler_f<id>_DIM<d>.dat, double-quoted string values).
import csv
import math
import os
import re
import sys

HEADER = '"function evaluation" "best-so-far f(x)"'
REQUIRED = ("suite", "funcId", "funcName", "DIM", "maximization", "algId", "algInfo")
R_TRUE, R_FALSE = {"T", "TRUE", "true", "True"}, {"F", "FALSE", "false", "False"}
R_NUMBER = re.compile(r"[+-]?((\d+\.?\d*|\.\d+)([eE][+-]?\d+)?|0[xX][0-9a-fA-F]+|Inf|inf|NaN)")
DECIMAL = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?")
MAX_FAILURES = 40
failures = []


def fail(where, message):
    failures.append(f"{where}: {message}")
    if len(failures) >= MAX_FAILURES:
        finish()


def finish():
    for f in failures:
        print("ioh_check: " + f)
    if failures:
        print(f"ioh_check: {len(failures)} failure(s){' (stopped)' if len(failures) >= MAX_FAILURES else ''}")
        sys.exit(1)


def r_trim(s):
    return s.strip(" \t\r\n")


def r_as_numeric(s):
    """R's as.numeric on a string: a number, or None for NA."""
    s = r_trim(s)
    if not R_NUMBER.fullmatch(s):
        return None
    return float(int(s, 16)) if s.lower().lstrip("+-").startswith("0x") else float(s)


def r_csv_fields(line):
    """read.csv(text = line, header = F, quote = '"'): fields at ',', '"..."' anywhere in a field
    protects commas and is removed ('""' inside is one '"'). None for an unterminated quote."""
    fields, cur, quoted, i = [], [], False, 0
    while i < len(line):
        c = line[i]
        if quoted:
            if c == '"' and line[i + 1:i + 2] == '"':
                cur.append('"')
                i += 1
            elif c == '"':
                quoted = False
            else:
                cur.append(c)
        elif c == '"':
            quoted = True
        elif c == ",":
            fields.append("".join(cur))
            cur = []
        else:
            cur.append(c)
        i += 1
    fields.append("".join(cur))
    return None if quoted else fields


def r_strsplit(s, sep):
    """R's strsplit(s, sep): a trailing empty piece is dropped."""
    parts = s.split(sep)
    return parts[:-1] if len(parts) > 1 and parts[-1] == "" else parts


def parse_header(where, line):
    """read_index_file__IOH's line 1: {key: (raw value, value as the reader keeps it)}."""
    fields = r_csv_fields(line)
    if fields is None:
        fail(where, 'a \'"\' is not closed (read.csv warns; the reader falls back to COCO and fails)')
        return None
    header = {}
    for field in fields:
        if "=" not in field:
            fail(where, f"field {r_trim(field)!r} has no '=' (the reader's key/value matrix goes out of "
                        "step; a comma inside '...' splits a value: read.csv honours only \"...\")")
            return None
        key, raw = (r_trim(p) for p in field.split("=", 1))
        if raw.count("'") % 2:
            fail(where, f"{key} = {raw}: an unpaired ' (a comma inside '...' split the value; "
                        "read.csv honours only \"...\": drop the comma or double-quote the value)")
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_.]*", key):
            fail(where, f"key {key!r} is not a plain name")
        if key in header:
            fail(where, f"key {key} given twice")
        if key in ("maximization", "constrained"):
            value = raw.replace("'", "") if raw not in R_TRUE | R_FALSE else raw in R_TRUE
        else:
            number = r_as_numeric(raw)
            value = raw.replace("'", "") if number is None else number
        header[key] = (raw, value)
    return header


def check_header(where, header, tuner):
    for key in REQUIRED:
        if key not in header:
            fail(where, f"no {key} (required: {', '.join(REQUIRED)})")
    if "version" in header:
        fail(where, "a 'version' key makes IOHanalyzer (>= 0.3.3) read the .dat as the new raw_y format")
    if "dynamicAttribute" in header:
        fail(where, "a 'dynamicAttribute' key makes the reader expect f;attr in every entry")
    if "maximization" in header:
        raw, value = header["maximization"]
        if value is not False:
            why = (f"as.logical({raw}) is NA, so the string {value!r} is kept and the analysis fails with "
                   "'invalid argument type'" if not isinstance(value, bool) else "this export minimises")
            fail(where, f"maximization = {raw}: must read as FALSE (write maximization = F); {why}")
    for key in ("funcId", "DIM"):
        if key in header:
            raw, value = header[key]
            if not isinstance(value, float) or not re.fullmatch(r"\d+", raw) or value < 1:
                fail(where, f"{key} = {raw}: must be an unquoted positive integer (quoted '...' it stays "
                            f"a string{'; DataSetList prints DIM with %d' if key == 'DIM' else ''})")
    for key in ("suite", "funcName", "algId", "algInfo"):
        if key in header and str(header[key][1]) == "":
            fail(where, f"{key} is empty")
    if "algId" in header and str(header["algId"][1]) != tuner:
        fail(where, f"algId {header['algId'][1]!r} is not its tuner folder {tuner!r}")


def parse_entries(where, line):
    """Line 3: the data path, then instance:evaluations|f entries, as (instance, evals, f)."""
    record = [r_trim(p) for p in r_strsplit(line, ",")]
    path, entries = record[0].replace("\\", "/"), []
    if len(record) == 1:
        fail(where, "no instance:evaluations|f entry (the reader skips this block)")
    for k, entry in enumerate(record[1:], 1):
        m = re.fullmatch(r"(\d+):(\d+)\|(\S+)", entry)
        if not m:
            fail(where, f"entry {k} {entry!r} is not instance:evaluations|f (exactly one ':' and one '|')")
            continue
        instance, evals, f = int(m.group(1)), int(m.group(2)), m.group(3)
        if evals < 1:
            fail(where, f"entry {k} {entry!r}: evaluations < 1 (the reader drops the entry)")
        if not DECIMAL.fullmatch(f) or not math.isfinite(float(f)) or float(f) <= 0:
            fail(where, f"entry {k} {entry!r}: f must be a finite number > 0 (log axes)")
        entries.append((instance, evals, float(f) if DECIMAL.fullmatch(f) else None))
    return path, entries


def read_info(info, tuner):
    """The .info's blocks: (header, data path, entries, line of the path)."""
    text = open(info, "rb").read().decode("utf-8", "replace")
    if "\r" in text:
        fail(info, "carriage returns")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    if not lines:
        fail(info, "empty (scan_index_file skips files of size 0)")
    if len(lines) % 3:
        fail(info, f"{len(lines)} lines: one 3-line block (header, %, data line) per dimension")
    blocks = []
    for b in range(0, len(lines) - len(lines) % 3, 3):
        for k in range(3):
            if r_trim(lines[b + k]) == "":
                fail(f"{info}:{b + k + 1}", "blank line (read.csv gets no input; the reader falls back to COCO)")
        if not lines[b + 1].startswith("%"):
            fail(f"{info}:{b + 2}", f"comment line {lines[b + 1]!r} does not start with '%'")
        header = parse_header(f"{info}:{b + 1}", lines[b])
        if header is None:
            continue
        check_header(f"{info}:{b + 1}", header, tuner)
        path, entries = parse_entries(f"{info}:{b + 3}", lines[b + 2])
        blocks.append((header, path, entries, b + 3))
    return blocks


def read_dat(dat):
    """read_dat: runs as lists of (line, evaluations, f); each starts at a header line."""
    text = open(dat, "rb").read().decode("utf-8", "replace")
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    runs = []
    for n, line in enumerate(lines, 1):
        where = f"{dat}:{n}"
        if line == HEADER:
            if runs and not runs[-1]:
                fail(f"{dat}:{n - 1}", "a run with no data line")
            runs.append([])
            continue
        if not runs:
            fail(where, f"the file must start with the separation line {HEADER} (check_format reads it)")
            runs.append([])
        m = re.fullmatch(r"(\d+) (\S+)", line)
        if not m:
            fail(where, f"{line!r} is neither {HEADER} nor 'evaluations best-so-far', one space "
                        "between (2 columns: the TWO_COL format, column 2 = best-so-far)")
            continue
        e, v = int(m.group(1)), m.group(2)
        fv = float(v) if DECIMAL.fullmatch(v) else None
        if fv is None or not math.isfinite(fv) or fv <= 0:
            fail(where, f"best-so-far {v!r} must be a finite number > 0 (J − J* floored at the precision; "
                        "a log axis shows only f > 0)")
        run = runs[-1]
        if run and e <= run[-1][1]:
            fail(where, f"evaluations {e} not above the previous line's {run[-1][1]}")
        if run and fv is not None and run[-1][2] is not None and fv > run[-1][2]:
            fail(where, f"best-so-far {v} rises above the previous line's {run[-1][2]!r} (minimisation)")
        run.append((n, e, fv))
    if not runs:
        fail(dat, "empty")
    elif not runs[-1]:
        fail(f"{dat}:{len(lines)}", "a run with no data line")
    return runs


def check_tree(ioh):
    """What scan_index_file, check_format and an upload's folder selection see under ioh/."""
    infos = []
    for root, dirs, files in os.walk(ioh):
        dirs.sort()
        has_info = any(f.endswith(".info") for f in files)
        for name in sorted(files):
            path = os.path.join(root, name)
            rel = "ioh/" + os.path.relpath(path, ioh).replace(os.sep, "/")
            if re.search(r".(info|json)$", name):
                if not name.endswith(".info"):
                    fail(path, "read as an index file by scan_index_file: only .info files belong here")
                elif os.path.dirname(os.path.relpath(path, ioh)) == "" or os.sep in os.path.relpath(root, ioh):
                    fail(path, "an .info belongs in ioh/<tuner>/")
                else:
                    infos.append(path)
            if re.search(r".csv", name) or re.search(r".txt", name):
                fail(path, "a name matching /.csv/ or /.txt/ makes check_format see a second format")
            if re.search(r".info|csv|txt|json", rel) and not has_info:
                fail(path, "an upload would load this folder on its own (its path matches "
                           "/.info|csv|txt|json/) and find no .info in it")
    return infos


def load_curves(folder):
    """curves.csv: {(tuner, problem): {"dimension": d, "runs": sorted [(instance, experiments)]}}."""
    path = os.path.join(folder, "curves.csv")
    if not os.path.exists(path):
        return None
    runs = {}
    with open(path) as f:
        reader = csv.DictReader(f)
        need = {"problem", "instance", "dimension", "tuner", "repetition", "experiments"}
        if not need <= set(reader.fieldnames or []):
            fail(path, f"no column(s) {sorted(need - set(reader.fieldnames or []))}")
            return None
        for row in reader:
            key = (row["tuner"], row["problem"], int(row["instance"]), int(row["repetition"]))
            runs.setdefault(key, (int(row["dimension"]), 0))
            runs[key] = (runs[key][0], max(runs[key][1], int(row["experiments"])))
    out = {}
    for (tuner, problem, instance, _), (dim, experiments) in runs.items():
        group = out.setdefault((tuner, problem), {"dimension": dim, "runs": []})
        group["runs"].append((instance, experiments))
    for group in out.values():
        group["runs"].sort()
    return out


def load_expected_values(folder):
    """What each run's final value must be: curves.csv's last oracle_best_J of the run minus
    reference.csv's J_star, floored at the reference's precision, as %.10e (1e300 when the run
    never had a finite J): {(tuner, problem): sorted [(instance, experiments, f)]}."""
    curves_path, ref_path = os.path.join(folder, "curves.csv"), os.path.join(folder, "reference.csv")
    if not (os.path.exists(curves_path) and os.path.exists(ref_path)):
        return None
    with open(ref_path) as f:
        ref = {(r["problem"], int(r["instance"])): (float(r["J_star"]), float(r["precision"]))
               for r in csv.DictReader(f)}
    last = {}
    with open(curves_path) as f:
        for row in csv.DictReader(f):
            key = (row["tuner"], row["problem"], int(row["instance"]), int(row["repetition"]))
            e = int(row["experiments"])
            if key not in last or e > last[key][0]:
                last[key] = (e, float(row["oracle_best_J"]))
    out = {}
    for (tuner, problem, instance, _), (e, J) in last.items():
        if (problem, instance) not in ref:
            fail(ref_path, f"no reference row for {problem} instance {instance}")
            continue
        J_star, precision = ref[(problem, instance)]
        v = float(f"{max(J - J_star, precision):.10e}") if math.isfinite(J) else 1e300
        out.setdefault((tuner, problem), []).append((instance, e, v))
    for runs in out.values():
        runs.sort()
    return out


def main(folder):
    ioh = folder if os.path.basename(os.path.normpath(folder)) == "ioh" else os.path.join(folder, "ioh")
    if not os.path.isdir(ioh):
        fail(folder, "no ioh/ folder")
        finish()
    compare_dir = os.path.dirname(os.path.normpath(ioh))
    infos = check_tree(ioh)
    if not infos:
        fail(ioh, "no .info file")
    seen_data, seen_sets, func_names, exported = {}, {}, {}, {}
    n_runs = 0
    for info in infos:
        tuner = os.path.basename(os.path.dirname(info))
        merged = {}  # merge_indexinfo: blocks naming one data file are one data set
        for header, path, entries, line in read_info(info, tuner):
            where = f"{info}:{line}"
            fid, name, dim = (header.get(k, (None, None))[1] for k in ("funcId", "funcName", "DIM"))
            if not isinstance(fid, float) or not isinstance(dim, float) or name is None:
                continue
            fid, dim = int(fid), int(dim)
            if os.path.basename(info) != f"IOHprofiler_f{fid}_{name}.info":
                fail(info, f"name is not IOHprofiler_f{fid}_{name}.info (IOHprofiler_f<funcId>_<funcName>.info)")
            if path != f"data_f{fid}_{name}/IOHprofiler_f{fid}_DIM{dim}.dat":
                fail(where, f"data path {path!r} is not data_f{fid}_{name}/IOHprofiler_f{fid}_DIM{dim}.dat")
            if os.path.isabs(path) or ".." in path.split("/") or not path.endswith(".dat"):
                fail(where, f"data path {path!r}: relative, inside the tuner folder, ending in .dat")
                continue
            dat = os.path.normpath(os.path.join(os.path.dirname(info), path))
            if not os.path.isfile(dat):
                fail(where, f"data file {path} missing")
                continue
            if dat in seen_data and seen_data[dat] != info:
                fail(where, f"data file {path} already named by {seen_data[dat]}")
            seen_data[dat] = info
            if func_names.setdefault(fid, name) != name:
                fail(where, f"funcId {fid} is {name!r} here but {func_names[fid]!r} elsewhere")
            key = (tuner, fid, dim)
            if key in seen_sets and seen_sets[key] != dat:
                fail(where, f"algId {tuner}, funcId {fid}, DIM {dim} again (DataSetList drops or merges it)")
            seen_sets[key] = dat
            m = merged.setdefault(dat, {"where": where, "name": name, "dim": dim, "entries": []})
            m["entries"] += entries
        for dat, m in merged.items():
            runs, entries = read_dat(dat), m["entries"]
            if len(runs) != len(entries):
                fail(m["where"], f"{len(entries)} entries, but {dat} has {len(runs)} runs")
            for k, (run, (instance, evals, f)) in enumerate(zip(runs, entries), 1):
                if not run:
                    continue
                n, e, v = run[-1]
                if e != evals:
                    fail(f"{dat}:{n}", f"run {k} ends at evaluation {e}, its .info entry {instance}:{evals}|… says {evals}")
                if f is not None and v is not None and v != f:
                    fail(f"{dat}:{n}", f"run {k} ends at best-so-far {v!r}, its .info entry says {f!r} "
                                       "(DataSet compares them exactly)")
            n_runs += len(runs)
            exported[(tuner, m["name"])] = {"dimension": m["dim"],
                                            "runs": sorted((i, ev) for i, ev, _ in entries),
                                            "values": sorted(entries)}
    curves = load_curves(compare_dir)
    if curves is not None:
        for key in sorted(set(curves) | set(exported)):
            if key not in exported:
                fail(ioh, f"no export of tuner {key[0]} on {key[1]}, which curves.csv has")
            elif key not in curves:
                fail(ioh, f"tuner {key[0]} on {key[1]} is exported but not in curves.csv")
            elif curves[key]["dimension"] != exported[key]["dimension"]:
                fail(ioh, f"{key}: DIM {exported[key]['dimension']}, curves.csv dimension {curves[key]['dimension']}")
            elif curves[key]["runs"] != exported[key]["runs"]:
                fail(ioh, f"{key}: (instance, evaluations) of the runs {exported[key]['runs']} "
                          f"are not curves.csv's {curves[key]['runs']}")
    expected = load_expected_values(compare_dir)
    if expected is not None:
        for key, runs in sorted(expected.items()):
            if key in exported and exported[key]["values"] != runs:
                fail(ioh, f"{key}: final values (instance, evaluations, f) {exported[key]['values']} are not "
                          f"curves.csv's oracle_best_J − reference.csv's J_star floored at its precision: {runs}")
    finish()
    print(f"ioh_check: {len(infos)} .info files, {n_runs} runs as IOHanalyzer reads them (TWO_COL, "
          f"minimisation){', matching curves.csv' if curves is not None else ''}")


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    main(sys.argv[1])
