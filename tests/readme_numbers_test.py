#!/usr/bin/python3
"""The README's result numbers are the committed results', and those are this build's.

    /usr/bin/python3 tests/readme_numbers_test.py build/tunebench      (ctest readme_numbers)

1. The generated blocks of README.md (scripts/readme_numbers.py) are regenerated from the
   committed folders and must equal the README's text: a number edited by hand, or a committed
   result replaced without regenerating, fails with the diff. A comparative claim a block makes
   that the data no longer support fails too.
2. The committed folders were made by this build's tuner set, suite and reference: the default
   suite run's tuners are `tunebench tuners`, its problems are default-suite problems with the
   suite's instances and repetitions, every instance's key, J_ref, J*, precision, λ and σ are
   what this build reports (`reference show`, `instance --json`), and its reference version is
   the shipped one; the same for the state-of-the-art runs on `paper` instance 1.
3. The results themselves are rerun where that is cheap: the suite run is regraded from the
   archive (grading only, ~12 s on 2 cores) and the reproduction rerun without figures (~2 s);
   their files must be the committed ones byte for byte (SUMMARY.md and REPORT.md but for the
   line with the date and commit). The state-of-the-art compares (~35 s) are rerun only with
   TUNEBENCH_README_FULL=1.
4. docs/tuners.md's quoted J* of the PUMA 560's instances and reference version are the shipped
   reference's.
5. The sizes the README's command examples quote (`compare --suite default`: problems,
   instances, experiments per gain; `compare`: repetitions, budget) are this build's.
"""
import gzip
import io
import json
import os
import re
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
sys.dont_write_bytecode = True
import readme_numbers as rn  # noqa: E402

failures = []


def fail(text):
    failures.append(text)
    print("FAILED:", text)


def expect(cond, text):
    if not cond:
        fail(text)
    return cond


def close(a, b, rel):
    return abs(a - b) <= rel * max(abs(a), abs(b))


def untimed(name, data):
    """A compare's file without what measures time: runs.csv's wall_s and experiment_s columns,
    SUMMARY.md's "time outside experiments" cells."""
    if name == "runs.csv":
        frame = pd.read_csv(io.BytesIO(data)).drop(columns=["wall_s", "experiment_s"])
        return frame.to_csv(index=False).encode()
    if name == "SUMMARY.md":
        return re.sub(rb" [\d.]+ % \|$", b" |", data, flags=re.M)
    return data


