"""``python -m agents.train_rllib`` in a checkout of the repo: runs :mod:`wmr_gym.agents.train_rllib`, where
the code lives (an installed wheel runs it as ``python -m wmr_gym.agents.train_rllib``)."""

import sys

from wmr_gym.agents.train_rllib import main

if __name__ == "__main__":
    sys.argv[0] = (
        "python -m agents.train_rllib"  # for the usage line of a module without its own prog
    )
    main()
