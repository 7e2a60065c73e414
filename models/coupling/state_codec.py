"""The serialized FMU state: plain data in a versioned, checked layout (never a pickle).

A state is a tree of dicts with str keys, lists, tuples, str, bool, int, float (NaN and the
infinities too), None, numpy arrays and numpy scalars of a numeric or bool dtype. :func:`encode_state`
writes it as (integers little-endian)::

    magic "PCSTATE\\0" (8 bytes) | format version (uint16) | length n (uint16) | model identifier
    (n bytes, ASCII) | length j (uint64) | JSON document (j bytes, UTF-8) | length z (uint64) |
    .npz archive (z bytes, np.savez) | CRC-32 of every byte before it (uint32)

The JSON document is ``{"arrays": [[dtype, shape], ...], "tree": T}``: in T a list is a JSON
array, a str, bool, int, finite float or None is itself, and every JSON object is one marker of
exactly one key: ``{"$dict": {...}}``, ``{"$tuple": [...]}``, ``{"$float": "nan" | "inf" |
"-inf"}``, ``{"$array": i}`` and ``{"$scalar": i}`` (member ``a<i>.npy`` of the archive, declared
by ``arrays[i]``; a scalar is a 0-d member). Every array is used exactly once.

:func:`decode_state` takes back only what :func:`encode_state` writes, for the model it is given: any other
magic, version or model identifier, a truncated input or trailing bytes, a wrong CRC, a JSON
document that is not strict JSON or holds an unknown marker, an archive whose members are not
exactly the declared arrays (stored uncompressed, of a numeric or bool dtype, of the declared
dtype and shape, each of the length its header says) is refused with :class:`StateFormatError`
and its reason. Nothing in a state is ever executed: the JSON is parsed by :mod:`json`, the arrays
are read by ``np.load(..., allow_pickle=False)`` after their headers were checked.

Kept in the physics package (bundled into every FMU) so that the FMUs, the master and the tests
share one codec with nothing of FMI in it.
"""
from __future__ import annotations

import io
import json
import math
import struct
import zipfile
import zlib
from typing import Any

import numpy as np

MAGIC = b"PCSTATE\0"
FORMAT_VERSION = 1
#: the numpy dtype kinds an array may have: bool, signed and unsigned integers, floats, complex
ARRAY_KINDS = "biufc"
#: nesting depth of the state tree
MAX_DEPTH = 64

_U16 = struct.Struct("<H")
_U64 = struct.Struct("<Q")
_U32 = struct.Struct("<I")
_FLOATS = {"nan": math.nan, "inf": math.inf, "-inf": -math.inf}
_MARKERS = ("$dict", "$tuple", "$float", "$array", "$scalar")


class StateFormatError(ValueError):
    """Bytes that are not a state of this format and model, or a state that cannot be written."""


# ------------------------------------------------------------------------------------ encoding

class _Encoder:
    def __init__(self) -> None:
        self.arrays: list[np.ndarray] = []

    def _member(self, value: np.ndarray, path: str) -> int:
        if value.dtype.kind not in ARRAY_KINDS or value.dtype.hasobject:
            raise StateFormatError(f"{path}: an array of dtype {value.dtype} cannot be saved (numeric or bool only)")
        self.arrays.append(value)
        return len(self.arrays) - 1

    def tree(self, value: Any, path: str, depth: int) -> Any:
        if depth > MAX_DEPTH:
            raise StateFormatError(f"{path}: the state is nested deeper than {MAX_DEPTH} levels")
        kind = type(value)
        if value is None or kind in (bool, int, str):
            return value
        if kind is float:
            return value if math.isfinite(value) else {"$float": repr(value)}
        if kind is list:
            return [self.tree(v, f"{path}[{i}]", depth + 1) for i, v in enumerate(value)]
        if kind is tuple:
            return {"$tuple": [self.tree(v, f"{path}[{i}]", depth + 1) for i, v in enumerate(value)]}
        if kind is dict:
            out = {}
            for key, v in value.items():
                if type(key) is not str:
                    raise StateFormatError(f"{path}: a dict key {key!r} of type {type(key).__name__} cannot be "
                                           "saved (str keys only)")
                out[key] = self.tree(v, f"{path}.{key}", depth + 1)
            return {"$dict": out}
        if kind is np.ndarray:
            return {"$array": self._member(value, path)}
        if isinstance(value, np.generic) and kind.__module__ == "numpy":
            return {"$scalar": self._member(np.asarray(value), path)}
        raise StateFormatError(f"{path}: a value of type {kind.__module__}.{kind.__qualname__} cannot be saved")


