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
"""
from __future__ import annotations

import csv
import hashlib
import itertools
import json
import logging
import os
import re
import signal
import socket
import tempfile
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

from master.errors import ClusterError
from master.files import UMASK
from models.params import ParameterError

TABLE = "summary.csv"
CASES = "cases"
#: short command-line names of the common sweep parameters
ALIASES = {"dropper": "simulation.dropper_model", "speed": "simulation.speed_kmh"}
#: the statistics of summary.json copied into the table (column name: dotted path in the summary)
STAT_COLUMNS = {
    "contact_mean_N": "contact_force.mean", "contact_std_N": "contact_force.std",
    "contact_stat_max_N": "contact_force.stat_max", "contact_stat_min_N": "contact_force.stat_min",
    "contact_max_N": "contact_force.max", "contact_min_N": "contact_force.min",
    "contact_loss_pct": "contact_force.loss_pct", "uplift_at_support_max_m": "uplift_at_support_max",
}
FIXED_COLUMNS = ["case", "status", "preset", "preset_digest", "section_m", "dropper_model", "speed_kmh"]
TAIL_COLUMNS = [*STAT_COLUMNS, "droppers_slack", "dropper_force_max_N", "dropper_force_min_N",
                "wall_s", "cpu_s", "real_time_factor", "worker", "results", "error"]


@dataclass(frozen=True)
class Case:
    """One run of a sweep: a preset (shipped name or TOML path), dotted-name changes and the
    analysis section (None: the default). The preset's text travels with the case (a worker needs
    no preset file, and a file edited during a sweep does not change a case already made);
    ``preset_digest``, its hash, is part of the key, so an edited preset file makes new cases."""

    preset: str
    changes: tuple[tuple[str, Any], ...] = ()
    section: tuple[float, float] | None = None
    preset_digest: str = ""
    preset_text: str = field(default="", repr=False, compare=False)

    @classmethod
    def make(cls, preset: str, changes: dict[str, Any], section: tuple[float, float] | None = None) -> "Case":
        from models.presets import preset_text
        if Path(preset).suffix == ".toml":
            preset = str(Path(preset).resolve())
        text = preset_text(preset)
        digest = hashlib.sha1(text.encode()).hexdigest()[:12]
        frozen = tuple(sorted((k, _freeze(v)) for k, v in changes.items()))
        return cls(preset, frozen, None if section is None else (float(section[0]), float(section[1])), digest, text)

    @property
    def key(self) -> str:
        """A stable, readable identifier: preset, dropper, speed and the other values, plus a hash
        of the whole case at full precision (two different cases never share a key)."""
        ch = dict(self.changes)
        parts = [Path(self.preset).stem]
        for name in ("simulation.dropper_model", "simulation.speed_kmh"):
            if name in ch:
                parts.append(_fmt(ch[name]))
        parts += [f"{k.rsplit('.', 1)[-1]}={_fmt(v)}" for k, v in self.changes
                  if k not in ("simulation.dropper_model", "simulation.speed_kmh")]
        if self.section is not None:
            parts.append(f"section={self.section[0]:g}-{self.section[1]:g}")
        canon = [self.preset, self.preset_digest, [(k, _canonical(v)) for k, v in self.changes],
                 None if self.section is None else [repr(x) for x in self.section]]
        digest = hashlib.sha1(json.dumps(canon).encode()).hexdigest()[:10]
        slug = re.sub(r"[^A-Za-z0-9_.=+-]+", "_", "_".join(parts))[:80]
        return f"{slug}_{digest}"

    @property
    def parameters(self) -> dict[str, Any]:
        """The changes other than dropper model and speed (the table has columns of their own)."""
        return {k: _thaw(v) for k, v in self.changes if k not in ALIASES.values()}

    def blank_row(self) -> dict[str, Any]:
        ch = dict(self.changes)
        return {"case": self.key, "preset": Path(self.preset).stem, "preset_digest": self.preset_digest,
                "section_m": "" if self.section is None else f"{self.section[0]:g}:{self.section[1]:g}",
                "dropper_model": ch.get(ALIASES["dropper"], ""), "speed_kmh": ch.get(ALIASES["speed"], ""),
                **self.parameters}

    def resolve(self):
        from models.presets import load_preset, preset_from_text
        base = preset_from_text(self.preset_text, self.preset) if self.preset_text else load_preset(self.preset)
        return base.replace(**{k: _thaw(v) for k, v in self.changes})


def _freeze(value: Any) -> Any:
    """Lists (e.g. dropper positions) as tuples, so that a case is hashable."""
    return tuple(_freeze(v) for v in value) if isinstance(value, (list, tuple)) else value


def _thaw(value: Any) -> Any:
    return [_thaw(v) for v in value] if isinstance(value, tuple) else value


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _canonical(value: Any) -> Any:
    """Numbers at full precision whatever their type (350 and 350.0 are one value)."""
    if _is_number(value):
        return repr(float(value))
    if isinstance(value, tuple):
        return [_canonical(v) for v in value]
    return str(value)


def _fmt(value: Any) -> str:
    if isinstance(value, tuple):
        return "[" + ",".join(_fmt(v) for v in value) + "]"
    return f"{value:g}" if _is_number(value) else str(value)


def cross_product(presets: list[str], values: dict[str, list[Any]], common: dict[str, Any] | None = None,
                  section: tuple[float, float] | None = None) -> list[Case]:
    """Every combination of ``values`` (dotted name -> list) for every preset, with ``common``
    changes in all cases. Every case is checked here, before anything runs: a bad name or value
    raises ParameterError, naming the case."""
    from models.presets import check_parameter_name, load_preset
    names = list(values)
    for p in presets:
        base = load_preset(p)
        for name in [*names, *(common or {})]:
            check_parameter_name(base, name)
    cases = []
    for p in presets:
        for combo in itertools.product(*(values[n] for n in names)):
            case = Case.make(p, {**(common or {}), **dict(zip(names, combo))}, section)
            check_case(case)
            cases.append(case)
    return list(dict.fromkeys(cases))          # keep order, drop repeats


def check_case(case: Case) -> None:
    """Raise ParameterError (its message naming the case) unless the case's preset is valid and its
    run can be analysed: an analysis section within the travelled part of the line, a time step
    fine enough for the 0–20 Hz statistics."""
    from master.analysis import CUTOFF_HZ, default_section
    try:
        preset = case.resolve()
        sim, line = preset.simulation, preset.catenary.line
        start, end = sim.start_position, sim.start_position + sim.speed * preset.duration
        if case.section is None:
            default_section(line.span_length, line.n_spans, start, end)
        elif case.section[1] < start or case.section[0] > end:
            raise ParameterError("section", f"{case.section[0]:g}:{case.section[1]:g}",
                                 f"the pantograph runs over {start:g}–{end:.1f} m only")
        step = sim.output_step or sim.time_step
        if not step < 0.5 / CUTOFF_HZ:
            raise ParameterError("simulation.time_step", step, f"too coarse for the 0–{CUTOFF_HZ:g} Hz analysis "
                                 f"(must be below {0.5 / CUTOFF_HZ:g} s)")
    except ParameterError as err:
        combo = ", ".join(f"{k}={_fmt(v)}" for k, v in case.changes)
        raise ParameterError(err.field, err.value, f"{err.reason} (in the case {combo})") from None


# --- on a worker -----------------------------------------------------------------------------

_WORKER_FMUS: dict[str, dict[str, str]] = {}


def _worker_unzip_dirs(build_dir: str) -> dict[str, str]:
    """The FMUs of ``build_dir`` extracted once per worker process (removed at its exit)."""
    dirs = _WORKER_FMUS.get(build_dir)
    if dirs is None:
        import atexit
        import shutil
        from fmpy import extract
        dirs = {}
        for name in ("PantocatCatenary", "PantocatPantograph"):
            path = Path(build_dir) / f"{name}.fmu"
            if not path.is_file():
                raise FileNotFoundError(f"{path} is missing on this worker (build the FMUs where the workers see them)")
            dirs[name] = extract(str(path))
            atexit.register(shutil.rmtree, dirs[name], True)
        _WORKER_FMUS[build_dir] = dirs
    return dirs


def warm_up(build_dir: str) -> None:
    """Import the run's modules and extract the FMUs on this worker, and instantiate each FMU once,
    so that a worker's first case does not carry these one-time costs."""
    from master.fmu import FmuInstance
    import master.results  # noqa: F401
    import master.run  # noqa: F401
    for name, folder in _worker_unzip_dirs(build_dir).items():
        with FmuInstance(Path(build_dir) / f"{name}.fmu", "warm-up", folder):
            pass