def main(binary):
    start = time.time()
    binary = Path(binary).resolve()

    # 1. the generated blocks
    try:
        diff = rn.check(binary)
        if diff:
            fail("README.md's generated blocks differ from the committed results "
                 "(run /usr/bin/python3 scripts/readme_numbers.py):\n" + diff)
    except rn.ClaimFailed as e:
        fail(str(e))
    print(f"readme_numbers: blocks checked ({time.time() - start:.1f} s)")

    # 2. what this build reports
    tuners = [line.split()[0] for line in rn.run_binary(binary, "tuners").splitlines()
              if line.strip()]
    listing, suites = rn.suite_listing(binary)
    shown = rn.run_binary(binary, "reference", "show")
    version = re.search(r"shipped reference (\S+):", shown).group(1)
    reference = {}
    for line in shown.splitlines():
        m = re.match(r"(\S+)\s+(\d+)\s+J_ref = (\S+)\s+J\* = (\S+)\s+± (\S+)\s+ρ\* = .*key (\S+)",
                     line)
        if m:
            reference[(m.group(1), int(m.group(2)))] = {
                "J_ref": float(m.group(3)), "J_star": float(m.group(4)),
                "precision": float(m.group(5)), "key": m.group(6)}
    expect(len(tuners) >= 1 and listing and reference, "the binary's listings could not be read")
    info_cache = {}

    def info(problem, instance):
        if (problem, instance) not in info_cache:
            out = rn.run_binary(binary, "instance", "--problem", problem, "--instance",
                                str(instance), "--json", "--repetitions", "1")
            info_cache[(problem, instance)] = json.loads(out)["repetitions"][0]
        return info_cache[(problem, instance)]

    def check_instances(where, m, base_of):
        expect(m["reference_version"] == version,
               f"{where}: made on reference {m['reference_version']}, this build ships {version}")
        for inst in m["instances"]:
            p, i = inst["problem"], inst["instance"]
            ref = reference.get((base_of(p), i))
            if not expect(ref is not None, f"{where}: {p} instance {i} has no shipped reference"):
                continue
            expect(inst["instance_key"] == ref["key"],
                   f"{where}: {p} instance {i} has key {inst['instance_key']}, this build's is "
                   f"{ref['key']} (the instance changed: rerun the results)")
            expect(close(inst["J_ref"], ref["J_ref"], 1e-5) and
                   close(inst["J_star"], ref["J_star"], 1e-9) and
                   close(inst["precision"], ref["precision"], 0.05),
                   f"{where}: {p} instance {i} was graded on J_ref {inst['J_ref']}, J* "
                   f"{inst['J_star']}, this build's reference has {ref}")

    # 2a. the default suite run
    d = rn.folder("suite-default")
    m = rn.manifest(d)
    where = rn.DATASETS["suite-default"]["folder"]
    expect(sorted(m["tuners"]) == sorted(tuners),
           f"{where}: made by tuners {m['tuners']}, this build has {tuners}")
    default = suites["default"]
    stated = rn.DATASETS["suite-default"]["runs"][""]
    stated_problems = stated[stated.index("--problems") + 1].split(",")
    expect(m["problems"] == stated_problems,
           f"{where}: holds problems {m['problems']}, the README's command names {stated_problems}")
    unknown = [p for p in m["problems"] if p not in listing]
    expect(not unknown, f"{where}: problems {unknown} are not in this build's suite")
    expect(len(listing) == default["problems"],
           f"`tunebench problems` lists {len(listing)} problems, the default suite has "
           f"{default['problems']}")
    expect(sorted({i["instance"] for i in m["instances"]}) == default["instances"],
           f"{where}: instances differ from the default suite's {default['instances']}")
    expect(m["repetitions"] == default["repetitions"],
           f"{where}: {m['repetitions']} repetitions, the default suite has {default['repetitions']}")
    expect(len(m["instances"]) == len(m["problems"]) * len(default["instances"]),
           f"{where}: not every problem × instance is in the manifest")
    bases = sorted((p for p in listing if rn.noise_label(listing[p][2]) == "noise-free"),
                   key=len, reverse=True)

    def base_of(p):
        return next(b for b in bases if p == b or p.startswith(b + "-"))

    check_instances(where, m, base_of)
    for inst in m["instances"]:
        if inst["instance"] != 1:
            continue
        now = info(inst["problem"], 1)
        expect(now["dimension"] == listing[inst["problem"]][1] and
               now["budget"] == m["budget_per_gain"] * now["dimension"],
               f"{where}: {inst['problem']}'s budget is {m['budget_per_gain']} per gain, "
               f"this build's suite gives {now['budget']} for {now['dimension']} gains")
        expect(now["noise_sigma"] == inst["noise_sigma"] and now["lambda"] == inst["lambda"],
               f"{where}: {inst['problem']} was run with σ {inst['noise_sigma']}, λ "
               f"{inst['lambda']}; this build has σ {now['noise_sigma']}, λ {now['lambda']}")

    # 2b. the state of the art on the paper's problem
    for sub in rn.DATASETS["paper-sota"]["runs"]:
        sd = rn.folder("paper-sota") / sub
        where = f"{rn.DATASETS['paper-sota']['folder']}/{sub}"
        ms = rn.manifest(sd)
        expect(ms["tuners"] == rn.SOTA_TUNERS,
               f"{where}: made by {ms['tuners']}, the README's command names {rn.SOTA_TUNERS}")
        missing = [t for t in ms["tuners"] if t not in tuners]
        expect(not missing, f"{where}: tuners {missing} are not in this build")
        expect(ms["problems"] == ["config"] and ms["repetitions"] == 10 and ms["budget"] == 100,
               f"{where}: not the README's compare (config's problem, 10 repetitions, budget 100)")
        check_instances(where, ms, lambda p: "paper")
        with open(sd / "config.toml", "rb") as f:
            cfg = tomllib.load(f)
        sigma = ms["instances"][0]["noise_sigma"]
        expect((sigma > 0) == (sub != "noise-free") and
               (sub == "noise-free" or sub == f"noise-{cfg['compare']['noise_fraction'] * 100:.0f}"),
               f"{where}: noise σ {sigma} does not match the folder's name")
    print(f"readme_numbers: manifests checked against the build ({time.time() - start:.1f} s)")

    # 3. rerun what is cheap
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        datasets = ["reproduction", "suite-default"]
        if os.environ.get("TUNEBENCH_README_FULL") == "1":
            datasets.append("paper-sota")
        for name in datasets:
            spec = rn.DATASETS[name]
            for sub, args in spec["runs"].items():
                out = tmp / name / (sub or "out")
                t0 = time.time()
                r = subprocess.run([str(binary), *args, "--out", str(out),
                                    "--truth-dir", str(tmp / "truth")],
                                   cwd=ROOT, capture_output=True, text=True)
                if not expect(r.returncode == 0, f"{name}: `tunebench {' '.join(args)}` failed:\n"
                              + r.stdout[-2000:] + r.stderr[-2000:]):
                    continue
                committed = rn.ROOT / spec["folder"] / sub
                for f in spec["files"]:
                    if f == "manifest.json":
                        continue  # times, host and commit
                    fresh = (out / (f[:-3] if f.endswith(".gz") else f)).read_bytes()
                    kept = (gzip.decompress((committed / f).read_bytes()) if f.endswith(".gz")
                            else (committed / f).read_bytes())
                    if f in ("SUMMARY.md", "REPORT.md"):  # line 3: date, commit, wall time
                        fresh = b"\n".join(fresh.split(b"\n")[3:])
                        kept = b"\n".join(kept.split(b"\n")[3:])
                    if name == "paper-sota":  # runs made now: their times are this run's
                        fresh, kept = untimed(f, fresh), untimed(f, kept)
                    expect(fresh == kept, f"{spec['folder']}/{sub}/{f} is not what this build makes "
                           f"(rerun: /usr/bin/python3 scripts/readme_numbers.py --rerun {name})")
                print(f"readme_numbers: {name} {sub} rerun and compared ({time.time() - t0:.1f} s)")

    # 4. docs quoting the reference
    tuners_md = (ROOT / "docs" / "tuners.md").read_text(encoding="utf-8")
    m = re.search(r"its J\* over instances 1–5 are ([\d.]+), ([\d.]+), ([\d.]+), ([\d.]+) and "
                  r"([\d.]+)", tuners_md)
    if expect(m is not None, "docs/tuners.md no longer quotes the PUMA 560's J* in the form "
              "this test reads (update tests/readme_numbers_test.py)"):
        for i, text in enumerate(m.groups(), start=1):
            shipped = reference[("puma560-joints", i)]["J_star"]
            expect(f"{shipped:.{len(text.split('.')[1])}f}" == text,
                   f"docs/tuners.md quotes J* = {text} for puma560-joints instance {i}, "
                   f"the shipped reference has {shipped}")

    m = re.search(r"References: the shipped file \((v\d+)\)", tuners_md)
    if expect(m is not None, "docs/tuners.md no longer names the shipped reference's version in "
              "the form this test reads (update tests/readme_numbers_test.py)"):
        expect(m.group(1) == version, f"docs/tuners.md names reference {m.group(1)}, this build "
               f"ships {version}")

    # 5. the suite's and compare's sizes quoted in the README's command examples
    readme = rn.README.read_text(encoding="utf-8")
    m = re.search(r"compare --suite default\s+# (\d+) problems × instances (\d+)–(\d+), (\d+) "
                  r"experiments per gain", readme)
    if expect(m is not None, "README.md no longer describes `compare --suite default` in the form "
              "this test reads (update tests/readme_numbers_test.py)"):
        quoted = [int(v) for v in m.groups()]
        actual = [default["problems"], default["instances"][0], default["instances"][-1],
                  rn.manifest(rn.folder("suite-default"))["budget_per_gain"]]
        expect(quoted == actual and default["instances"] == list(range(actual[1], actual[2] + 1)),
               f"README.md says the default suite is {quoted} (problems, instances, experiments "
               f"per gain); this build's is {actual}")
    m = re.search(r"build/tunebench compare\s+# every tuner, (\d+) reps, (\d+) experiments", readme)
    config = rn.run_binary(binary, "simulate", "--print-config")
    section = config[config.index("[compare]"):]
    reps = int(re.search(r"^repetitions = (\d+)", section, re.M).group(1))
    budget = int(re.search(r"^budget = (\d+)", section, re.M).group(1))
    if expect(m is not None, "README.md no longer describes the default `compare` in the form this "
              "test reads (update tests/readme_numbers_test.py)"):
        expect([int(v) for v in m.groups()] == [reps, budget],
               f"README.md says `compare` runs {m.groups()} repetitions and experiments; the "
               f"defaults are {reps} and {budget}")

    took = time.time() - start
    if failures:
        print(f"readme_numbers: {len(failures)} failures ({took:.1f} s)")
        return 1
    print(f"readme_numbers: passed in {took:.1f} s")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit("usage: readme_numbers_test.py <path to tunebench>")
    sys.exit(main(sys.argv[1]))
