#!/usr/bin/env python3
"""lbmpy / pystencils D2Q9 or D3Q19 stream-collide throughput benchmark (MLUPS).

Copied from ../shared/peers/lbmpy_bench.py and extended: --target picks the instruction set
(the shared copy always generates AVX-512, which a machine without it cannot run); auto takes
AVX-512 where /proc/cpuinfo lists avx512f, AVX2 otherwise.

For each configuration (operator x precision x domain size x threads) it
generates a D2Q9 pull-scheme, two-lattice (src/dst) stream-collide kernel
with lbmpy, compiles it with pystencils' CPU JIT (g++ -Ofast -march=native
-fopenmp, AVX-512 intrinsics from pystencils' vectoriser, OpenMP with a fixed
thread count), and runs it on a fully periodic N x N domain.

Two timings are taken per configuration:
  step   : lbmpy's own LatticeBoltzmannStep time loop (periodic ghost-layer
           sync via pystencils data handling + kernel + swap) timed with
           pystencils' TimeLoop.benchmark_run. This is a full periodic step.
  kernel : the compiled stream-collide kernel alone, called in a Python
           loop with src/dst swapped (no ghost sync), i.e. the kernel's
           raw throughput.
Each timing runs enough steps to take >= --min-time seconds and is repeated
--reps times; the median is reported (min and max also printed). Before each
repetition the script waits for the machine to be quiet, and it re-runs a
repetition during which other processes used > 0.1 core (printed as
foreign=/retries=; CONTAMINATED if it never got a clean run).

Usage (from this directory):
  .venv/bin/python lbmpy_bench.py                       # full matrix
  .venv/bin/python lbmpy_bench.py --ops srt --sizes 1024 --prec f64 --threads 1
  .venv/bin/python lbmpy_bench.py --json results/lbmpy.json
Prints one line per configuration; MLUPS = N*N*steps / seconds / 1e6.
"""
import argparse
import json
import os
import platform
import sys
import time
import warnings

import numpy as np
import sympy as sp

warnings.filterwarnings("ignore")
# keep pystencils' JIT (appdirs -> $XDG_CACHE_HOME) and joblib caches inside this
# folder's build/ (git-ignored) instead of ~/.cache
os.environ.setdefault("XDG_CACHE_HOME", os.path.join(os.path.dirname(os.path.abspath(__file__)), "build", "cache"))
os.environ.setdefault("PYSTENCILS_CACHE_DIR", os.path.join(os.environ["XDG_CACHE_HOME"], "pystencils"))

import pystencils as ps  # noqa: E402
from pystencils import CreateKernelConfig, Target  # noqa: E402
import lbmpy  # noqa: E402
from loadguard import MAX_FOREIGN, STATS, calibrate, timed_median  # noqa: E402
import loadguard  # noqa: E402
from lbmpy import (LBMConfig, LBMOptimisation, LBStencil, LatticeBoltzmannStep,  # noqa: E402
                   Method, Stencil)

OMEGA = 1.8  # shear relaxation rate (tau ~ 0.556, nu ~ 0.0185)


STENCIL = "d2q9"


def make_lbm_config(op):
    st = LBStencil(Stencil.D3Q19 if STENCIL == "d3q19" else Stencil.D2Q9)
    if op == "srt":  # BGK
        return LBMConfig(stencil=st, method=Method.SRT, relaxation_rate=OMEGA, compressible=True)
    if op == "trt":  # second rate from magic number 3/16
        return LBMConfig(stencil=st, method=Method.TRT, relaxation_rate=OMEGA, compressible=True)
    if op == "mrt":  # weighted-orthogonal MRT, rates: shear, bulk, 3rd, 4th order
        return LBMConfig(stencil=st, method=Method.MRT, compressible=True, weighted=True,
                         relaxation_rates=[OMEGA, 1.4, 1.2, 1.1])
    if op == "kbc":  # entropic KBC-N4, second rate chosen per cell by entropy condition
        return LBMConfig(stencil=st, method=Method.TRT_KBC_N4, compressible=True,
                         zero_centered=False, entropic=True,
                         relaxation_rates=[OMEGA, sp.Symbol("omega_free")])
    if op == "cumulant":  # lbmpy's cumulant method (extra peer operator)
        return LBMConfig(stencil=st, method=Method.CUMULANT, compressible=True,
                         relaxation_rate=OMEGA)
    raise ValueError(op)


