#!/usr/bin/python3
"""Checks tunebench's outputs against tests/golden/values.json (for tests/cli_test.sh).

Each subcommand reads one output file of the program, compares its numbers with the golden
values to the file's rel_tol (1e-9 relative), prints what it compared and exits 1 on a mismatch.
The trace check recomputes Sy = 1/(2N) Σ y_k² and Sw = 1/(2N) Σ w_k² from the CSV itself with
math.fsum (an independent summation of the program's own output), then J = Sy + λ Sw.

  check.py simulate-json OUT.json POINT       canonical point POINT: J, J_tracking, J_effort, λ
  check.py swinging-json OUT.json POINT       the h = 2 scenario's point POINT: J and λ
  check.py trace-csv TRACE.csv OUT.json       Sy, Sw, J of the trace at point 0, and its row k
  check.py ift-iterations ITERATIONS.csv VARIANT   ρ1 and ∇J(ρ0) of the first IFT step
  check.py manifest-lambda MANIFEST.json      a run's λ
"""
import csv
import json
import math
import os
import sys

GOLDEN = json.load(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "values.json")))
REL = GOLDEN["rel_tol"]
failures = 0


def near(name, got, want, rel=REL):
    global failures
    ok = got is not None and abs(got - want) <= rel * abs(want)
    print(f"{'ok' if ok else 'MISMATCH'}: {name}: got {got!r}, expected {want!r} (rel_tol {rel})")
    if not ok:
        failures += 1


def canonical_J(point):
    lam = GOLDEN["canonical"]["lambda"]["value"]
    return point["Sy"] + lam * point["Sw"]


def simulate_json(path, index):
    out = json.load(open(path))
    point = GOLDEN["canonical"]["points"][int(index)]
    gains = [out["gains"]["kp"], out["gains"]["kd"]]
    if gains != point["gains"]:
        sys.exit(f"{path}: gains {gains}, expected the golden point's {point['gains']}")
    near("lambda", out["lambda"], GOLDEN["canonical"]["lambda"]["value"])
    near("J_tracking (Sy)", out["J_tracking"], point["Sy"])
    near("J_effort (Sw)", out["J_effort"], point["Sw"])
    near("J = Sy + λ Sw", out["J"], canonical_J(point))


def swinging_json(path, index):
    out = json.load(open(path))
    golden = GOLDEN["swinging_link"]
    point = golden["points"][int(index)]
    gains = [out["gains"][k] for k in ("kp_1", "kd_1", "kp_2", "kd_2")]
    if gains != point["gains"]:
        sys.exit(f"{path}: gains {gains}, expected the golden point's {point['gains']}")
    near("h = 2 lambda", out["lambda"], golden["lambda"]["value"])
    near("h = 2 J", out["J"], point["J"])
    near("h = 2 J_tracking", out["J_tracking"], point["Sy"])
    near("h = 2 J_effort", out["J_effort"], point["Sw"])


def trace_csv(path, json_path):
    point = GOLDEN["canonical"]["points"][0]
    row_golden = GOLDEN["canonical"]["trace_row"]
    if row_golden["gains"] != point["gains"]:
        sys.exit("values.json: the trace row is not at point 0's gains")
    rows = list(csv.DictReader(open(path)))
    n = len(rows)
    sy = math.fsum(float(r["y"]) ** 2 for r in rows) / (2 * n)
    sw = math.fsum(float(r["w"]) ** 2 for r in rows) / (2 * n)
    near("Sy summed from the trace CSV", sy, point["Sy"])
    near("Sw summed from the trace CSV", sw, point["Sw"])
    # The program's own J against the one recomputed here from its trace.
    out = json.load(open(json_path))
    near("simulate's J against J from its trace CSV", out["J"], sy + out["lambda"] * sw, 1e-12)
    k = row_golden["k"]
    row = rows[k]
    if int(row["k"]) != k:
        sys.exit(f"{path}: row {k} has k = {row['k']}")
    for name, want in row_golden["values"].items():
        near(f"trace row {k} {name}", float(row[name]), want)


def ift_iterations(path, variant):
    golden = GOLDEN["ift_first_step"]
    rows = list(csv.DictReader(open(path)))
    r0, r1 = rows[0], rows[1]
    near("ρ0 kp", float(r0["kp"]), golden["rho0"][0], 0)
    near("ρ0 kd", float(r0["kd"]), golden["rho0"][1], 0)
    g = golden[variant]
    near(f"{variant} ρ1 kp", float(r1["kp"]), g["rho1"][0])
    near(f"{variant} ρ1 kd", float(r1["kd"]), g["rho1"][1])
    near(f"{variant} ∇J(ρ0) kp", float(r1["grad_kp"]), g["gradient"][0])
    near(f"{variant} ∇J(ρ0) kd", float(r1["grad_kd"]), g["gradient"][1])


def manifest_lambda(path):
    near("manifest lambda", json.load(open(path))["lambda"], GOLDEN["canonical"]["lambda"]["value"])


COMMANDS = {"simulate-json": simulate_json, "swinging-json": swinging_json, "trace-csv": trace_csv,
            "ift-iterations": ift_iterations, "manifest-lambda": manifest_lambda}

if __name__ == "__main__":
    if len(sys.argv) < 3 or sys.argv[1] not in COMMANDS:
        sys.exit(__doc__)
    COMMANDS[sys.argv[1]](*sys.argv[2:])
    sys.exit(1 if failures else 0)
