"""The serialized FMU state (models.coupling.state_codec): plain data only. The codec's round trip
of every type and its refusal of every malformed input, with the reason; then the FMUs: a pickle
after a valid header never runs (in a fresh process), a truncated or foreign state is fmi2Error
with the reason logged, and a replay after a restore through bytes is bit-identical."""
import inspect
import io
import json
import math
import pickle
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest

from master.cosim import FmuCatenary, FmuPantograph, Vehicle, fmu_parameters
from master.fmu import FmuError, FmuInstance, build_fmus
from models.coupling.state_codec import FORMAT_VERSION, MAGIC, StateFormatError, decode_state, encode_state
from models.interface import BaseMotion, CatenaryInputs, PantographInputs
from tests.helpers import ROOT, short_line

MODEL = "PantocatCatenary"


# ------------------------------------------------------------------------------ helpers

def _same(a, b, path="state"):
    """a and b are the same tree: the same types everywhere, floats and arrays bit for bit."""
    assert type(a) is type(b), f"{path}: {type(a)} vs {type(b)}"
    if isinstance(a, dict):
        assert list(a) == list(b), path
        for key in a:
            _same(a[key], b[key], f"{path}.{key}")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{path}[{i}]")
    elif isinstance(a, (np.ndarray, np.generic)):
        assert a.dtype == b.dtype and np.shape(a) == np.shape(b), path
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes(), path
    elif isinstance(a, float):
        assert struct.pack("<d", a) == struct.pack("<d", b), path
    else:
        assert a == b, path


def _frame(ident, document, npz, version=1):
    """Bytes in the codec's layout around any JSON document and archive, with a correct CRC: what
    a crafted state can look like."""
    text = document if isinstance(document, bytes) else json.dumps(document).encode()
    body = b"".join([b"PCSTATE\0", struct.pack("<HH", version, len(ident)), ident.encode(),
                     struct.pack("<Q", len(text)), text, struct.pack("<Q", len(npz)), npz])
    return body + struct.pack("<I", zlib.crc32(body))


def _npz(**arrays):
    out = io.BytesIO()
    np.savez(out, **arrays)
    return out.getvalue()


class _Marker:
    """Unpickled, it creates the file ``path`` (pickle calls open(path, "w"))."""

    def __init__(self, path):
        self.path = str(path)

    def __reduce__(self):
        return (open, (self.path, "w"))


EVERY_TYPE = {
    "int": 3, "big": 2**80, "negative": -7, "float": 0.1, "integral_float": 2.0, "minus_zero": -0.0,
    "tiny": 5e-324, "huge": 1.7976931348623157e308, "nan": math.nan, "inf": math.inf, "-inf": -math.inf,
    "true": True, "false": False, "none": None, "text": "é \"$dict\" \ud800 \n", "empty": "",
    "list": [1, 2.0, "3", None, [], {}], "tuple": (1, (2.0,), []), "empty_tuple": (),
    "nested": {"a": {"b": {"c": [({"d": np.arange(3)},)]}}},
    "$dict": {"$tuple": 1, "$array": [], "": 0},                 # keys that look like markers are keys
    "f64": np.linspace(0.0, 1.0, 7), "f32": np.float32([1.5, math.nan]), "i64": np.arange(-3, 3),
    "u8": np.array([0, 255], np.uint8), "bool": np.array([True, False]), "c128": np.array([1 + 2j]),
    "big_endian": np.array([1.0, 2.0], ">f8"), "matrix": np.arange(12.0).reshape(3, 4),
    "fortran": np.asfortranarray(np.arange(6.0).reshape(2, 3)), "zero_d": np.array(4.0),
    "empty_array": np.zeros((0, 3)), "nan_array": np.array([math.nan, -math.inf, -0.0]),
    "np_float": np.float64(2.5), "np_int": np.int64(-4), "np_bool": np.bool_(True), "np_f32": np.float32(0.1),
    "np_complex": np.complex128(1 - 1j), "np_nan": np.float64("nan"),
}