def worker_case(case: Case, out: str, build_dir: str) -> dict[str, Any]:
    """Run one case through the FMUs (:func:`master.run.run_case`) and write its results folder;
    returns its table row. Errors are caught and returned in the row (``status = failed``).

    ``cpu_s`` and ``wall_s`` are the CPU time of this thread (the FMUs run in it) and the wall time
    of the simulation: model build, static start and co-simulation, not writing the results."""
    row = case.blank_row()
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    wall0, cpu0 = time.perf_counter(), time.thread_time()
    try:
        from master.results import write_results
        from master.run import SolverOptions, simulate
        preset = case.resolve()
        sim = preset.simulation
        row.update(dropper_model=sim.dropper_model, speed_kmh=sim.speed_kmh)
        result = simulate(preset, options=SolverOptions(build_dir=Path(build_dir)),
                          unzip_dirs=_worker_unzip_dirs(build_dir))
        cpu, wall = time.thread_time() - cpu0, time.perf_counter() - wall0
        folder = Path(out) / CASES / case.key
        summary = write_results(result, folder, section=case.section, extra_inputs={
            "sweep_case": case.key, "changes": {k: _thaw(v) for k, v in case.changes}})
        row.update(status="ok", results=str(Path(CASES) / case.key), wall_s=wall, cpu_s=cpu,
                   real_time_factor=wall / result.simulated_time, error="", **summary_row(summary))
    except Exception as err:                   # reported in the table; the sweep goes on
        logging.getLogger(__name__).debug("case %s failed", case.key, exc_info=True)
        row.update(status="failed", error=_one_line(err), wall_s=time.perf_counter() - wall0,
                   cpu_s=time.thread_time() - cpu0)
    return row


