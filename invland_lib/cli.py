"""The ``invland`` command line: fly, train, sweep, export, reproduce.

Each subcommand is a thin wrapper over a library function; ``invland <cmd> --help`` lists its
options. Heavy imports happen inside the subcommand so that ``--help`` is instant.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def _cmd_fly(args: argparse.Namespace) -> int:
    from .sim import LandingSim, fly_scripted

    out = fly_scripted(LandingSim(), args.v, args.phi, tau_trigger_s=args.tau, my_nmm=args.my)
    record = out.as_dict()
    if args.json:
        print(json.dumps(record, default=float, indent=2))
    else:
        verdict = "four-leg landing" if out.four_leg else ("two-leg landing" if out.two_leg else "failure")
        print(f"scripted landing at V = {args.v} m/s, phi = {args.phi} deg, trigger at tau <= {args.tau} s, "
              f"My = {args.my} N mm")
        print(f"  trigger at t = {out.t_trigger_s:.3f} s; motors cut at t = {out.t_motor_cut_s:.3f} s")
        print(f"  first impact at t = {out.t_first_impact_s:.3f} s, pitch {out.pitch_first_impact_deg:.1f} deg, "
              f"by {out.first_impact_part or 'nothing'}")
        print(f"  pads attached: {out.pads_attached}; body contact: {out.body_contact}; "
              f"least ceiling distance {out.d_min_m * 1000:.1f} mm")
        print(f"  outcome: {verdict} (run ended: {out.end_reason} at t = {out.t_end_s:.3f} s)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="invland", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)

    fly = sub.add_parser("fly", help="fly one scripted landing and print its outcome")
    fly.add_argument("--v", type=float, default=2.5, help="approach speed, m/s")
    fly.add_argument("--phi", type=float, default=60.0, help="flight angle from horizontal, deg")
    fly.add_argument("--tau", type=float, default=0.21, help="trigger once tau <= this, s")
    fly.add_argument("--my", type=float, default=8.0, help="flip moment, N mm")
    fly.add_argument("--json", action="store_true", help="print the outcome record as JSON")
    fly.set_defaults(func=_cmd_fly)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError) as err:
        print(f"invland {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