# ------------------------------------------------------------------------------ the codec

def test_every_type_round_trips_exactly():
    data = encode_state(EVERY_TYPE, MODEL)
    assert data.startswith(MAGIC)
    back = decode_state(data, MODEL)
    _same(EVERY_TYPE, back)
    assert back["fortran"].flags.f_contiguous
    assert decode_state(encode_state(None, MODEL), MODEL) is None


def test_the_slaves_states_round_trip_exactly():
    """Every type that CatenarySlave.get_state and PantographSlave.get_state hold (int, float,
    numpy float64, bool, lists, float64/int64/bool arrays, nested dicts) comes back as it was."""
    from models.coupling.slaves import CatenarySlave, PantographSlave
    preset = short_line(**{"simulation.start_position": 70.0})
    sim = preset.simulation
    cat = CatenarySlave(preset)
    cat.initialize(positions=[70.0], speed=sim.speed, heads=None)
    pan = PantographSlave(preset.pantographs[0], time_step=sim.time_step)
    for n in range(5):
        pan.do_step(sim.time_step, PantographInputs.of(cat.outputs()[0], BaseMotion(0.0, 0.0), sim.speed))
        cat.do_step(sim.time_step, [CatenaryInputs(70.0 + sim.speed * n * sim.time_step, sim.speed, pan.force)])
    for state in (cat.get_state(), pan.get_state()):
        _same(state, decode_state(encode_state(state, MODEL), MODEL))
    assert isinstance(pan.get_state()["force"], np.float64)       # the numpy scalar stays one


class _Thing:
    pass


@pytest.mark.parametrize("value, reason", [
    (np.array([1, "a"], dtype=object), "dtype object"),
    (np.array(["a"]), "dtype <U1"),
    (np.zeros(2, [("a", "f8")]), "cannot be saved"),
    (np.array(["2020-01-01"], "datetime64[D]"), "dtype datetime64"),
    (np.str_("a"), "dtype <U1"),
    ({1: 2}, "str keys only"),
    ({1, 2}, "builtins.set"),
    (_Thing(), "_Thing"),
    (BaseMotion(0.0, 0.0), "BaseMotion"),                         # a named tuple is no plain tuple
    (np.ma.masked_array([1.0]), "MaskedArray"),
    (b"bytes", "builtins.bytes"),
    (pickle, "module"),
])
def test_what_the_format_does_not_hold_is_refused_at_encoding(value, reason):
    with pytest.raises(StateFormatError, match=reason):
        encode_state({"x": [value]}, MODEL)


def test_a_state_nested_too_deep_is_refused():
    deep: list = []
    for _ in range(100):
        deep = [deep]
    with pytest.raises(StateFormatError, match="nested deeper"):
        encode_state(deep, MODEL)
    with pytest.raises(StateFormatError, match="nested deeper"):
        decode_state(_frame(MODEL, {"arrays": [], "tree": deep}, _npz()), MODEL)


GOOD = encode_state({"x": np.arange(4.0), "n": 3}, MODEL)
ARRAY = {"arrays": [["<f8", [4]]], "tree": {"$dict": {"x": {"$array": 0}}}}


def _set_version(data, version):
    body = data[:8] + struct.pack("<H", version) + data[10:-4]
    return body + struct.pack("<I", zlib.crc32(body))


def _flip_in_json(data):
    at = data.index(b'"tree"') + 2
    return data[:at] + bytes([data[at] ^ 1]) + data[at + 1:]


def _inner_pickle():
    """An archive member a0.npy that is a pickle, not a .npy array."""
    out = io.BytesIO()
    import zipfile
    with zipfile.ZipFile(out, "w") as z:
        z.writestr("a0.npy", pickle.dumps([1.0, 2.0]))
    return out.getvalue()


def _savez_compressed():
    out = io.BytesIO()
    np.savez_compressed(out, a0=np.arange(4.0))
    return out.getvalue()