def encode_state(state: Any, model_identifier: str) -> bytes:
    """The bytes of ``state`` (a tree of the types of this module's docstring) for the model
    ``model_identifier``; raises :class:`StateFormatError` for anything else."""
    ident = _identifier(model_identifier)
    encoder = _Encoder()
    tree = encoder.tree(state, "state", 0)
    arrays = encoder.arrays
    document = {"arrays": [[a.dtype.str, list(a.shape)] for a in arrays], "tree": tree}
    text = json.dumps(document, allow_nan=False, separators=(",", ":")).encode("ascii")
    archive = io.BytesIO()
    members: dict[str, Any] = {f"a{i}": a for i, a in enumerate(arrays)}
    np.savez(archive, allow_pickle=False, **members)
    npz = archive.getvalue()
    body = b"".join([MAGIC, _U16.pack(FORMAT_VERSION), _U16.pack(len(ident)), ident,
                     _U64.pack(len(text)), text, _U64.pack(len(npz)), npz])
    return body + _U32.pack(zlib.crc32(body))


def _identifier(model_identifier: str) -> bytes:
    try:
        ident = model_identifier.encode("ascii")
    except (AttributeError, UnicodeEncodeError):
        raise StateFormatError(f"model identifier {model_identifier!r}: ASCII text expected") from None
    if not 0 < len(ident) <= 0xFFFF:
        raise StateFormatError(f"model identifier {model_identifier!r}: 1 to 65535 characters expected")
    return ident


# ------------------------------------------------------------------------------------ decoding

class _Reader:
    def __init__(self, data: bytes) -> None:
        self.data, self.at = data, 0

    def take(self, n: int, what: str) -> bytes:
        left = len(self.data) - self.at
        if n > left:
            raise StateFormatError(f"truncated: the {what} needs {n} bytes, {left} are left")
        out = self.data[self.at:self.at + n]
        self.at += n
        return out

    def number(self, layout: struct.Struct, what: str) -> int:
        return int(layout.unpack(self.take(layout.size, what))[0])


def decode_state(data: bytes, model_identifier: str) -> Any:
    """The state in ``data`` (bytes of :func:`encode_state` for ``model_identifier``); raises
    :class:`StateFormatError` with the reason for anything else."""
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise StateFormatError(f"bytes expected, got {type(data).__name__}")
    try:
        return _decode(bytes(data), model_identifier)
    except StateFormatError:
        raise
    except Exception as err:        # whatever else malformed bytes make a reader raise is a refusal too
        raise StateFormatError(f"the state cannot be read: {type(err).__name__}: {err}") from None


