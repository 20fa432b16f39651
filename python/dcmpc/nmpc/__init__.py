"""The seamless-reaction NMPC in Python.

* :mod:`dcmpc.nmpc.config`: the ``nmpc`` controller type (TOML keys, Table I presets, the builder of
  ``_core.NmpcParameters``), registered in :mod:`dcmpc.controllers`;
* :mod:`dcmpc.nmpc.solver`: :class:`~dcmpc.nmpc.solver.NMPC`, one problem at a time (numpy in/out).

Submodules are imported where needed (``dcmpc.controllers`` imports ``config`` while it loads).
"""
