"""The four-speed study (paper §4): 20, 40, 60, 80 km/h x rigid / rigid-flexible pantograph x
five seeds, in parallel, then summary.csv, plots and report.md under --out.

    PYTHONPATH=build/python python examples/four_speeds.py --out out/four_speeds
    PYTHONPATH=build/python python examples/four_speeds.py --speed 40 --model rigid

Same as `pcsim study examples/four_speeds.toml --out DIR [options]`; any further
options are passed on (--speed, --model, --seed, --workers, --report-only, --set ...).
"""

from __future__ import annotations

import argparse
import os
import sys

from pcsim.cli import main as pcsim_main

HERE = os.path.dirname(os.path.abspath(__file__))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", default="out/four_speeds")
    ap.add_argument("--config", default=os.path.join(HERE, "four_speeds.toml"))
    args, rest = ap.parse_known_args(argv)
    return pcsim_main(["study", args.config, "--out", args.out, *rest])


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