def _one_line(err: BaseException) -> str:
    text = f"{type(err).__name__}: {err}" if not isinstance(err, ParameterError) else str(err)
    if not str(err):
        text += " at " + traceback.format_exception(err)[-2].strip().replace("\n", " ")
    return " ".join(text.split())


def summary_row(summary: dict[str, Any]) -> dict[str, Any]:
    """The table columns taken from a summary.json."""
    out = {}
    for col, dotted in STAT_COLUMNS.items():
        value: Any = summary
        for part in dotted.split("."):
            value = value[part]
        out[col] = value
    droppers = summary["droppers"]
    out["droppers_slack"] = sum(1 for d in droppers if d["slack_time"] > 0.0)
    out["dropper_force_max_N"] = max(d["max"] for d in droppers)
    out["dropper_force_min_N"] = min(d["min"] for d in droppers)
    return out


# --- the table ---------------------------------------------------------------------------------

@dataclass
class SweepTable:
    """``summary.csv``: one row per case, keyed by the case identifier."""

    path: Path
    rows: dict[str, dict[str, Any]] = field(default_factory=dict)

    @classmethod
    def load(cls, path: Path) -> "SweepTable":
        table = cls(Path(path))
        if table.path.is_file():
            with open(table.path, newline="", encoding="utf-8") as fh:
                reader = csv.DictReader(fh)
                if "case" not in (reader.fieldnames or []) or "status" not in (reader.fieldnames or []):
                    raise ParameterError("out", str(table.path.parent), f"holds a {table.path.name} that is not a "
                                         "sweep table (choose another folder)")
                for row in reader:
                    table.rows[row["case"]] = row
        return table

    def done(self, key: str) -> bool:
        """Whether case ``key`` finished: status ok, and its results folder is there."""
        row = self.rows.get(key)
        return (row is not None and row.get("status") == "ok"
                and (self.path.parent / str(row.get("results", "")) / "summary.json").is_file())

    def record(self, row: dict[str, Any], order: list[str]) -> None:
        self.rows[row["case"]] = row
        self.write(order)

    def columns(self) -> list[str]:
        params = sorted({k for r in self.rows.values() for k in r} - set(FIXED_COLUMNS) - set(TAIL_COLUMNS))
        return [*FIXED_COLUMNS, *params, *TAIL_COLUMNS]

    def write(self, order: list[str]) -> None:
        """Rewrite the table atomically: cases in ``order`` first, then any earlier ones."""
        keys = [k for k in order if k in self.rows] + [k for k in self.rows if k not in set(order)]
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", dir=self.path.parent)
        try:
            with os.fdopen(fd, "w", newline="", encoding="utf-8") as fh:
                w = csv.DictWriter(fh, fieldnames=self.columns(), restval="", extrasaction="ignore")
                w.writeheader()
                for k in keys:
                    w.writerow({c: _cell(v) for c, v in self.rows[k].items()})
            os.chmod(tmp, 0o666 & ~UMASK)
            os.replace(tmp, self.path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise


def _cell(value: Any) -> Any:
    return repr(value) if isinstance(value, float) else value


# --- the client ----------------------------------------------------------------------------------

@dataclass
class SweepOutcome:
    table: SweepTable
    ran: list[str]
    skipped: list[str]
    failed: list[str]
    wall_s: float


def run_sweep(cases: Iterable[Case], out: Path, workers: int | None = None, scheduler: str | None = None,
              build_dir: Path | None = None,
              progress: Callable[[int, int, dict[str, Any] | None], None] | None = None) -> SweepOutcome:
    """Run ``cases`` on Dask (a local cluster of ``workers`` processes, or the cluster at
    ``scheduler``), writing ``out/summary.csv`` as cases finish. ``progress(done, total, row)``
    is called at the start (row None) and after every case."""
    from master.fmu import DEFAULT_BUILD_DIR, build_fmus
    cases = list(dict.fromkeys(cases))
    keys = [c.key for c in cases]
    if len(set(keys)) != len(keys):            # a hash collision: never let two cases share a folder
        raise RuntimeError("two different cases have the same key")
    out = Path(out).resolve()
    check_out_folder(out)
    build = Path(build_dir or DEFAULT_BUILD_DIR).resolve()
    table = SweepTable.load(out / TABLE)
    finished = {c.key for c in cases if table.done(c.key)}
    todo = [c for c in cases if c.key not in finished]
    skipped = [c.key for c in cases if c.key in finished]
    start = time.perf_counter()
    if progress:
        progress(len(skipped), len(cases), None)
    ran: list[str] = []
    failed: list[str] = []
    if todo:
        build_fmus(build)
        tag = hashlib.sha1(str(out).encode()).hexdigest()[:6]     # tasks of two sweeps never mix
        with _client(workers, scheduler, len(todo)) as client:
            from distributed import as_completed
            try:
                client.run(warm_up, str(build))
            except Exception as err:               # the cases will fail, each with its own error
                logging.getLogger(__name__).warning("warming up the workers failed: %s", _one_line(err))
            # as many cases in flight as the cluster has threads: a worker never holds a queued
            # case, so a case that kills its worker fails alone, and Ctrl-C has little to cancel
            slots = max(1, sum(client.nthreads().values()))
            queue = list(todo)
            futures: dict[Any, Case] = {}

            def submit() -> Any:
                case = queue.pop(0)
                fut = client.submit(worker_case, case, str(out), str(build), key=f"pantocat-{tag}-{case.key}", pure=False)
                futures[fut] = case
                return fut

            running = as_completed([submit() for _ in range(min(slots, len(queue)))])
            try:
                for fut in running:
                    case = futures.pop(fut)
                    if queue:
                        running.add(submit())
                    if fut.status == "finished":
                        row = fut.result()
                    else:                          # the worker died, or the task was cancelled
                        err = fut.exception() if fut.status == "error" else None
                        row = {**case.blank_row(), "status": "failed",
                               "error": _one_line(err) if err is not None else f"task {fut.status}"}
                    fut.release()
                    table.record(row, keys)
                    ran.append(case.key)
                    if row["status"] != "ok":
                        failed.append(case.key)
                    if progress:
                        progress(len(skipped) + len(ran), len(cases), row)
            except BaseException:                  # interrupted: leave nothing running
                client.cancel(list(futures))
                raise
    table.write(keys)
    return SweepOutcome(table, ran, skipped, failed, time.perf_counter() - start)


def dask_setup(worker) -> None:
    """Run by each worker process of the local cluster as it starts (a Dask preload), restarts
    included: Ctrl-C in the terminal is the client's to handle."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def check_out_folder(folder: Path) -> None:
    """Raise ParameterError unless ``folder`` is, or can be made as, a writable folder (nothing is
    made here)."""
    if folder.exists() and not folder.is_dir():
        raise ParameterError("out", str(folder), "exists and is not a folder")
    parent = folder
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ParameterError("out", str(folder), f"cannot be made ({parent} is a file)")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ParameterError("out", str(folder), f"cannot be made or written ({parent} is not writable)")


class _client:
    """A Dask client on a new local cluster (closed on exit) or on an existing scheduler.

    The local cluster's processes ignore SIGINT (from their start, and through :func:`dask_setup`
    in workers the nanny restarts), so that Ctrl-C in a terminal (sent to the whole process group)
    interrupts the client only, which then closes the cluster. A case that crashes its worker fails
    alone on the local cluster: no retries (an external scheduler applies its own
    ``allowed-failures``), and :func:`run_sweep` keeps no more cases in flight than there are
    worker threads."""

    def __init__(self, workers: int | None, scheduler: str | None, n_cases: int):
        self.workers, self.scheduler, self.n_cases = workers, scheduler, n_cases
        self.cluster = None
        self.client = None

    def __enter__(self):
        import dask
        from distributed import Client, LocalCluster
        for name in ("distributed", "dask"):           # its INFO chatter is not the user's business
            logging.getLogger(name).setLevel(logging.WARNING)
        # a case that crashes its worker fails alone: no retries (local cluster; an external
        # scheduler keeps its own setting)
        self._config = dask.config.set({"distributed.scheduler.allowed-failures": 0})
        try:
            if self.scheduler:
                try:
                    self.client = Client(self.scheduler, timeout="20s")
                except (OSError, ValueError, TypeError) as err:
                    raise ClusterError(f"--scheduler {self.scheduler}: cannot connect ({_one_line(err)})") from None
                return self.client
            n = min(self.workers or os.cpu_count() or 1, self.n_cases)
            main = threading.current_thread() is threading.main_thread()
            previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
            try:
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=logging.ERROR,
                                            preload=[__name__])     # dask_setup below, in each worker
            finally:
                if main:
                    signal.signal(signal.SIGINT, previous)
            self.client = Client(self.cluster)
            return self.client
        except BaseException:
            self.__exit__()
            raise

    def __exit__(self, *exc) -> None:
        try:
            if self.client is not None:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            self._config.__exit__(None, None, None)
