#!/usr/bin/python3
"""Peer comparison of the Parzen prior against scikit-learn (Debian's python3-sklearn).

Same data for both: `prior_bench --export_dir` writes the walking-like training sets (N = 480,
10,000, 100,000; 12-D), their priors (sigma = max nearest-neighbour distance) and query poses. This
script then
  - times sklearn KernelDensity(kernel="gaussian", bandwidth=sigma, rtol=0, atol=0).score_samples,
    one query per call (as a tracker calls) and as one batch;
  - checks our `legtrack-prior eval` results against it (log-density) and against a numpy
    brute-force log-density and gradient (every 20th query);
  - times sklearn NearestNeighbors (2 neighbours on the distinct samples) for sigma and compares
    the value with ours;
  - runs prior_bench for our per-query and sigma times (CPU time, one thread);
and prints a Markdown table. Usage:

    /usr/bin/python3 bench/prior_peer_sklearn.py --bin build/bin [--work /tmp/prior_peer]
"""
import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np
from sklearn.neighbors import KernelDensity, NearestNeighbors

SIZES = (480, 10000, 100000)


def read_csv(path, drop=()):
    # Our CSVs may start with '#' comment lines (a prior's samples: "# legtrack training set: ...").
    with open(path) as f:
        lines = [line for line in f if not line.lstrip().startswith("#")]
    header = lines[0].strip().split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    keep = [i for i, h in enumerate(header) if h not in drop]
    return [header[i] for i in keep], data[:, keep]


def read_sigma(prior_yaml):
    with open(prior_yaml) as f:
        for line in f:
            if line.startswith("sigma:"):
                return float(line.split(":", 1)[1])
    raise SystemExit(f"{prior_yaml}: no sigma")


def numpy_log_density_and_gradient(x_train, sigma, q):
    d2 = ((x_train - q) ** 2).sum(axis=1)
    e = -d2 / (2 * sigma * sigma)
    m = e.max()
    w = np.exp(e - m)
    s = w.sum()
    d = x_train.shape[1]
    log_p = m + np.log(s) - np.log(len(x_train)) - 0.5 * d * np.log(2 * np.pi * sigma * sigma)
    grad = (w[:, None] * (x_train - q)).sum(axis=0) / s / (sigma * sigma)
    return log_p, grad


def timed(fn, repeat=1):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return best, out


