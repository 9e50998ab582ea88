#!/usr/bin/env python3
"""Times SciPy's shift-invert eigsh on a Matrix Market affinity matrix.

Usage: eigs_vs_scipy.py L.mtx [--k 16] [--reps 3]
Prints `scipy_s MEDIAN` (wall), `scipy_cpu_s MEDIAN` (process CPU) and `scipy_values ...` (the k smallest eigenvalues, the first
being the trivial zero one for a connected mesh). Run with OMP/OPENBLAS threads = 1 for a
one-thread comparison (the shell script does).
"""
import argparse
import time

import numpy as np
import scipy.io
import scipy.sparse.linalg as sla


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mtx")
    ap.add_argument("--k", type=int, default=16)
    ap.add_argument("--reps", type=int, default=3)
    a = ap.parse_args()
    L = scipy.io.mmread(a.mtx).tocsc()
    times, cpu = [], []
    vals = None
    for _ in range(a.reps):
        t, c = time.perf_counter(), time.process_time()
        vals, vecs = sla.eigsh(L, k=a.k, sigma=-1e-8)
        times.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    times.sort()
    cpu.sort()
    vals = np.sort(vals)
    print(f"scipy_s {times[len(times) // 2]:.4f}")
    print(f"scipy_cpu_s {cpu[len(cpu) // 2]:.4f}")
    print("scipy_values " + " ".join(f"{v:.10e}" for v in vals))


if __name__ == "__main__":
    main()