MALFORMED = {
    "empty": (b"", "truncated"),
    "not our format": (b"hello, this is no state at all", "not a pantocat state"),
    "a pickle": (pickle.dumps({"x": 1}), "looks like a pickle"),
    "a protocol-0 pickle": (pickle.dumps({"x": 1}, protocol=0), "not a pantocat state"),
    "json alone": (json.dumps(ARRAY).encode(), "not a pantocat state"),
    "wrong version": (_set_version(GOOD, FORMAT_VERSION + 1), f"format version {FORMAT_VERSION + 1}"),
    "wrong model": (encode_state({"x": 1}, "PantocatPantograph"), "a state of model 'PantocatPantograph'"),
    "truncated in the magic": (GOOD[:5], "truncated"),
    "truncated in the header": (GOOD[:11], "truncated: the length of the model identifier"),
    "truncated in the JSON": (GOOD[:40], "truncated: the JSON document"),
    "truncated in the npz": (GOOD[:-20], "truncated: the npz archive"),
    "truncated in the CRC": (GOOD[:-1], "truncated: the CRC-32"),
    "trailing bytes": (GOOD + b"\0", "1 trailing bytes"),
    "a state after the state": (GOOD + GOOD, "trailing bytes"),
    "a corrupted byte": (_flip_in_json(GOOD), "CRC-32 does not match"),
    "not JSON": (_frame(MODEL, b"{not json", _npz()), "JSON document cannot be read"),
    "not UTF-8": (_frame(MODEL, b'{"arrays": [], "tree": "\xff"}', _npz()), "JSON document cannot be read"),
    "NaN in the JSON": (_frame(MODEL, b'{"arrays": [], "tree": NaN}', _npz()), "strict JSON"),
    "a key twice": (_frame(MODEL, b'{"arrays": [], "tree": 1, "tree": 2}', _npz()), "twice"),
    "no envelope": (_frame(MODEL, [1, 2], _npz()), '"arrays" and "tree"'),
    "an unknown marker": (_frame(MODEL, {"arrays": [], "tree": {"$eval": "__import__('os')"}}, _npz()),
                          "unknown marker '\\$eval'"),
    "a plain object": (_frame(MODEL, {"arrays": [], "tree": {"a": 1, "b": 2}}, _npz()), "must be one marker"),
    "a bad float marker": (_frame(MODEL, {"arrays": [], "tree": {"$float": "1e5"}}, _npz()), "unknown marker"),
    "a bad tuple marker": (_frame(MODEL, {"arrays": [], "tree": {"$tuple": {"$dict": {}}}}, _npz()),
                           "unknown marker '\\$tuple'"),
    "an array index out of range": (_frame(MODEL, {"arrays": [], "tree": {"$array": 0}}, _npz()),
                                    "the archive has 0 arrays"),
    "an array used twice": (_frame(MODEL, {"arrays": [["<f8", [4]]], "tree": [{"$array": 0}, {"$array": 0}]},
                                   _npz(a0=np.arange(4.0))), "used twice"),
    "an array used nowhere": (_frame(MODEL, {"arrays": [["<f8", [4]]], "tree": None}, _npz(a0=np.arange(4.0))),
                              "used nowhere"),
    "a scalar of an array": (_frame(MODEL, {"arrays": [["<f8", [4]]], "tree": {"$scalar": 0}},
                                    _npz(a0=np.arange(4.0))), "shape \\(4,\\)"),
    "an object dtype declared": (_frame(MODEL, {"arrays": [["|O", [1]]], "tree": {"$array": 0}},
                                        _npz(a0=np.array([None], object))), "dtype object"),
    "an object array in the npz": (_frame(MODEL, ARRAY, _npz(a0=np.array([1.0, None, 2.0, 3.0], object))),
                                   "a0.npy has dtype object"),
    "a string array": (_frame(MODEL, {"arrays": [["<U3", [1]]], "tree": {"$array": 0}}, _npz(a0=np.array(["abc"]))),
                       "dtype <U3"),
    "a structured dtype": (_frame(MODEL, {"arrays": [["f8,O", [1]]], "tree": {"$array": 0}}, _npz()),
                           "only numeric and bool"),
    "no dtype": (_frame(MODEL, {"arrays": [["nonsense", [1]]], "tree": {"$array": 0}}, _npz()), "no numpy dtype"),
    "a bad declaration": (_frame(MODEL, {"arrays": [["<f8", [-1]]], "tree": {"$array": 0}}, _npz()),
                          "\\[dtype, shape\\] expected"),
    "an npz holding a pickle": (_frame(MODEL, ARRAY, _inner_pickle()), "a0.npy is not a .npy array"),
    "a pickle for the npz": (_frame(MODEL, ARRAY, pickle.dumps(np.arange(4.0))), "no zip archive"),
    "garbage for the npz": (_frame(MODEL, ARRAY, b"PK\x03\x04" + b"\0" * 40), "npz archive cannot be read"),
    "a compressed member": (_frame(MODEL, ARRAY, _savez_compressed()), "compressed"),
    "an array missing": (_frame(MODEL, ARRAY, _npz()), "holds \\[\\], the JSON document declares \\['a0.npy'\\]"),
    "an array too many": (_frame(MODEL, ARRAY, _npz(a0=np.arange(4.0), a1=np.arange(2.0))), "declares"),
    "another dtype": (_frame(MODEL, ARRAY, _npz(a0=np.arange(4))), "holds a int64 array"),
    "another shape": (_frame(MODEL, ARRAY, _npz(a0=np.arange(5.0))), "of shape \\(5,\\)"),
}