def cpu_target(name):
    if name == "auto":
        try:
            with open("/proc/cpuinfo") as f:
                name = "avx512" if "avx512f" in f.read() else "avx2"
        except OSError:
            name = "avx2"
    return {"avx512": Target.X86_AVX512, "avx2": Target.X86_AVX, "sse": Target.X86_SSE}[name]


TARGET = "auto"


def make_kernel_config(prec, threads, nt_stores):
    cfg = CreateKernelConfig(target=cpu_target(TARGET),
                             default_dtype="float64" if prec == "f64" else "float32")
    cfg.cpu.openmp.enable = True
    cfg.cpu.openmp.num_threads = threads
    cfg.cpu.vectorize.enable = True
    cfg.cpu.vectorize.assume_inner_stride_one = True
    cfg.cpu.vectorize.assume_aligned = True
    if nt_stores:
        cfg.cpu.vectorize.use_nontemporal_stores = True
    return cfg


def bench_one(op, prec, N, threads, min_time, reps, modes, nt_stores):
    t0 = time.perf_counter()
    dim = 3 if STENCIL == "d3q19" else 2
    step = LatticeBoltzmannStep(domain_size=(N,) * dim, periodicity=True, name="lbm",
                                lbm_config=make_lbm_config(op),
                                lbm_optimisation=LBMOptimisation(cse_global=True),
                                config=make_kernel_config(prec, threads, nt_stores))
    t_build = time.perf_counter() - t0
    dh = step.data_handling
    # non-trivial initial state: decaying shear wave, rho = 1
    y = (np.arange(N) + 0.5) / N
    vel = dh.cpu_arrays[step.velocity_data_name]
    inner = (slice(1, -1),) * dim
    wave = 0.02 * np.sin(2 * np.pi * y)
    if dim == 2:
        vel[inner + (0,)] = wave[None, :]
        vel[inner + (1,)] = 0.01 * np.cos(2 * np.pi * y)[:, None]
    else:
        vel[inner + (0,)] = wave[None, :, None]
        vel[inner + (1,)] = 0.01 * np.cos(2 * np.pi * y)[:, None, None]
    step.set_pdf_fields_from_macroscopic_values()
    mass0 = float(np.sum(dh.cpu_arrays[step.density_data_name][inner], dtype=np.float64))

    res = {"op": op, "stencil": STENCIL, "prec": prec, "N": N, "threads": threads, "nt_stores": nt_stores,
           "build_s": round(t_build, 2)}
    loadguard.reset()

    if "step" in modes:
        tl = step.get_time_loop()
        tl.benchmark_run(time_steps=4)  # warm-up

        def run_step(n):
            return tl.benchmark_run(time_steps=n) * n

        n = calibrate(run_step, min_time)
        med, lo, hi = timed_median(run_step, n, reps)
        cells = N ** dim * n
        res.update(step_steps=n, step_mlups=cells / med / 1e6,
                   step_mlups_min=cells / hi / 1e6, step_mlups_max=cells / lo / 1e6)
        step.post_run()
        mass1 = float(np.sum(dh.cpu_arrays[step.density_data_name][inner], dtype=np.float64))
        u = dh.cpu_arrays[step.velocity_data_name][inner]
        res["finite"] = bool(np.isfinite(u).all())
        res["mass_rel_err"] = abs(mass1 - mass0) / mass0

    if "kernel" in modes:
        kern = step._lbmKernels[0]
        a = dh.cpu_arrays[step._pdf_arr_name]
        b = dh.cpu_arrays[step._tmp_arr_name]
        sname, tname = step._pdf_arr_name, step._tmp_arr_name

        def run_kernel(n):
            ka = {sname: a, tname: b}
            kb = {sname: b, tname: a}
            t = time.perf_counter()
            for _ in range(n // 2):
                kern(**ka)
                kern(**kb)
            return time.perf_counter() - t

        run_kernel(4)
        n = calibrate(run_kernel, min_time)
        med, lo, hi = timed_median(run_kernel, n, reps)
        cells = N ** dim * n
        res.update(kernel_steps=n, kernel_mlups=cells / med / 1e6,
                   kernel_mlups_min=cells / hi / 1e6, kernel_mlups_max=cells / lo / 1e6)
    res["retries"] = STATS["retries"]
    res["worst_foreign_load"] = round(STATS["worst_foreign"], 3)
    return res


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--ops", default="srt,trt,mrt,kbc", help="srt,trt,mrt,kbc,cumulant")
    p.add_argument("--prec", default="f64,f32")
    p.add_argument("--sizes", default="256,1024,4096")
    p.add_argument("--threads", default="1,2")
    p.add_argument("--modes", default="step,kernel")
    p.add_argument("--min-time", type=float, default=2.0, help="seconds per timed repetition")
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--nt-stores", action="store_true", help="non-temporal (streaming) stores")
    p.add_argument("--json", default=None, help="append results (one JSON object per line)")
    p.add_argument("--target", default="auto", choices=["auto", "avx512", "avx2", "sse"],
                   help="instruction set of the generated kernels")
    p.add_argument("--stencil", default="d2q9", choices=["d2q9", "d3q19"],
                   help="lattice: a periodic N^2 (d2q9) or N^3 (d3q19) box")
    args = p.parse_args()
    global TARGET, STENCIL
    TARGET = args.target
    STENCIL = args.stencil

    print(f"# lbmpy {lbmpy.__version__}  pystencils {ps.__version__}  numpy {np.__version__}  "
          f"python {platform.python_version()}  cpu_count {os.cpu_count()}", flush=True)
    print(f"# {STENCIL.upper()} pull, two lattices (src/dst), periodic N^{3 if STENCIL == 'd3q19' else 2}, {cpu_target(TARGET).name} vectorised, OpenMP; "
          f"min_time {args.min_time}s x {args.reps} reps, median [min-max] MLUPS", flush=True)
    hdr = f"{'op':9s} {'prec':4s} {'N':>5s} {'thr':>3s} {'step MLUPS (median [min-max])':>32s} " \
          f"{'kernel MLUPS (median [min-max])':>32s}  check"
    print(hdr, flush=True)
    modes = args.modes.split(",")
    for op in args.ops.split(","):
        for prec in args.prec.split(","):
            for N in [int(s) for s in args.sizes.split(",")]:
                for thr in [int(t) for t in args.threads.split(",")]:
                    try:
                        r = bench_one(op, prec, N, thr, args.min_time, args.reps, modes, args.nt_stores)
                    except Exception as e:  # report and continue
                        print(f"{op:9s} {prec:4s} {N:5d} {thr:3d} FAILED: {type(e).__name__}: {e}",
                              flush=True)
                        continue

                    def fmt(k):
                        if k + "_mlups" not in r:
                            return f"{'-':>32s}"
                        return f"{r[k + '_mlups']:9.1f} [{r[k + '_mlups_min']:7.1f}-{r[k + '_mlups_max']:7.1f}]" \
                               .rjust(32)
                    chk = ""
                    if "finite" in r:
                        chk = f"finite={r['finite']} dmass={r['mass_rel_err']:.1e} "
                    chk += f"foreign={r['worst_foreign_load']:.2f} retries={r['retries']}"
                    if r["worst_foreign_load"] > MAX_FOREIGN:
                        chk += " CONTAMINATED"
                    print(f"{op:9s} {prec:4s} {N:5d} {thr:3d} {fmt('step')} {fmt('kernel')}  {chk}",
                          flush=True)
                    if args.json:
                        os.makedirs(os.path.dirname(os.path.abspath(args.json)), exist_ok=True)
                        with open(args.json, "a") as f:
                            f.write(json.dumps(r) + "\n")


if __name__ == "__main__":
    sys.exit(main())
