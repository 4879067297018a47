"""``python -m benchmarks.step_rate`` in a checkout of the repo: runs :mod:`wmr_gym.benchmarks.step_rate`,
where the code lives (an installed wheel runs it as ``python -m wmr_gym.benchmarks.step_rate``)."""

import sys

from wmr_gym.benchmarks.step_rate import main

if __name__ == "__main__":
    sys.argv[0] = (
        "python -m benchmarks.step_rate"  # for the usage line of a module without its own prog
    )
    main()
