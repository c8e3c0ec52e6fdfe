"""The main job until the four-speed study exists: the lumped pantograph crossing 100 m of
busbar at 20, 40, 60 and 80 km/h; prints the contact-force statistics and writes each run's
results (NetCDF) and summary (JSON) under --out."""

from __future__ import annotations

import argparse
import os
import sys

from pcsim.cli import main as pcsim_main
from pcsim.io import read_summary

HERE = os.path.dirname(os.path.abspath(__file__))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", default="out/demo")
    ap.add_argument("--config", default=os.path.join(HERE, "oscillator_multispan.toml"))
    args = ap.parse_args()
    rows = []
    for v in (20, 40, 60, 80):
        out = os.path.join(args.out, f"v{v:02d}")
        code = pcsim_main(["run", args.config, "--out", out, "--quiet", "--overwrite",
                           "--set", f"load.speed_kmh={v}.0"])
        s = read_summary(os.path.join(out, "summary.json"))
        cf = s.get("contact_force") or {}
        rows.append((v, s["status"], cf, s["wall_time_s"], s["solver_stats"]))
        if code != 0:
            print(f"{v} km/h: {s['status']}: {s['message']}", file=sys.stderr)
    print("\nLumped pantograph on 100 m of busbar (examples/oscillator_multispan.toml)")
    print(f"{'km/h':>5} {'status':>7} {'mean N':>8} {'SD N':>7} {'max N':>7} {'min N':>7} "
          f"{'loss %':>6} {'steps':>7} {'wall s':>7}")
    for v, st, cf, wall, ss in rows:
        print(f"{v:5d} {st:>7} {cf.get('mean', float('nan')):8.2f} {cf.get('std', float('nan')):7.2f} "
              f"{cf.get('max', float('nan')):7.2f} {cf.get('min', float('nan')):7.2f} "
              f"{cf.get('loss_percent', float('nan')):6.2f} {ss.get('steps', 0):7d} {wall:7.2f}")
    print(f"\nresults: {os.path.abspath(args.out)}/v*/results.nc, summary.json")
    return 0 if all(r[1] == "ok" for r in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
