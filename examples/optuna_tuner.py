#!/usr/bin/env python3
"""Optuna's TPE sampler as a tunebench tuner: one suite instance, ask/tell, seeded from the run.

    PYTHONPATH=build/python /usr/bin/python3 examples/optuna_tuner.py --problem paper --instance 1 --out records
    build/tunebench compare --suite default --problems paper --instances 1 --external records

TPE samples each gain log-uniformly where the native tuners search log gains; the sampler's seed
is the run's (run.seed), so the run is reproducible.
"""
import argparse
import logging

import numpy as np
import optuna

import tunebench


def tpe(run):
    optuna.logging.set_verbosity(logging.WARNING)
    sampler = optuna.samplers.TPESampler(seed=run.seed % (2**32))
    study = optuna.create_study(direction="minimize", sampler=sampler)
    distributions = {name: optuna.distributions.FloatDistribution(float(lo), float(hi), log=bool(log))
                     for name, lo, hi, log in zip(run.names, run.lower, run.upper, run.log_scale)}
    study.enqueue_trial(dict(zip(run.names, map(float, run.rho0))))  # start where the natives start
    while run.left > 0:
        trial = study.ask(distributions)
        x = np.clip([trial.params[n] for n in run.names], run.lower, run.upper)
        J = run.evaluate(x)
        study.tell(trial, J if np.isfinite(J) else float("inf"))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="paper")
    parser.add_argument("--instance", type=int, default=1)
    parser.add_argument("--repetitions", type=int, default=1)
    parser.add_argument("--budget", type=int, default=None, help="default: the suite's (50 x gains)")
    parser.add_argument("--out", default="records")
    args = parser.parse_args()
    for r in range(args.repetitions):
        run = tunebench.Instance(args.problem, instance=args.instance, repetition=r, tuner="optuna-tpe",
                                 budget=args.budget)
        tpe(run)
        print(f"optuna-tpe repetition {r}: {run.used} experiments -> {run.write_record(args.out)}")


if __name__ == "__main__":
    main()
