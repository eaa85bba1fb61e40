#!/usr/bin/env python3
"""Two SciPy optimisers as tunebench tuners: Nelder–Mead (scipy.optimize.minimize) and DIRECT
(scipy.optimize.direct), each tuning one suite instance through the tunebench module.

    PYTHONPATH=build/python /usr/bin/python3 examples/scipy_tuner.py --problem paper --instance 1 --out records
    build/tunebench compare --suite default --problems paper --instances 1 --external records

Both search the log gains (as the native tuners do), map them to gains with the instance's own
from_search (the same exp bits as a native tuner), and stop when the budget is spent.
"""
import argparse

import numpy as np
from scipy import optimize

import tunebench


class Spent(Exception):
    """The budget is spent: stop the optimiser."""


def objective(run):
    def f(x):
        if run.left == 0:
            raise Spent()
        return run.evaluate(run.from_search(np.asarray(x, dtype=float)))
    return f


def nelder_mead(run):
    lo, hi = run.to_search(run.lower), run.to_search(run.upper)
    try:
        result = optimize.minimize(objective(run), run.to_search(run.rho0), method="Nelder-Mead",
                                   bounds=list(zip(lo, hi)),
                                   options={"maxfev": run.budget, "xatol": 1e-6, "fatol": 1e-12})
        run.recommend(run.from_search(result.x))
    except Spent:
        pass  # without a recommendation, the best measured point is the run's


def direct(run):
    lo, hi = run.to_search(run.lower), run.to_search(run.upper)
    try:
        result = optimize.direct(objective(run), list(zip(lo, hi)), maxfun=run.budget, locally_biased=True)
        run.recommend(run.from_search(result.x))
    except SystemError as e:  # SciPy's DIRECT wraps the callback's exception
        if not isinstance(e.__cause__, Spent):
            raise


TUNERS = {"scipy-neldermead": nelder_mead, "scipy-direct": direct}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="paper")
    parser.add_argument("--instance", type=int, default=1)
    parser.add_argument("--repetitions", type=int, default=1)
    parser.add_argument("--budget", type=int, default=None, help="default: the suite's (50 x gains)")
    parser.add_argument("--tuners", default=",".join(TUNERS))
    parser.add_argument("--out", default="records")
    args = parser.parse_args()
    for name in args.tuners.split(","):
        for r in range(args.repetitions):
            run = tunebench.Instance(args.problem, instance=args.instance, repetition=r, tuner=name,
                                     budget=args.budget)
            TUNERS[name](run)
            print(f"{name} repetition {r}: {run.used} experiments -> {run.write_record(args.out)}")


if __name__ == "__main__":
    main()