def our_benchmarks(bench):
    out = subprocess.run(
        [bench, "--benchmark_filter=BM_(LogDensityAndGradient/[0-9]+/[013]|LogDensity/|Batch|Sigma)",
         "--benchmark_format=json", "--benchmark_min_time=0.3"],
        check=True, capture_output=True, text=True).stdout
    results = {}
    for b in json.loads(out)["benchmarks"]:
        scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
        entry = {"cpu_s": b["cpu_time"] * scale, "label": b.get("label", "")}
        if "items_per_second" in b:
            entry["per_item_s"] = 1.0 / b["items_per_second"]
        results[b["name"]] = entry
    return results


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bin", default="build/bin", help="folder with prior_bench and legtrack-prior")
    parser.add_argument("--work", default="/tmp/legtrack_prior_peer", help="scratch folder for the exported data")
    parser.add_argument("--single-queries", type=int, default=100, help="queries timed one per call (sklearn)")
    args = parser.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.makedirs(args.work, exist_ok=True)
    bench = os.path.join(args.bin, "prior_bench")
    tool = os.path.join(args.bin, "legtrack-prior")
    subprocess.run([bench, f"--export_dir={args.work}"], check=True)
    ours = our_benchmarks(bench)

    rows = []
    for n in SIZES:
        prior = os.path.join(args.work, f"prior_{n}.yaml")
        names, x_train = read_csv(os.path.join(args.work, f"prior_{n}.samples.csv"), drop=("trial",))
        _, queries = read_csv(os.path.join(args.work, f"queries_{n}.csv"))
        sigma = read_sigma(prior)
        result_csv = os.path.join(args.work, f"ours_{n}.csv")
        subprocess.run([tool, "--quiet", "eval", prior, os.path.join(args.work, f"queries_{n}.csv"), "--out", result_csv],
                       check=True)
        _, our_result = read_csv(result_csv)

        kde = KernelDensity(kernel="gaussian", bandwidth=sigma, rtol=0.0, atol=0.0).fit(x_train)
        k = min(args.single_queries, len(queries))
        t_single, single = timed(lambda: np.array([kde.score_samples(queries[i:i + 1])[0] for i in range(k)]))
        t_batch, batch = timed(lambda: kde.score_samples(queries))
        log_error = np.abs(batch - our_result[:, 0]).max()
        grad_error = 0.0
        exact_log_error = 0.0
        for i in range(0, len(queries), max(1, len(queries) // 50)):
            log_p, g = numpy_log_density_and_gradient(x_train, sigma, queries[i])
            exact_log_error = max(exact_log_error, abs(log_p - our_result[i, 0]))
            grad_error = max(grad_error, np.abs(g - our_result[i, 1:]).max() / max(1.0, np.abs(g).max()))

        distinct = np.unique(x_train, axis=0)
        t_nn, (dist, _) = timed(lambda: NearestNeighbors(n_neighbors=2).fit(distinct).kneighbors(distinct))
        sk_sigma = dist[:, 1].max()

        ours_culled = ours[f"BM_LogDensityAndGradient/{n}/3"]
        ours_brute = ours[f"BM_LogDensityAndGradient/{n}/0"]
        ours_trunc = ours[f"BM_LogDensityAndGradient/{n}/1"]
        ours_logd = ours[f"BM_LogDensity/{n}/2"]
        ours_batch = ours[f"BM_Batch/{n}"]
        ours_sigma = ours[f"BM_Sigma/{n}"]
        rows.append({
            "N": n, "sigma": sigma,
            "sk_single_us": 1e6 * t_single / k, "sk_batch_us": 1e6 * t_batch / len(queries),
            "our_logd_us": 1e6 * ours_logd["cpu_s"], "our_logd_label": ours_logd["label"],
            "our_brute_us": 1e6 * ours_brute["cpu_s"], "our_trunc_us": 1e6 * ours_trunc["cpu_s"],
            "our_culled_us": 1e6 * ours_culled["cpu_s"],
            "our_batch_us": 1e6 * ours_batch["per_item_s"], "our_batch_label": ours_batch["label"],
            "log_error": log_error, "exact_log_error": exact_log_error, "grad_error": grad_error,
            "sk_sigma_s": t_nn, "our_sigma_s": ours_sigma["cpu_s"], "sigma_diff": abs(sk_sigma - sigma),
        })

    print("\nOne thread, CPU time per query (us); 12-D walking-like data; queries drawn from the density.\n")
    print("| N | sklearn score_samples, 1/call | sklearn, batch of 1000 | ours log p, 1/call (auto) | "
          "ours log p + grad: brute force | FLANN radius | block culled | ours batch (auto) | "
          "speed-up 1/call | max abs diff log p (sklearn) | max abs diff log p (numpy) | max rel diff grad (numpy) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['N']:,} | {r['sk_single_us']:.1f} | {r['sk_batch_us']:.1f} | {r['our_logd_us']:.2f} "
              f"({r['our_logd_label']}) | {r['our_brute_us']:.2f} | {r['our_trunc_us']:.2f} | {r['our_culled_us']:.2f} | "
              f"{r['our_batch_us']:.2f} ({r['our_batch_label']}) | {r['sk_single_us'] / r['our_logd_us']:.0f}x | "
              f"{r['log_error']:.1e} | {r['exact_log_error']:.1e} | {r['grad_error']:.1e} |")
    print("\nKernel width (max nearest-neighbour distance of the distinct samples), CPU seconds.\n")
    print("| N | sigma (rad) | sklearn NearestNeighbors | ours (FLANN) | abs diff |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['N']:,} | {r['sigma']:.6f} | {r['sk_sigma_s']:.3f} | {r['our_sigma_s']:.3f} | {r['sigma_diff']:.1e} |")
    worst = max(r["log_error"] for r in rows)
    return 0 if worst <= 1e-6 else 1


if __name__ == "__main__":
    sys.exit(main())
