"""``wmr-gym`` console script: ``wmr-gym benchmark|thesis|step-rate|train|evaluate [args]``.

Each subcommand runs the matching module of the package (``wmr_gym.benchmarks.compare``,
``wmr_gym.benchmarks.thesis``, ``wmr_gym.benchmarks.step_rate``, ``wmr_gym.agents.train``,
``wmr_gym.agents.evaluate``) with the remaining arguments, and exits with its exit code: 0 on
success, 2 for a bad command line (a missing or unknown subcommand included) or for a missing
optional dependency (the message names the extra that brings it), 130 when interrupted by
Ctrl-C.
"""

from __future__ import annotations

import importlib
import sys

COMMANDS = {
    "benchmark": "wmr_gym.benchmarks.compare",
    "thesis": "wmr_gym.benchmarks.thesis",
    "step-rate": "wmr_gym.benchmarks.step_rate",
    "train": "wmr_gym.agents.train",
    "evaluate": "wmr_gym.agents.evaluate",
}


#: which extra of pyproject.toml brings each optional top-level module a subcommand may import
EXTRAS = {
    "yaml": "train",
    "stable_baselines3": "train",
    "torch": "train",
    "tqdm": "train",
    "rich": "train",
    "tensorboard": "train",
    "matplotlib": "plot",
    "imageio": "plot",
    "pygame": "render",
    "toppra": "toppra",
    "numba": "fast",
    "rl_zoo3": "zoo",
    "ray": "ray",
}


def missing_extra(command: str, e: ModuleNotFoundError) -> str | None:
    """The message for ``command`` failing on a missing optional module, or ``None`` when the
    module is no optional dependency (a bug to show with its traceback)."""
    top = (e.name or "").split(".")[0]
    extra = EXTRAS.get(top)
    if extra is None:
        return None
    return (
        f'wmr-gym {command} needs {top!r}, which is not installed: pip install "wmr-gym[{extra}]"'
    )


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
    try:  # a subcommand imports some optional modules only when it gets to them
        module = importlib.import_module(COMMANDS[args[0]])
        module.main(args[1:])
    except ModuleNotFoundError as e:
        message = missing_extra(args[0], e)
        if message is None:
            raise
        print(message, file=sys.stderr)
        raise SystemExit(2) from None
    except KeyboardInterrupt:
        print(f"wmr-gym {args[0]}: interrupted", file=sys.stderr)
        raise SystemExit(130) from None


if __name__ == "__main__":
    main()