@pytest.mark.parametrize("name", list(MALFORMED))
def test_malformed_bytes_are_refused_with_the_reason(name):
    data, reason = MALFORMED[name]
    with pytest.raises(StateFormatError, match=reason):
        decode_state(data, MODEL)


def test_a_member_shorter_than_its_header_says_is_refused():
    """A .npy member whose data is cut short (the archive's own sizes made to agree)."""
    import zipfile
    member = io.BytesIO()
    np.lib.format.write_array(member, np.arange(4.0))
    out = io.BytesIO()
    with zipfile.ZipFile(out, "w") as z:
        z.writestr("a0.npy", member.getvalue()[:-8])
    with pytest.raises(StateFormatError, match="a0.npy has 152 bytes, its header says 160"):
        decode_state(_frame(MODEL, ARRAY, out.getvalue()), MODEL)


def test_decoding_a_pickle_never_runs_it(tmp_path):
    pickle.loads(pickle.dumps(_Marker(tmp_path / "control")))        # such a payload is live
    assert (tmp_path / "control").exists()
    marker = _Marker(tmp_path / "marker")
    payload = pickle.dumps(marker)
    crafted = [payload, MAGIC + payload, GOOD[:10] + payload, GOOD[:-4] + payload,
               _frame(MODEL, ARRAY, payload),
               _frame(MODEL, {"arrays": [["|O", [1]]], "tree": {"$array": 0}}, _npz(a0=np.array([marker], object))),
               _frame(MODEL, ARRAY, _npz(a0=np.array([marker] * 4, object)))]
    for data in crafted:
        with pytest.raises(StateFormatError):
            decode_state(data, MODEL)
    assert not (tmp_path / "marker").exists()


# ------------------------------------------------------------------------------ the FMUs

@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    return build_fmus(tmp_path_factory.mktemp("fmus"), force=True)


@pytest.fixture(scope="module")
def line(tmp_path_factory):
    path = tmp_path_factory.mktemp("line") / "line.toml"
    path.write_text(short_line(**{"simulation.start_position": 50.0}).to_toml())
    return path


