"""Shared by the pantocat FMU wrappers (bundled into each FMU's resources): the variables of a unit
registered from its declaration in :mod:`models.interface`, failure reporting, and the FMU state,
which holds the registered variables plus the whole internal state of the slave (``self._slave``),
serialized as plain data (:mod:`models.coupling.state_codec`, never a pickle). No method lets an
exception escape into the FMI layer (pythonfmu turns one into fmi2Fatal)."""
import json
import math
import os
import sys
import traceback
import types
from pathlib import Path

from pythonfmu import Boolean, Fmi2Causality, Fmi2Initial, Fmi2Variability, Integer, Real, String
from pythonfmu.enums import Fmi2Status

from models.coupling.state_codec import StateFormatError, decode_state, encode_state
from models.interface import CASE_FILE, Unit

_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String,
          "Enumeration": Integer}   # an enumeration is an Integer to FMI 2.0's calls (its type: the XML)


def case_start_values(slave):
    """The start values of a case FMU (its resources' ``case.json``), or {} for a generic FMU."""
    resources = getattr(slave, "resources", None)
    if not resources:
        return {}
    path = Path(resources) / CASE_FILE
    if not path.is_file():
        return {}
    return json.loads(path.read_text(encoding="utf-8"))


#: the physics package as this module imports it: ``models``, inside the FMUs ``pantocat_models``
PACKAGE = Unit.__module__.partition(".")[0]


def reach_resources(resources) -> None:
    """Make the physics package of this instance's ``resources`` reachable to the package already
    imported: its folder, and each imported subpackage's, is added to that (sub)package's
    ``__path__`` where missing. All pythonfmu FMUs in a process share one interpreter, so the
    package is imported once, from the first instance's extraction; a host that removes that
    folder when the instance is freed would leave the lazy imports of the others (a submodule not
    imported yet) looking in a removed folder. Called at instantiation and again where the slaves
    import lazily (initialization, terminate); never raises."""
    if not resources:
        return
    try:
        root = Path(resources)
        prefix = PACKAGE + "."
        for name, module in list(sys.modules.items()):
            if name != PACKAGE and not name.startswith(prefix):
                continue
            path = getattr(module, "__path__", None)
            if not isinstance(path, list):
                continue
            folder = str(root.joinpath(*name.split(".")))
            if folder not in path and os.path.isdir(folder):
                path.append(folder)
    except Exception:           # noqa: BLE001 - nothing here may reach the FMI layer
        pass


def register_unit(slave, unit: Unit, getters=None, setters=None):
    """Register every variable of ``unit`` on ``slave``, in the declaration's order, each starting
    at its start value (a case FMU's from its resources, :func:`case_start_values`; all kept in
    ``slave._start_values`` by name). Outputs in ``getters`` (name -> callable) are computed when
    read (no setter: nothing to restore); the others are attributes of the slave, set through
    ``setters`` (name -> callable taking the value; it may refuse a value by logging an error,
    which the FMUs' own binary answers with fmi2Error) where given."""
    getters = getters or {}
    setters = setters or {}
    reach_resources(getattr(slave, "resources", None))
    try:
        case = case_start_values(slave)
    except (OSError, ValueError) as err:
        case = {}
        slave._failed = f"the case of this FMU ({CASE_FILE}) cannot be read: {err}"
    slave._start_values = {}
    for v in unit.variables:
        kind = _TYPES[v.type]
        description = v.description            # the unit is the XML's (master.fmu writes it)
        start = case.get(v.name, v.start)
        slave._start_values[v.name] = start
        setter = {"setter": setters[v.name]} if v.name in setters else {}
        if v.causality == "parameter":
            setattr(slave, v.name, start)
            slave.register_variable(kind(v.name, causality=Fmi2Causality.parameter,
                                         variability=Fmi2Variability.fixed, description=description, **setter))
        elif v.causality == "input":
            setattr(slave, v.name, start)
            slave.register_variable(kind(v.name, causality=Fmi2Causality.input, description=description,
                                         **setter))
        else:
            extra = {"variability": Fmi2Variability.discrete} if v.type in ("Integer", "Boolean") else {}
            if v.name in getters:
                extra["getter"] = getters[v.name]
            else:
                setattr(slave, v.name, start)
            slave.register_variable(kind(v.name, causality=Fmi2Causality.output, initial=Fmi2Initial.exact,
                                         description=description, **extra))


