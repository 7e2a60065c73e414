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
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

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
FIXED_COLUMNS = ["case", "status", "preset", "dropper_model", "speed_kmh"]
TAIL_COLUMNS = [*STAT_COLUMNS, "droppers_slack", "dropper_force_max_N", "dropper_force_min_N",
                "wall_s", "cpu_s", "real_time_factor", "results", "error"]


@dataclass(frozen=True)
class Case:
    """One run of a sweep: a preset (shipped name or TOML path) and dotted-name changes."""

    preset: str
    changes: tuple[tuple[str, Any], ...] = ()

    @classmethod
    def make(cls, preset: str, changes: dict[str, Any]) -> "Case":
        if Path(preset).suffix == ".toml":
            preset = str(Path(preset).resolve())
        return cls(preset, tuple(sorted(changes.items())))

    @property
    def key(self) -> str:
        """A stable, readable identifier: preset, dropper, speed and the other values, plus a hash
        of the whole case (so two cases never share a folder)."""
        ch = dict(self.changes)
        parts = [Path(self.preset).stem]
        for name in ("simulation.dropper_model", "simulation.speed_kmh"):
            if name in ch:
                parts.append(_fmt(ch[name]))
        parts += [f"{k.rsplit('.', 1)[-1]}={_fmt(v)}" for k, v in self.changes
                  if k not in ("simulation.dropper_model", "simulation.speed_kmh")]
        canon = [self.preset, [(k, _fmt(float(v)) if _is_number(v) else str(v)) for k, v in self.changes]]
        digest = hashlib.sha1(json.dumps(canon).encode()).hexdigest()[:8]
        slug = re.sub(r"[^A-Za-z0-9_.=+-]+", "_", "_".join(parts))[:80]
        return f"{slug}_{digest}"

    def blank_row(self) -> dict[str, Any]:
        ch = dict(self.changes)
        return {"case": self.key, "preset": Path(self.preset).stem,
                "dropper_model": ch.get(ALIASES["dropper"], ""), "speed_kmh": ch.get(ALIASES["speed"], ""),
                **self.parameters}

    def resolve(self):
        from models.presets import load_preset
        return load_preset(self.preset).replace(**dict(self.changes))


    @property
    def parameters(self) -> dict[str, Any]:
        """The changes other than dropper model and speed (the table has columns of their own)."""
        return {k: v for k, v in self.changes if k not in ALIASES.values()}


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _fmt(value: Any) -> str:
    return f"{value:g}" if _is_number(value) else str(value)


def cross_product(presets: list[str], values: dict[str, list[Any]],
                  common: dict[str, Any] | None = None) -> list[Case]:
    """Every combination of ``values`` (dotted name -> list) for every preset, with ``common``
    changes in all cases. Parameter names are checked here (unknown name: ParameterError); values
    are checked when a case runs, so one bad combination fails alone."""
    from models.presets import check_parameter_name, load_preset
    names = list(values)
    for p in presets:
        base = load_preset(p)
        for name in [*names, *(common or {})]:
            check_parameter_name(base, name)
    cases = []
    for p in presets:
        for combo in itertools.product(*(values[n] for n in names)):
            cases.append(Case.make(p, {**(common or {}), **dict(zip(names, combo))}))
    return list(dict.fromkeys(cases))          # keep order, drop repeats


# --- on a worker -----------------------------------------------------------------------------

_WORKER_FMUS: dict[str, dict[str, str]] = {}


def _worker_unzip_dirs(build_dir: str) -> dict[str, str]:
    """The FMUs of ``build_dir`` extracted once per worker process (removed at its exit)."""
    dirs = _WORKER_FMUS.get(build_dir)
    if dirs is None:
        import atexit
        import shutil
        from fmpy import extract
        from master.fmu import FMU_SOURCES
        dirs = {}
        for name in ("PantocatCatenary", "PantocatPantograph"):
            path = Path(build_dir) / f"{name}.fmu"
            if not path.is_file():
                raise FileNotFoundError(f"{path} is missing on this worker (build the FMUs where the workers see them)")
            dirs[name] = extract(str(path))
            atexit.register(shutil.rmtree, dirs[name], True)
        assert set(dirs) <= set(FMU_SOURCES)
        _WORKER_FMUS[build_dir] = dirs
    return dirs


def warm_up(build_dir: str) -> None:
    """Import the run's modules, extract the FMUs and load their libraries once, so that a case's
    CPU and wall times do not depend on whether it was its worker's first."""
    from master.fmu import FmuInstance
    import master.results  # noqa: F401
    import master.run  # noqa: F401
    for name, folder in _worker_unzip_dirs(build_dir).items():
        with FmuInstance(Path(build_dir) / f"{name}.fmu", "warm-up", folder):
            pass


