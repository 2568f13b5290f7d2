"""Benchmark: peak memory of ``pedsafe criteria`` on a large CSV, as a multiple of the file size.

Run ``python benchmarks/criteria_memory.py --mb 173``. Writes a CSV of about that many MB by
repeating the bundled example record (82 columns, 10 kHz) with its time shifted, then runs
``pedsafe criteria FILE --json`` in a fresh process that first imports everything the command
needs and records its resident memory (the baseline), and reports the peak resident memory
(``VmHWM`` of ``/proc/self/status``: the high-water mark of this process image; ``getrusage``'s
``ru_maxrss`` is not used because Linux carries it over from the parent across ``exec``) above that
baseline divided by the file size. The acceptance
bound is 3 (docs/channels.md, "Large files"). ``--python`` runs another interpreter or checkout
(e.g. ``PYTHONPATH=/path/to/old/src``) for a comparison on the same file. ``--json`` prints the
measurements as JSON; ``--quick`` (what CI runs) uses a 25 MB file.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

#: Peak memory above the baseline allowed per byte of input (issue acceptance).
BOUND = 3.0
#: Sizes of ``--quick`` (CI: seconds). Smaller files are dominated by fixed costs (4.7 x at 5 MB).
QUICK = {"mb": 25.0}

_MEASURE = r"""
import json, sys
import psutil
from pedsafe.cli import register_commands, app
register_commands()
import pedsafe.criteria, pedsafe.signals.readers, pedsafe.metrics  # the command's own imports
base = psutil.Process().memory_info().rss
sys.argv = ["pedsafe", "criteria", sys.argv[1], "--json"]
code = 0
try:
    app()
except SystemExit as exc:
    code = exc.code or 0
with open("/proc/self/status") as fh:
    peak = next(int(line.split()[1]) * 1024 for line in fh if line.startswith("VmHWM:"))
print(json.dumps({"baseline_bytes": base, "peak_bytes": peak, "exit": code}), file=sys.stderr)
"""


def write_large_csv(path: Path, target_mb: float) -> int:
    """Repeat the example record (time shifted) until the file has ``target_mb`` MB; return bytes."""
    from pedsafe.cli.criteria import example_path

    lines = example_path().read_text(encoding="utf-8").splitlines()
    header, body = lines[0], [ln for ln in lines[1:] if ln.strip()]
    times = [float(ln.split(",", 1)[0]) for ln in body]
    rests = [ln.split(",", 1)[1] for ln in body]
    dt = times[1] - times[0]
    span = times[-1] - times[0] + dt
    target = int(target_mb * 1e6)
    size = 0
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(header + "\n")
        size += len(header) + 1
        k = 0
        while size < target:
            chunk = "".join(f"{t + k * span:.4f},{r}\n" for t, r in zip(times, rests, strict=True))
            fh.write(chunk)
            size += len(chunk)
            k += 1
    return path.stat().st_size


def measure(path: Path, python: str = sys.executable, env: dict | None = None) -> dict:
    res = subprocess.run([python, "-c", _MEASURE, str(path)], capture_output=True, text=True, env=env)
    last = res.stderr.strip().splitlines()[-1] if res.stderr.strip() else ""
    try:
        out = json.loads(last)
    except json.JSONDecodeError:
        raise SystemExit(f"measurement failed (exit {res.returncode}):\n{res.stderr[-2000:]}") from None
    size = path.stat().st_size
    out.update(file_bytes=size, ratio=(out["peak_bytes"] - out["baseline_bytes"]) / size, stdout_ok=res.returncode == 0)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mb", type=float, default=173.0, help="file size, MB (the issue's case: 173)")
    ap.add_argument("--pythonpath", default=None, help="PYTHONPATH of a second run to compare (e.g. an old checkout's src)")
    ap.add_argument("--json", action="store_true", help="print the measurements as JSON")
    ap.add_argument("--quick", action="store_true", help="a 25 MB file (CI)")
    args = ap.parse_args(argv)
    if args.quick:  # the quick sizes become the defaults; options given still win
        args = ap.parse_args(argv, argparse.Namespace(**QUICK))
    with tempfile.TemporaryDirectory(prefix="pedsafe-mem-") as tmp:
        path = Path(tmp) / "large.csv"
        size = write_large_csv(path, args.mb)
        runs = {"this checkout": measure(path)}
        if args.pythonpath:
            env = dict(os.environ, PYTHONPATH=args.pythonpath)
            runs[f"PYTHONPATH={args.pythonpath}"] = measure(path, env=env)
    if args.json:
        print(json.dumps({"file_bytes": size, "bound": BOUND, "runs": runs}, indent=2))
        return 0
    print(f"file: {size / 1e6:.1f} MB")
    for name, r in runs.items():
        print(f"{name}: baseline {r['baseline_bytes'] / 1e6:.0f} MB, peak {r['peak_bytes'] / 1e6:.0f} MB, "
              f"peak above baseline {r['ratio']:.2f} x the file size (bound {BOUND:g}), exit {r['exit']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
