"""``python -m benchmarks.thesis`` in a checkout of the repo: runs :mod:`wmr_gym.benchmarks.thesis`,
where the code lives (an installed wheel runs it as ``python -m wmr_gym.benchmarks.thesis``)."""

import sys

from wmr_gym.benchmarks.thesis import main

if __name__ == "__main__":
    sys.argv[0] = (
        "python -m benchmarks.thesis"  # for the usage line of a module without its own prog
    )
    main()