def _decode(data: bytes, model_identifier: str) -> Any:
    reader = _Reader(data)
    if data[:len(MAGIC)] != MAGIC:
        if data[:1] == b"\x80":
            raise StateFormatError("not a pantocat state: it looks like a pickle, which is never loaded")
        if len(data) < len(MAGIC) and MAGIC.startswith(data):
            raise StateFormatError(f"truncated: {len(data)} bytes, the magic alone has {len(MAGIC)}")
        raise StateFormatError(f"not a pantocat state (magic {data[:len(MAGIC)]!r}, expected {MAGIC!r})")
    reader.take(len(MAGIC), "magic")
    version = reader.number(_U16, "format version")
    if version != FORMAT_VERSION:
        raise StateFormatError(f"format version {version}: only version {FORMAT_VERSION} is read")
    ident = reader.take(reader.number(_U16, "length of the model identifier"), "model identifier")
    expected = _identifier(model_identifier)
    if ident != expected:
        shown = ident.decode("ascii", "replace")
        raise StateFormatError(f"a state of model {shown!r}, not of {model_identifier!r}")
    text = reader.take(reader.number(_U64, "length of the JSON document"), "JSON document")
    npz = reader.take(reader.number(_U64, "length of the npz archive"), "npz archive")
    body_end = reader.at
    crc = reader.number(_U32, "CRC-32")
    if reader.at != len(data):
        raise StateFormatError(f"{len(data) - reader.at} trailing bytes after the state")
    if zlib.crc32(data[:body_end]) != crc:
        raise StateFormatError("the CRC-32 does not match: the state is corrupted")
    declared, tree = _document(text)
    arrays = _arrays(npz, declared)
    used = [False] * len(arrays)
    state = _tree(tree, arrays, used, "state", 0)
    if not all(used):
        raise StateFormatError(f"array a{used.index(False)} of the archive is used nowhere in the state")
    return state


def _no_constant(name: str) -> Any:
    raise StateFormatError(f"the JSON document holds {name}, which strict JSON has not")


