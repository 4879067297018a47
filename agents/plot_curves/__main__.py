"""``python -m agents.plot_curves`` in a checkout of the repo: runs :mod:`wmr_gym.agents.plot_curves`, where
the code lives (an installed wheel runs it as ``python -m wmr_gym.agents.plot_curves``)."""

import sys

from wmr_gym.agents.plot_curves import main

if __name__ == "__main__":
    sys.argv[0] = (
        "python -m agents.plot_curves"  # for the usage line of a module without its own prog
    )
    main()
