"""The repo's benchmark scripts (``python -m benchmarks.compare`` ...); the ones the ``wmr-gym``
CLI runs live in :mod:`wmr_gym.benchmarks` (not installed by the wheel: this folder is the
checkout's)."""
