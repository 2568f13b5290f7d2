"""Write the bundled example record ``src/pedsafe/data/examples/pedestrian_40kph.csv``.

The record and its closed-form metrics are :mod:`pedsafe.signals.example` (a SYNTHETIC, analytic
40 km/h impact; see that module and ``src/pedsafe/data/examples/README.md``). Run from the
repository root::

    python benchmarks/make_example.py [--out PATH] [--quick]

Deterministic (seed :data:`pedsafe.signals.example.SEED`): rerunning rewrites the same bytes.
``--quick`` (what CI runs) writes the record to a temporary file instead and reports whether it is
byte-for-byte the bundled one (exit 1 if not); it also reports the time taken.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

from pedsafe.signals.example import EXAMPLE_FILE, example_path, write_csv

#: The record in this checkout's source tree (not the installed package's copy).
OUT = Path(__file__).resolve().parents[1] / "src" / "pedsafe" / "data" / "examples" / EXAMPLE_FILE


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=None, help=f"file to write (default {OUT})")
    ap.add_argument("--quick", action="store_true",
                    help="write to a temporary file and compare it with the bundled record (CI)")
    args = ap.parse_args(argv)
    if args.quick and args.out is None:
        with tempfile.TemporaryDirectory(prefix="pedsafe-example-") as tmp:
            t0 = time.perf_counter()
            path = write_csv(Path(tmp) / EXAMPLE_FILE)
            wall = time.perf_counter() - t0
            same = path.read_bytes() == example_path().read_bytes()
            size = path.stat().st_size
        print(f"wrote a {size / 1e6:.2f} MB record in {wall:.2f} s; "
              f"{'same bytes as' if same else 'DIFFERS from'} the bundled {example_path()}")
        return 0 if same else 1
    t0 = time.perf_counter()
    path = write_csv(args.out if args.out is not None else OUT)
    print(f"wrote {path} ({path.stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - t0:.2f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
