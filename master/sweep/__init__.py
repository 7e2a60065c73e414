"""Parameter sweeps on Dask distributed: many runs, one results folder each, one summary table.

A sweep is a list of :class:`Case` (a preset and the parameter changes of that case). Each case
runs through the FMUs on a Dask worker and writes its own results folder under ``OUT/cases/``;
the client collects one row per case into ``OUT/summary.csv``, rewritten (atomically) after every
finished case. Running the same sweep again into the same folder skips the cases already done, so
an interrupted sweep resumes where it stopped; failed cases are run again.

Workers: an embedded local cluster of ``workers`` processes (one thread each: the FMUs hold the
GIL), or an existing cluster by scheduler address. The FMUs are built once by the client; each
worker process extracts them once and instantiates them per case. The scheduler and workers of an
external cluster need this package installed (tasks refer to its functions), and the workers the
client's build folder and output folder at the same paths (a shared file system).

Failures: a case whose parameters are invalid, whose FMU refuses a step, or whose worker dies is
recorded with ``status = failed`` and its error; the other cases go on.

Modules: :mod:`~master.sweep.cases` (what a case is, its key, its checks),
:mod:`~master.sweep.table` (``summary.csv``), :mod:`~master.sweep.worker` (what runs on a worker)
and :mod:`~master.sweep.runner` (the Dask client and the scheduling).
"""
from master.errors import ClusterError
from master.sweep.cases import ALIASES, Case, Section, check_case, cross_product
from master.sweep.runner import SweepOutcome, SweepProgress, check_out_folder, run_sweep
from master.sweep.table import CASES, STAT_COLUMNS, TABLE, Row, SweepTable, summary_row
from master.sweep.worker import dask_setup, warm_up, worker_case

__all__ = ["ALIASES", "CASES", "STAT_COLUMNS", "TABLE", "Case", "ClusterError", "Row", "Section", "SweepOutcome",
           "SweepProgress", "SweepTable", "check_case", "check_out_folder", "cross_product", "dask_setup",
           "run_sweep", "summary_row", "warm_up", "worker_case"]