#: a communication step within this share of the internal step of a whole multiple of it is that
#: multiple: the round-off of a host's accumulated time (OMSimulator's last step of 5e-14 s is none)
STEP_TOLERANCE = 1e-6


#: the key of what :meth:`StateBytesMixin._fmu_state_from_bytes` returns for bytes it refused
REFUSED_STATE = "_refused_state"


class _instance_or_class_method:
    """A method bound to the instance when called on one (the FMUs' own binary calls the byte
    conversion on the slave) and to the class when called on the class (pythonfmu's binary calls
    its static ``_fmu_state_to_bytes``/``_fmu_state_from_bytes`` there)."""

    def __init__(self, function):
        self.function = function
        self.__doc__ = function.__doc__

    def __get__(self, instance, owner=None):
        return types.MethodType(self.function, instance if instance is not None else owner)


class StateBytesMixin:
    """The serialized FMU state of an ``Fmi2Slave`` in the one format of every pantocat FMU
    (:mod:`models.coupling.state_codec`; the FMU's binary puts its header with the GUID and the
    mode before it). Bytes that are not a state of this model are refused with a logged error
    (fmi2Error from the FMUs' own binary, which drops what the call returned); the state then
    returned is a marker that :meth:`_refused` recognizes, so that setting it fails too. Called
    on the class (pythonfmu's binary), the conversion has no instance to log through: the reason
    is logged when the marker is set."""

    #: status used to log a failure
    error_status = Fmi2Status.error
    #: the keys of the state dict besides the registered variables' names
    state_extras: tuple[str, ...] = ()

    @_instance_or_class_method
    def _fmu_state_to_bytes(self, state):
        """The state's bytes, or None (with the reason logged: fmi2Error) when it holds anything
        the format does not."""
        try:
            return encode_state(state, _model_identifier(self))
        except Exception as err:
            if not isinstance(self, type):
                self.log(f"fmi2SerializeFMUstate: the state cannot be serialized: {err}", self.error_status)
            return None

    @_instance_or_class_method
    def _fmu_state_from_bytes(self, data):
        """The state in ``data``, or the marker of a refused state (the reason logged)."""
        try:
            state = decode_state(data, _model_identifier(self))
            if type(state) is not dict:
                raise StateFormatError(f"the state is a {type(state).__name__}, not a dict")
            if not isinstance(self, type):
                self._check_keys(state)
            return state
        except StateFormatError as err:
            reason = str(err)
        except Exception:
            reason = "\n" + traceback.format_exc()
        if not isinstance(self, type):
            self.log(f"fmi2DeSerializeFMUstate: refused: {reason}", self.error_status)
        return {REFUSED_STATE: reason}

    def _check_keys(self, state):
        unknown = set(state) - {v.name for v in self.vars.values()} - set(self.state_extras)
        if unknown:
            raise StateFormatError(f"the state holds what this FMU has not: {sorted(unknown)}")

    def _refused(self, state):
        """True (with the reason logged) for the marker of bytes that were refused, or a state
        with keys that are no variable of this FMU."""
        reason = state.get(REFUSED_STATE) if isinstance(state, dict) else "the state is no dict"
        if reason is None:
            try:
                self._check_keys(state)
                return False
            except StateFormatError as err:
                reason = str(err)
        self.log(f"fmi2SetFMUstate: a state that was refused: {reason}", self.error_status)
        return True


def _model_identifier(slave_or_class):
    """The model identifier: the slave's class name (pythonfmu names the FMU after it)."""
    return (slave_or_class if isinstance(slave_or_class, type) else type(slave_or_class)).__name__


