"""The repo's training scripts (``python -m agents.train`` ...) and hyperparameters; the code
they run is :mod:`wmr_gym.agents` (not installed by the wheel: this folder is the checkout's)."""
