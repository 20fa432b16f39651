"""The ``baseline`` controller type (Jeong et al. 2019, reconstructed; see docs/baseline.md).

* :mod:`dcmpc.baseline.config`: TOML keys, the ``baseline-*`` presets and the
  ``_core.BaselineParameters`` builder (registered in :mod:`dcmpc.controllers`).
"""
