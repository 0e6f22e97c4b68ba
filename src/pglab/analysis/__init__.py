"""Per-notebook analysis helpers: one module per notebook, named after it.

Each module holds the figure data and the numbers of its notebook (``labs/<name>.py`` or
``replications/<name>.py``), unit-tested like any library code. Nothing here trains: the algorithms live
in :mod:`pglab.algos`, and a notebook reaches them through its sweep.
"""
