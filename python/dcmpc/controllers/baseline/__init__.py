"""The ``baseline`` controller type (Jeong et al. 2019, reconstructed; see docs/baseline.md).

* :mod:`.config`: TOML keys, the ``baseline-*`` presets and the ``_core.BaselineParameters``
  builder, registered when imported.
"""
from . import config  # noqa: F401  (registers the controller type)