def run_case(case: Case, out: str, build_dir: str, section: tuple[float, float] | None = None) -> dict[str, Any]:
    """Run one case through the FMUs and write its results folder; returns its table row.
    Errors are caught and returned in the row (``status = failed``)."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    row = case.blank_row()
    try:
        from master.results import write_results
        from master.run import run_fmus
        preset = case.resolve()
        sim = preset.simulation
        row.update(dropper_model=sim.dropper_model, speed_kmh=sim.speed_kmh)
        result = run_fmus(preset, build_dir=Path(build_dir), unzip_dirs=_worker_unzip_dirs(build_dir))
        folder = Path(out) / CASES / case.key
        inputs = {"preset": preset.name, "dropper_model": sim.dropper_model, "speed_kmh": sim.speed_kmh,
                  "duration_s": preset.duration, "time_step_s": sim.time_step,
                  "solver": "co-simulation (FMUs)", "sweep_case": case.key,
                  "changes": {k: v for k, v in case.changes}}
        summary = write_results(result, folder, inputs, section)
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        row.update(status="ok", results=str(Path(CASES) / case.key), wall_s=wall, cpu_s=cpu,
                   real_time_factor=wall / result.simulated_time, error="", **summary_row(summary))
    except Exception as err:                   # reported in the table; the sweep goes on
        logging.getLogger(__name__).debug("case %s failed", case.key, exc_info=True)
        row.update(status="failed", error=_one_line(err), wall_s=time.perf_counter() - wall0,
                   cpu_s=time.process_time() - cpu0)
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
                for row in csv.DictReader(fh):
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
              build_dir: Path | None = None, section: tuple[float, float] | None = None,
              progress: Callable[[int, int, dict[str, Any] | None], None] | None = None) -> SweepOutcome:
    """Run ``cases`` on Dask (a local cluster of ``workers`` processes, or the cluster at
    ``scheduler``), writing ``out/summary.csv`` as cases finish. ``progress(done, total, row)``
    is called at the start (row None) and after every case."""
    from master.fmu import DEFAULT_BUILD_DIR, build_fmus
    cases = list(dict.fromkeys(cases))
    out = Path(out).resolve()
    build = Path(build_dir or DEFAULT_BUILD_DIR).resolve()
    table = SweepTable.load(out / TABLE)
    order = [c.key for c in cases]
    todo = [c for c in cases if not table.done(c.key)]
    skipped = [c.key for c in cases if table.done(c.key)]
    start = time.perf_counter()
    if progress:
        progress(len(skipped), len(cases), None)
    ran: list[str] = []
    failed: list[str] = []
    if todo:
        build_fmus(build)
        with _client(workers, scheduler, len(todo)) as client:
            from distributed import as_completed
            try:
                client.run(warm_up, str(build))
            except Exception as err:               # the cases will fail, each with its own error
                logging.getLogger(__name__).warning("warming up the workers failed: %s", _one_line(err))
            futures = {client.submit(run_case, c, str(out), str(build), section, key=f"pantocat-{c.key}",
                                     pure=False): c for c in todo}
            for fut in as_completed(futures):
                case = futures[fut]
                if fut.status == "finished":
                    row = fut.result()
                else:                          # the worker died, or the task could not run
                    row = {**case.blank_row(), "status": "failed", "error": _one_line(fut.exception())}
                fut.release()
                table.record(row, order)
                ran.append(case.key)
                if row["status"] != "ok":
                    failed.append(case.key)
                if progress:
                    progress(len(skipped) + len(ran), len(cases), row)
    table.write(order)
    return SweepOutcome(table, ran, skipped, failed, time.perf_counter() - start)


class _client:
    """A Dask client on a new local cluster (closed on exit) or on an existing scheduler."""

    def __init__(self, workers: int | None, scheduler: str | None, n_cases: int):
        self.workers, self.scheduler, self.n_cases = workers, scheduler, n_cases
        self.cluster = None

    def __enter__(self):
        import dask
        from distributed import Client, LocalCluster
        dask.config.set({"distributed.scheduler.allowed-failures": 0})   # a crashing case fails alone
        for name in ("distributed", "dask"):           # its INFO chatter is not the user's business
            logging.getLogger(name).setLevel(logging.WARNING)
        if self.scheduler:
            self.client = Client(self.scheduler, timeout="20s")
            return self.client
        n = self.workers or min(os.cpu_count() or 1, self.n_cases)
        self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                    dashboard_address=None, silence_logs=logging.ERROR)
        self.client = Client(self.cluster)
        return self.client

    def __exit__(self, *exc) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
