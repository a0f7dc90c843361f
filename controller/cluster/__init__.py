"""Chunked work on an executor: local worker processes or a Dask cluster behind one small
interface (``executor``), a results file written as chunks finish and read back to resume
(``log``), and the loop that ties them together with a per-worker cache (``work``). Nothing
here knows about arms: the jobs are picklable values and plain functions.

Imports: ``controller.errors`` only (Dask lazily, from the ``cluster`` extra).
"""
