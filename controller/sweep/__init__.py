"""Sweeps: workspace maps of an arm over a grid of targets (``workspace``, on the grid of
``grid``) and task suites run on design variants of an arm (``design``, the variants compiled
through MjSpec in ``rigs``), each cut into chunks that run on a ``controller.cluster``
executor and resume from their results file; the map's picture (``picture``).

Imports: ``controller.suites``, ``controller.cluster`` and below.
"""
