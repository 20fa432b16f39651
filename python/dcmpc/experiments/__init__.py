"""Experiments built on :func:`dcmpc.simulate`: one module per experiment (``max_push``, ...)."""
