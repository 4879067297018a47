"""``wmr-gym`` console script: ``wmr-gym benchmark|thesis|step-rate|train|evaluate [args]``.

Each subcommand runs the matching script (``benchmarks.compare``, ``benchmarks.thesis``,
``benchmarks.step_rate``, ``agents.train``, ``agents.evaluate``) with the remaining arguments,
and exits with its exit code: 0 on success, 2 for a bad command line (a missing or unknown
subcommand included), 130 when interrupted by Ctrl-C.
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


#: which extra brings a module a subcommand imports
EXTRAS = {
    "yaml": "train",
    "stable_baselines3": "train",
    "torch": "train",
    "tqdm": "train",
    "matplotlib": "plot",
    "imageio": "plot",
    "pygame": "render",
    "toppra": "toppra",
}


def usage() -> str:
    lines = ["usage: wmr-gym [--version] {" + ",".join(COMMANDS) + "} [args...]", ""]
    lines += [f"  {name:10s} python -m {mod}" for name, mod in COMMANDS.items()]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    args = list(sys.argv[1:] if argv is None else argv)
    if args and args[0] in ("-h", "--help"):
        print(usage())
        return
    if args and args[0] == "--version":
        from wmr_gym import __version__

        print(f"wmr-gym {__version__}")
        return
    if not args or args[0] not in COMMANDS:
        what = "no command given" if not args else f"unknown command {args[0]!r}"
        print(
            f"{usage()}\n\nwmr-gym: error: {what}; choose from {', '.join(COMMANDS)}",
            file=sys.stderr,
        )
        raise SystemExit(2)
    try:
        module = importlib.import_module(COMMANDS[args[0]])
    except ModuleNotFoundError as e:
        extra = EXTRAS.get(e.name or "", "all")
        print(
            f"wmr-gym {args[0]} needs {e.name!r}, which is not installed: "
            f'pip install "wmr-gym[{extra}]"',
            file=sys.stderr,
        )
        raise SystemExit(2) from None
    try:
        module.main(args[1:])
    except KeyboardInterrupt:
        print(f"wmr-gym {args[0]}: interrupted", file=sys.stderr)
        raise SystemExit(130) from None


if __name__ == "__main__":
    main()
