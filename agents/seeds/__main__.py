"""``python -m agents.seeds`` in a checkout of the repo: runs :mod:`wmr_gym.agents.seeds`, where
the code lives (an installed wheel runs it as ``python -m wmr_gym.agents.seeds``)."""

import sys

from wmr_gym.agents.seeds import main

if __name__ == "__main__":
    sys.argv[0] = "python -m agents.seeds"
    main()
