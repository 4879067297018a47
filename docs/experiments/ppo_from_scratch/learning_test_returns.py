"""The learning test's figures: mean return before and after its short from-scratch run
(tests/test_learning.py::short_run) for several training seeds.

    python docs/experiments/ppo_from_scratch/learning_test_returns.py [SEED ...]   # default 0 1 2
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests"))
from test_learning import P2P, short_run  # noqa: E402

for seed in [int(s) for s in sys.argv[1:]] or [0, 1, 2]:
    before, after = short_run(seed)
    print(f"{P2P} training seed {seed}: mean return {before:+.2f} -> {after:+.2f}", flush=True)