CRAFTED = '''
import json, os, pickle, sys, io, struct, zlib
import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

fmu, line, marker, binary = sys.argv[1:5]          # binary: "own" or "stock" (pythonfmu's)
messages = []
LOGGER = fmi2CallbackLoggerTYPE(lambda env, name, status, category, message:
                                messages.append([status, message.decode("utf-8", "replace")]))
cb = fmi2CallbackFunctions()
cb.logger, cb.allocateMemory, cb.freeMemory = LOGGER, defaultCallbacks.allocateMemory, defaultCallbacks.freeMemory
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
slave = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="crafted")
slave.instantiate(callbacks=cb, loggingOn=binary == "stock")   # pythonfmu's binary: messages with logging on
slave.setupExperiment(startTime=0.0)
slave.enterInitializationMode()
if "preset" in vr:
    slave.setString([vr["preset"]], [line])
if md.coSimulation.modelIdentifier == "PantocatCatenary":
    slave.setReal([vr["position"]], [50.0])
slave.exitInitializationMode()

class Marker:
    def __reduce__(self):
        return (open, (marker, "w"))

FRAME

state = slave.getFMUstate()
blob = slave.serializeFMUstate(state)
# this FMU's own valid header: "PCFMUST1", the GUID, NUL, the mode (pythonfmu's binary writes none)
header = blob[:8 + len(md.guid) + 2] if binary == "own" else b""
model = md.coSimulation.modelIdentifier
evil = pickle.dumps(Marker())
declared = {"arrays": [["|O", [1]]], "tree": {"$array": 0}}
lying = {"arrays": [["<f8", [1]]], "tree": {"$array": 0}}
npz = io.BytesIO()
np.savez(npz, a0=np.array([Marker()], object))          # an object array: pickles inside the npz
crafted = {"pickle": header + evil, "pickle_protocol_0": header + pickle.dumps(Marker(), protocol=0),
           "object_array": header + _frame(model, declared, npz.getvalue()),
           "object_array_declared_f8": header + _frame(model, lying, npz.getvalue())}
out = {"ours": blob[len(header):].startswith(b"PCSTATE\\0")}
for name, data in crafted.items():
    try:
        copy = slave.deSerializeFMUstate(data)
        out[name] = 0
        try:                                             # pythonfmu's binary cannot refuse it: set refuses
            slave.setFMUstate(copy)
            out[name + "_set"] = 0
        except FMICallException as err:
            out[name + "_set"] = err.status
    except FMICallException as err:
        out[name] = err.status
    out[name + "_message"] = messages[-1][1] if messages else ""
out["marker"] = os.path.exists(marker)
slave.doStep(0.0, 1e-3)                                  # the instance goes on
slave.setFMUstate(slave.deSerializeFMUstate(blob))
out["restored"] = True
slave.freeFMUstate(state)
slave.terminate()
slave.freeInstance()
out["marker"] = out["marker"] or os.path.exists(marker)
print(json.dumps(out))
'''


@pytest.mark.fmu
@pytest.mark.parametrize("name", ["PantocatCatenary", "PantocatPantograph", "PantocatVehicle"])
def test_a_pickle_after_a_valid_header_is_refused_and_never_runs(fmus, line, name, tmp_path):
    """Bytes with this FMU's valid header (GUID, mode) and then a pickle whose unpickling creates a
    file, or a state of our layout whose npz holds pickles: fmpy's deSerializeFMUstate returns
    fmi2Error with the reason logged, the file is never created, and the instance goes on. In a
    fresh process: a crash there fails this test instead of ending pytest."""
    marker = tmp_path / "marker"
    out = _crafted(fmus[name], line, marker, "own")
    assert out["ours"] is True                               # the header is the binary's, all of it
    for case, reason in (("pickle", "looks like a pickle"), ("pickle_protocol_0", "not a pantocat state"),
                         ("object_array", "dtype object"), ("object_array_declared_f8", "a0.npy has dtype object")):
        assert out[case] == 3, case                         # fmi2Error
        assert "fmi2DeSerializeFMUstate: refused" in out[case + "_message"] and reason in out[case + "_message"]
    assert out["marker"] is False and not marker.exists()
    assert out["restored"] is True


