"""``python -m agents.evaluate`` in a checkout of the repo: runs :mod:`wmr_gym.agents.evaluate`, where
the code lives (an installed wheel runs it as ``python -m wmr_gym.agents.evaluate``)."""

import sys

from wmr_gym.agents.evaluate import main

if __name__ == "__main__":
    sys.argv[0] = "python -m agents.evaluate"  # for the usage line of a module without its own prog
    main()
