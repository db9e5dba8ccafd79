#!/usr/bin/env python
"""Rank every agent in baselines/ (and any given with --agent SPEC) on SPC-v0 and DPC-v0.

    python evaluate.py                      # the full leaderboard -> results/
    python evaluate.py --quick              # reduced suites for CI
    python evaluate.py --agent ppo:runs/x.zip --no-baselines
    python evaluate.py --paper-report       # results/paper_report.md (paper vs simulation)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    from pumpcyl_gym.evaluation.suites import ENV_IDS, SUITES

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--agent", action="append", default=[], metavar="SPEC",
                    help="extra agent: a baselines name, a gains .json file, or ppo:PATH (repeatable)")
    ap.add_argument("--no-baselines", action="store_true", help="rank only the --agent entries")
    ap.add_argument("--env", action="append", choices=ENV_IDS, help="restrict to these envs (repeatable)")
    ap.add_argument("--suite", action="append", choices=SUITES, help="restrict to these suites (repeatable)")
    ap.add_argument("--quick", action="store_true", help="reduced suites for CI (well under a minute)")
    ap.add_argument("--out", type=Path, default=ROOT / "results", help="output folder (default results/)")
    ap.add_argument("--workers", type=int, default=2, help="parallel processes (default 2)")
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--paper-report", action="store_true", help="write paper_report.md instead of the leaderboard")
    args = ap.parse_args(argv)

    if args.paper_report:
        from pumpcyl_gym.evaluation.report import write_paper_report
        path = write_paper_report(args.out, workers=args.workers)
        print(f"wrote {path}")
        return 0

    import agents
    from pumpcyl_gym.evaluation.leaderboard import print_table, run_leaderboard, write_outputs

    specs = ([] if args.no_baselines else agents.baseline_specs()) + args.agent
    specs = list(dict.fromkeys(specs))
    if not specs:
        ap.error("no agents to evaluate")
    envs = tuple(args.env or ENV_IDS)
    _check_specs(specs, envs)
    board = run_leaderboard(specs, envs, tuple(args.suite or SUITES), quick=args.quick, workers=args.workers)
    print_table(board)
    for p in write_outputs(board, args.out, plots=not args.no_plots):
        print(f"wrote {p}")
    return 0


def _check_specs(specs, envs) -> None:
    """Build each agent once here so that a bad spec fails before any simulation starts."""
    import agents
    from pumpcyl_gym.evaluation.suites import get_env

    for env_id in envs:
        env = get_env(env_id)
        for s in specs:
            try:
                agents.make_agent(s, env)
            except (ValueError, FileNotFoundError, NotImplementedError) as e:
                raise SystemExit(f"evaluate.py: agent {s!r} on {env_id}: {e}") from e


if __name__ == "__main__":
    sys.exit(main())