def _crafted(fmu, line, marker, binary):
    script = CRAFTED.replace("FRAME", inspect.getsource(_frame))
    proc = subprocess.run([sys.executable, "-c", script, str(fmu), str(line), str(marker), binary],
                          capture_output=True, text=True, timeout=300, cwd=ROOT)
    lines = proc.stdout.strip().splitlines()
    # pythonfmu's own binary is known to abort now and then at process exit, after the FMU was freed
    # (docs/reliability.md, "Not yet done"): with it, a signal after the whole result was printed is
    # that, not this test's concern; any other ending must be a clean exit
    at_exit = binary == "stock" and proc.returncode < 0 and lines and lines[-1].startswith("{")
    assert proc.returncode == 0 or at_exit, f"exit {proc.returncode}: " + proc.stderr[-3000:]
    return json.loads(lines[-1])


@pytest.mark.fmu
def test_with_pythonfmus_binary_a_crafted_state_never_runs_and_a_real_one_restores(line, tmp_path, monkeypatch):
    """pythonfmu's binary (PANTOCAT_FMU_BINARY=stock) calls the byte conversion on the class and
    cannot return fmi2Error from it without fmi2Fatal: the crafted state deserializes with fmi2OK
    but is never run, and setting it changes nothing and logs the reason."""
    monkeypatch.setenv("PANTOCAT_FMU_BINARY", "stock")
    built = build_fmus(tmp_path / "stock", force=True)
    marker = tmp_path / "marker"
    out = _crafted(built["PantocatCatenary"], line, marker, "stock")
    assert out["ours"] is True
    for case in ("pickle", "pickle_protocol_0", "object_array", "object_array_declared_f8"):
        assert "fmi2SetFMUstate: a state that was refused" in out[case + "_message"], case
    assert "looks like a pickle" in out["pickle_message"]
    assert out["marker"] is False and not marker.exists()
    assert out["restored"] is True


def _serialized(fmu):
    """This FMU's current state as bytes, and the length of the binary's header before our layout."""
    state = fmu.get_state()
    blob = fmu.slave.serializeFMUstate(state)
    fmu.free_state(state)
    return blob, blob.index(MAGIC)


def _refused(fmu, data):
    with pytest.raises(FmuError) as err:
        fmu.call("deSerializeFMUstate", fmu.slave.deSerializeFMUstate, data)
    assert err.value.status == 3
    return fmu.messages[-1]


@pytest.mark.fmu
def test_truncated_trailing_and_foreign_states_are_refused(fmus, line):
    with FmuInstance(fmus["PantocatCatenary"], "cat") as cat, FmuInstance(fmus["PantocatPantograph"], "pan") as pan:
        cat.setup({"preset": str(line)}, {"position": 50.0})
        pan.setup({"preset": str(line)}, {"wire_height": 0.0})
        blob, header = _serialized(cat)
        for cut in (len(blob) - 1, len(blob) - 1000, header + 20, header + 3):
            assert "fmi2DeSerializeFMUstate: refused: truncated" in _refused(cat, blob[:cut])
        assert "not a serialized state" in _refused(cat, blob[:header - 1])    # the binary's own check
        assert "1 trailing bytes" in _refused(cat, blob + b"\0")
        corrupted = bytearray(blob)
        corrupted[-100] ^= 0xFF
        assert "CRC-32" in _refused(cat, bytes(corrupted))
        pan_blob, pan_header = _serialized(pan)
        message = _refused(cat, blob[:header] + pan_blob[pan_header:])   # the catenary's header, a pantograph state
        assert "a state of model 'PantocatPantograph', not of 'PantocatCatenary'" in message
        extra = encode_state({"log": 1, "_slave_state": None, "_failed": None}, "PantocatCatenary")
        assert "holds what this FMU has not: ['log']" in _refused(cat, blob[:header] + extra)
        cat.set_state(cat.slave.deSerializeFMUstate(blob))                # the instance goes on
        cat.do_step(0.0, short_line().simulation.time_step)


