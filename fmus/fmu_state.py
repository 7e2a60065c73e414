"""Shared by the pantocat FMU wrappers (bundled into each FMU's resources): the FMU state holds the
registered variables plus the whole internal state of the slave (``self._slave``), serialized
with pickle."""
import pickle
import traceback


class SlaveStateMixin:
    """FMU state get/set/serialize for an ``Fmi2Slave`` whose model lives in ``self._slave``."""

    #: status used to log a failure (set by the wrapper to ``Fmi2Status.error``)
    error_status = None

    def _fail(self, message):
        self._failed = message
        self.log(message, self.error_status)
        return False

    def _get_fmu_state(self):
        state = super()._get_fmu_state()
        state["_slave_state"] = self._slave.get_state() if self._slave is not None else None
        return state

    def _set_fmu_state(self, state):
        state = dict(state)
        slave_state = state.pop("_slave_state", None)
        super()._set_fmu_state(state)
        if slave_state is not None and self._slave is not None:
            try:
                self._slave.set_state(slave_state)
            except Exception:
                self.log("could not restore the state:\n" + traceback.format_exc(), self.error_status)

    @staticmethod
    def _fmu_state_to_bytes(state):
        return pickle.dumps(state)

    @staticmethod
    def _fmu_state_from_bytes(state):
        return pickle.loads(state)
