"""``wmr-gym`` console script: ``wmr-gym benchmark|thesis|step-rate|train|evaluate [args]``.

Each subcommand runs the matching script (``benchmarks.compare``, ``benchmarks.thesis``,
``benchmarks.step_rate``, ``agents.train``, ``agents.evaluate``) with the remaining arguments.
"""

from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "benchmark": "benchmarks.compare",
    "thesis": "benchmarks.thesis",
    "step-rate": "benchmarks.step_rate",
    "train": "agents.train",
    "evaluate": "agents.evaluate",
}


def main(argv: list[str] | None = None) -> None:
    args = list(sys.argv[1:] if argv is None else argv)
    if not args or args[0] in ("-h", "--help"):
        print("usage: wmr-gym {" + ",".join(COMMANDS) + "} [args...]\n")
        for name, mod in COMMANDS.items():
            print(f"  {name:10s} python -m {mod}")
        return
    if args[0] not in COMMANDS:
        raise SystemExit(f"wmr-gym: unknown command {args[0]!r}; choose from {', '.join(COMMANDS)}")
    importlib.import_module(COMMANDS[args[0]]).main(args[1:])


if __name__ == "__main__":
    main()