@pytest.mark.fmu
def test_a_restore_through_bytes_replays_the_coupled_fmus_bit_identically(fmus, tmp_path):
    """Serialized at step 100, 150 steps on, deserialized and set: the same 150 steps again, bit
    for bit (the catenary and the pantograph, coupled as the master couples them)."""
    preset = short_line(**{"simulation.start_position": 70.0, "pantograph.static_uplift": 250.0})
    path = tmp_path / "line.toml"
    path.write_text(preset.to_toml())
    h = preset.simulation.time_step
    with FmuInstance(fmus["PantocatCatenary"], "cat") as c, FmuInstance(fmus["PantocatPantograph"], "pan") as p:
        cat_par, pan_par = fmu_parameters(preset, str(path))
        cat, pan = FmuCatenary(c, cat_par), FmuPantograph(p, pan_par[0])
        vehicle = Vehicle(70.0, preset.simulation.speed)
        base = BaseMotion(0.0, 0.0)
        cat.initialize([70.0], vehicle.speed)
        pan.initialize(PantographInputs.of(cat.outputs()[0], base, vehicle.speed))

        def advance(n0, count):
            out = []
            for n in range(n0, n0 + count):
                pan.step(n * h, h, PantographInputs.of(cat.outputs()[0], base, vehicle.speed))
                f = pan.outputs().contact_force
                cat.step(n * h, h, [CatenaryInputs(vehicle.position(n * h), vehicle.speed, f)])
                out.append((f, *cat.outputs()[0], *c.get_reals(["dropper_force_3"]),
                            *p.get_reals(["head_height"])))
            return out

        advance(0, 100)
        blobs = [_serialized(fmu)[0] for fmu in (c, p)]
        first = advance(100, 150)
        for fmu, blob in zip((c, p), blobs):
            fmu.set_state(fmu.slave.deSerializeFMUstate(blob))
        second = advance(100, 150)
    assert len(first) == 150 and first == second
    assert len({row[0] for row in first}) > 100               # the contact force varies: a real replay


@pytest.mark.fmu
def test_a_restore_through_bytes_replays_the_vehicle_bit_identically(fmus, tmp_path):
    t = np.arange(0.0, 1.0, 1e-3)
    z = 0.01 * np.sin(7.0 * t)
    csv = "time_s,displacement_m\n" + "".join(f"{a!r},{b!r}\n" for a, b in zip(t.tolist(), z.tolist()))
    roof = tmp_path / "roof.csv"
    roof.write_text(csv)
    h = 1e-3
    names = ["position", "position_2", "base_displacement", "base_velocity", "base_displacement_2"]
    with FmuInstance(fmus["PantocatVehicle"], "veh") as fmu:
        fmu.setup({"start_position": 100.0, "speed": 83.3, "pantographs": 2, "offset_2": 30.0,
                   "roof_motion": str(roof)})

        def advance(n0, count):
            out = []
            for n in range(n0, n0 + count):
                fmu.do_step(n * h, h)
                out.append(tuple(fmu.get_reals(names)))
            return out

        advance(0, 100)
        blob, _ = _serialized(fmu)
        first = advance(100, 150)
        fmu.set_state(fmu.slave.deSerializeFMUstate(blob))
        second = advance(100, 150)
    assert first == second
    assert len({row[2] for row in first}) > 100                # the roof moves


def test_the_fmu_code_uses_no_pickle():
    for folder in ("fmus", "models"):
        for path in (ROOT / folder).rglob("*.py"):
            text = Path(path).read_text(encoding="utf-8")
            assert "import pickle" not in text and "pickle.load" not in text, path
