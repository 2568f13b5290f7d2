"""Benchmark: HIC15 + HIC36 on a 10 kHz, 300 ms record, against the plain double-loop reference.

Run ``python benchmarks/criteria.py [--repeats 51] [--quick]``. Prints the median time of the vectorized
:func:`pedsafe.criteria.head.hic_windows` (both windows in one pass) and of the plain Python
double loop :func:`pedsafe.criteria.head.hic_bruteforce` (run once per window on the same record),
and their ratio. Both are timed in this process with ``time.perf_counter``; the values they
return are compared too.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from pedsafe.criteria.head import HIC15_WINDOW_S, HIC36_WINDOW_S, hic_bruteforce, hic_windows

SAMPLE_RATE_HZ = 10_000.0
DURATION_S = 0.300
SEED = 2019
#: Sizes of ``--quick`` (CI: seconds; its timings are not a measurement).
QUICK = {"repeats": 3}


def _record(seed: int = SEED) -> tuple[np.ndarray, np.ndarray]:
    """A head-impact-like record: a 100 g, 8 ms half-sine plus smooth random noise, g."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(round(DURATION_S * SAMPLE_RATE_HZ)) + 1) / SAMPLE_RATE_HZ
    pulse = np.where((t >= 0.1) & (t <= 0.108), 100.0 * np.sin(np.pi * (t - 0.1) / 0.008), 0.0)
    noise = np.convolve(rng.normal(size=t.size + 20), np.hanning(21) / 10.0, mode="valid")[: t.size]
    return t, np.abs(pulse + 3.0 * noise)


def _median_time(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        s = time.perf_counter()
        fn()
        times.append(time.perf_counter() - s)
    return statistics.median(times)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=51, help="repeats of the vectorized HIC (median)")
    p.add_argument("--reference-repeats", type=int, default=1, help="repeats of the double loop")
    p.add_argument("--quick", action="store_true", help="tiny sizes (CI): checks that it runs and what it reports, not its timings")
    args = p.parse_args(argv)
    if args.quick:  # the quick sizes become the defaults; options given still win
        args = p.parse_args(argv, argparse.Namespace(**QUICK))

    t, a = _record()
    windows = (HIC15_WINDOW_S, HIC36_WINDOW_S)
    hic_windows(t, a, windows)  # warm-up
    fast = _median_time(lambda: hic_windows(t, a, windows), args.repeats)
    slow = _median_time(lambda: [hic_bruteforce(t, a, w) for w in windows], args.reference_repeats)
    r_fast = hic_windows(t, a, windows)
    r_slow = [hic_bruteforce(t, a, w) for w in windows]

    print(f"record: {t.size} samples at {SAMPLE_RATE_HZ:g} Hz ({DURATION_S * 1e3:g} ms)")
    for rf, rs in zip(r_fast, r_slow, strict=True):
        print(f"  HIC{rf.window * 1e3:.0f} = {rf.value:.4f} [{rf.t1 * 1e3:.2f}, {rf.t2 * 1e3:.2f}] ms"
              f"  (double loop {rs.value:.4f}, rel diff {abs(rf.value - rs.value) / rs.value:.1e})")
    print(f"vectorized hic_windows, HIC15 + HIC36: {fast * 1e3:.3f} ms (median of {args.repeats})")
    print(f"plain double loop, HIC15 + HIC36:      {slow * 1e3:.1f} ms (median of {args.reference_repeats})")
    print(f"ratio (double loop / vectorized):      {slow / fast:.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
