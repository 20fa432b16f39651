"""The seamless-reaction NMPC in Python.

* :mod:`.config`: the ``nmpc`` controller type (TOML keys, Table I presets, the builder of
  ``_core.NmpcParameters``), registered when imported (importing :mod:`dcmpc.controllers` does);
* :mod:`.solver`: :class:`~dcmpc.controllers.nmpc.solver.NMPC`, one problem at a time (numpy in/out);
* :mod:`.casadi_nlp`: the same problem as a CasADi NLP (the IPOPT agreement test, the benchmark).
"""
from . import config  # noqa: F401  (registers the controller type)