class ExperimentMixin:
    """The experiment's start time for an ``Fmi2Slave`` (``self._start_time``, 0 until
    ``fmi2SetupExperiment``): the slaves count their time from 0, and a communication point is
    measured from the start time (:meth:`_elapsed`)."""

    #: status used to log a failure (set by the wrapper to ``Fmi2Status.error``)
    error_status = None
    _start_time = 0.0

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        """Keep the start time; refuse one that is not a finite number, or a stop time before it
        (logged with error status, returns False: fmi2Error)."""
        if not isinstance(start_time, (int, float)) or not math.isfinite(start_time):
            self.log(f"fmi2SetupExperiment: start time {start_time!r} s: must be a finite number", self.error_status)
            return False
        if stop_time is not None and not stop_time >= start_time:
            self.log(f"fmi2SetupExperiment: stop time {stop_time!r} s before the start time {start_time!r} s",
                     self.error_status)
            return False
        self._start_time = float(start_time)
        return None

    def _elapsed(self, current_time):
        """``current_time`` (a communication point, s) measured from the experiment's start time."""
        return current_time - self._start_time


class SlaveStateMixin(StateBytesMixin, ExperimentMixin):
    """FMU state get/set/serialize for an ``Fmi2Slave`` whose model lives in ``self._slave``.

    ``self._failed`` marks an instance that cannot step at all (failed initialization or state
    restore); a refused step only logs and returns fmi2Discard, and the instance can be rolled back.
    """

    state_extras = ("_slave_state", "_failed")

    def _fail(self, message):
        """Log a failure that leaves the instance unusable; returns False (fmi2Discard)."""
        self._failed = message
        self.log(message, self.error_status)
        return False

    def _refuse(self, message):
        """Log a refused step; the instance stays usable (e.g. after a state rollback)."""
        self.log(message, self.error_status)
        return False

    def _step_error(self, message):
        """Answer a step that can never succeed with fmi2Error (the FMUs' own binary returns the
        status a do_step returns as a number): the host stops with the reason instead of retrying.
        The instance refuses every later step too."""
        self._failed = message
        self.log(message, self.error_status)
        return int(self.error_status)

    def _whole_steps(self, current_time, step_size):
        """The internal steps in a communication step of ``step_size`` s (0 for a residual of a
        host's accumulated time of at most :data:`STEP_TOLERANCE` internal steps), or None with
        the step answered by :meth:`_step_error` when it is no whole multiple of the internal step."""
        dt = self._slave.dt
        k = round(step_size / dt)
        if abs(step_size - k * dt) <= STEP_TOLERANCE * dt:
            return k
        self._step_error(f"step at t = {current_time!r} s of {step_size!r} s refused: this FMU takes communication "
                         f"steps of a whole number of its internal step {dt!r} s (the preset's "
                         "simulation.time_step); step with a multiple of it")
        return None

    def _check_step(self, current_time, step_size):
        """The reason to refuse a step that FMI 2.0 does not allow, or None: after terminate, or at a
        communication point other than where the last step ended (the slave's time from the
        experiment's start time)."""
        if getattr(self, "_terminated", False):
            return "doStep after terminate"
        if self._slave is None:
            return None
        now = self._start_time + self._slave.time
        if abs(current_time - now) > 1e-9 * max(1.0, abs(now)):
            return f"communication point {current_time!r} s: the instance is at {now!r} s"
        return None

    def terminate(self):
        self._terminated = True

    def _get_fmu_state(self):
        try:
            state = super()._get_fmu_state()
            state["_slave_state"] = self._slave.get_state() if self._slave is not None else None
            state["_failed"] = self._failed
            return state
        except Exception:
            self.log("could not save the state:\n" + traceback.format_exc(), self.error_status)
            return {"_slave_state": None, "_failed": "the state could not be saved"}

    def _set_fmu_state(self, state):
        if self._refused(state):
            return False
        try:
            state = dict(state)
            slave_state = state.pop("_slave_state", None)
            failed = state.pop("_failed", None)
            super()._set_fmu_state(state)
            if slave_state is None or self._slave is None:
                if slave_state is not None or self._slave is not None:
                    self._fail("the FMU state and this instance do not match (initialized vs not)")
                return
            self._slave.set_state(slave_state)
            self._failed = failed
        except Exception:
            self._fail("could not restore the state:\n" + traceback.format_exc())