def _pairs(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise StateFormatError(f"the JSON document has the key {key!r} twice in one object")
        out[key] = value
    return out


def _document(text: bytes) -> tuple[list[tuple[np.dtype, tuple[int, ...]]], Any]:
    try:
        document = json.loads(text.decode("utf-8"), parse_constant=_no_constant, object_pairs_hook=_pairs)
    except StateFormatError:
        raise
    except (UnicodeDecodeError, ValueError, RecursionError) as err:
        raise StateFormatError(f"the JSON document cannot be read: {err}") from None
    if type(document) is not dict or set(document) != {"arrays", "tree"}:
        raise StateFormatError('the JSON document must be an object of "arrays" and "tree"')
    declared = document["arrays"]
    if type(declared) is not list:
        raise StateFormatError('"arrays" must be a list of [dtype, shape]')
    out = []
    for i, entry in enumerate(declared):
        if (type(entry) is not list or len(entry) != 2 or type(entry[0]) is not str or type(entry[1]) is not list
                or not all(type(n) is int and n >= 0 for n in entry[1])):
            raise StateFormatError(f"arrays[{i}] = {entry!r}: [dtype, shape] expected")
        try:
            dtype = np.dtype(entry[0])
        except (TypeError, ValueError):
            raise StateFormatError(f"arrays[{i}]: {entry[0]!r} is no numpy dtype") from None
        _check_dtype(dtype, f"array a{i}")
        out.append((dtype, tuple(entry[1])))
    return out, document["tree"]


def _check_dtype(dtype: np.dtype, what: str) -> None:
    if dtype.kind not in ARRAY_KINDS or dtype.hasobject or dtype.fields is not None or dtype.subdtype is not None:
        raise StateFormatError(f"{what} has dtype {dtype}: only numeric and bool arrays are read")


def _arrays(npz: bytes, declared: list[tuple[np.dtype, tuple[int, ...]]]) -> list[np.ndarray]:
    names = [f"a{i}.npy" for i in range(len(declared))]
    if npz[:4] not in (b"PK\x03\x04", b"PK\x05\x06"):
        raise StateFormatError(f"the npz archive is no zip archive (it begins with {npz[:4]!r})")
    try:
        archive = zipfile.ZipFile(io.BytesIO(npz))
    except (zipfile.BadZipFile, ValueError, OSError) as err:
        raise StateFormatError(f"the npz archive cannot be read: {err}") from None
    with archive:
        members = archive.infolist()
        found = [m.filename for m in members]
        if found != names:
            raise StateFormatError(f"the npz archive holds {found}, the JSON document declares {names}")
        if sum(m.file_size for m in members) > len(npz):
            raise StateFormatError("the npz archive's members are larger than the archive")
        for member, (dtype, shape) in zip(members, declared):
            _check_member(archive, member, dtype, shape)
    try:
        with np.load(io.BytesIO(npz), allow_pickle=False) as loaded:
            arrays = [loaded[name[:-4]] for name in names]
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as err:
        raise StateFormatError(f"the npz archive cannot be read: {err}") from None
    for name, array, (dtype, shape) in zip(names, arrays, declared):
        if type(array) is not np.ndarray or array.dtype != dtype or array.shape != shape:
            raise StateFormatError(f"{name} is not the declared {dtype} array of shape {shape}")
    return arrays


def _check_member(archive: zipfile.ZipFile, member: zipfile.ZipInfo, dtype: np.dtype,
                  shape: tuple[int, ...]) -> None:
    """Check the header of one .npy member before numpy reads it: a plain numeric array, stored,
    of the declared dtype and shape, as long as its header says."""
    name = member.filename
    if member.compress_type != zipfile.ZIP_STORED or member.compress_size != member.file_size:
        raise StateFormatError(f"{name} is compressed (np.savez stores its members)")
    fmt = np.lib.format
    try:
        with archive.open(member) as f:
            version = fmt.read_magic(f)
            if version == (1, 0):
                header = fmt.read_array_header_1_0(f)
            elif version == (2, 0):
                header = fmt.read_array_header_2_0(f)
            else:
                raise StateFormatError(f"{name}: .npy format version {version} is not read")
            offset = f.tell()
    except StateFormatError:
        raise
    except (ValueError, OSError, EOFError, SyntaxError, zipfile.BadZipFile) as err:
        raise StateFormatError(f"{name} is not a .npy array: {err}") from None
    got_shape, _, got_dtype = header
    _check_dtype(got_dtype, name)
    if got_dtype != dtype or tuple(got_shape) != shape:
        raise StateFormatError(f"{name} holds a {got_dtype} array of shape {tuple(got_shape)}, the JSON document "
                               f"declares {dtype} of shape {shape}")
    size = offset + got_dtype.itemsize * math.prod(shape)
    if member.file_size != size:
        raise StateFormatError(f"{name} has {member.file_size} bytes, its header says {size}")


def _tree(node: Any, arrays: list[np.ndarray], used: list[bool], path: str, depth: int) -> Any:
    if depth > MAX_DEPTH:
        raise StateFormatError(f"{path}: the state is nested deeper than {MAX_DEPTH} levels")
    kind = type(node)
    if node is None or kind in (bool, int, str):
        return node
    if kind is float:
        if not math.isfinite(node):
            raise StateFormatError(f"{path}: a non-finite number outside a $float marker")
        return node
    if kind is list:
        return [_tree(v, arrays, used, f"{path}[{i}]", depth + 1) for i, v in enumerate(node)]
    if kind is not dict or len(node) != 1:
        raise StateFormatError(f"{path}: a JSON object must be one marker of {', '.join(_MARKERS)}, got "
                               f"{sorted(node) if kind is dict else kind.__name__}")
    (marker, value), = node.items()
    if marker == "$dict" and type(value) is dict:
        return {key: _tree(v, arrays, used, f"{path}.{key}", depth + 1) for key, v in value.items()}
    if marker == "$tuple" and type(value) is list:
        return tuple(_tree(v, arrays, used, f"{path}[{i}]", depth + 1) for i, v in enumerate(value))
    if marker == "$float" and type(value) is str and value in _FLOATS:
        return _FLOATS[value]
    if marker in ("$array", "$scalar") and type(value) is int:
        if not 0 <= value < len(arrays):
            raise StateFormatError(f"{path}: {marker} {value}: the archive has {len(arrays)} arrays")
        if used[value]:
            raise StateFormatError(f"{path}: array a{value} is used twice")
        used[value] = True
        array = arrays[value]
        if marker == "$array":
            return array
        if array.shape != ():
            raise StateFormatError(f"{path}: $scalar {value} is an array of shape {array.shape}")
        return array[()]
    raise StateFormatError(f"{path}: unknown marker {marker!r} (or a bad value for it: {value!r:.60})")
