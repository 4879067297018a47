"""``python -m agents.train`` in a checkout of the repo: runs :mod:`wmr_gym.agents.train`, where
the code lives (an installed wheel runs it as ``python -m wmr_gym.agents.train``)."""

import sys

from wmr_gym.agents.train import main

if __name__ == "__main__":
    sys.argv[0] = "python -m agents.train"  # for the usage line of a module without its own prog
    main()
