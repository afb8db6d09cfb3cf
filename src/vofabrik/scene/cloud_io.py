"""Point-cloud files: ``.npy``, ``.ply``, ``.pcd`` (ASCII, binary, binary_compressed) and text.

:func:`read_points` returns the raw ``(N, 3)`` points [m] of a file, non-finite rows included;
:func:`finite_points` applies the policy for NaN / infinite points (drop them or refuse) and
refuses empty clouds. Errors are :class:`PointFileError`, naming the file and the field at fault.

PLY goes through trimesh (a dependency of yourdfpy, so always installed); PCD is read here, from
the format's documented header (``VERSION``, ``FIELDS``, ``SIZE``, ``TYPE``, ``COUNT``, ``WIDTH``,
``HEIGHT``, ``VIEWPOINT``, ``POINTS``, ``DATA``): no small well-kept PCD reader exists on PyPI.
"""

from __future__ import annotations

import enum
import io
import struct
from pathlib import Path
from typing import Any

import numpy as np

from vofabrik.errors import FileFieldError

#: File suffixes :func:`read_points` knows.
SUFFIXES = (".npy", ".ply", ".pcd", ".xyz", ".txt", ".csv")
#: PCD ``TYPE`` letter and ``SIZE`` to a numpy type (little-endian, as PCL writes).
_PCD_TYPES = {
    ("F", 4): "<f4",
    ("F", 8): "<f8",
    ("I", 1): "<i1",
    ("I", 2): "<i2",
    ("I", 4): "<i4",
    ("I", 8): "<i8",
    ("U", 1): "<u1",
    ("U", 2): "<u2",
    ("U", 4): "<u4",
    ("U", 8): "<u8",
}
#: Largest PCD header [bytes] read before giving up on finding ``DATA``.
_PCD_HEADER_MAX = 1 << 16


class NonFinite(enum.Enum):
    """What to do with points that have a NaN or infinite coordinate."""

    DROP = "drop"
    """Leave them out (depth sensors mark pixels without a return this way)."""
    REFUSE = "refuse"
    """Raise :class:`PointFileError`."""


class PointFileError(FileFieldError):
    """A point cloud that cannot be used; the message names the file (or frame) and the field."""


def read_points(path: str | Path) -> np.ndarray:
    """The points ``(N, 3)`` [m] of a cloud file, as stored (non-finite rows kept).

    ``.npy``: an ``(N, 3)`` (or ``(N, >3)``, first three columns) numeric array, no pickles.
    ``.ply``: the vertices (via trimesh). ``.pcd``: the ``x y z`` fields (any other fields are
    skipped). ``.xyz`` / ``.txt``: whitespace-separated, ``.csv``: comma-separated rows.

    Raises:
        PointFileError: missing or unreadable file, unknown suffix, malformed header or data,
            no ``x y z`` fields, wrong array shape.
    """
    p = Path(path)
    src = str(p)
    suffix = p.suffix.lower()
    if suffix not in SUFFIXES:
        raise PointFileError(src, "file", p.name, f"point files must end in {', '.join(SUFFIXES)}")
    if not p.is_file():
        raise PointFileError(src, "file", src, "no such file")
    try:
        if suffix == ".npy":
            pts: Any = np.load(p, allow_pickle=False)
        elif suffix == ".ply":
            pts = _read_ply(p)
        elif suffix == ".pcd":
            pts = _read_pcd(p)
        else:
            pts = np.loadtxt(p, delimiter="," if suffix == ".csv" else None, ndmin=2)
    except PointFileError:
        raise
    except OSError as exc:
        raise PointFileError(src, "file", src, f"cannot read: {exc.strerror or exc}") from None
    except Exception as exc:  # the readers' own complaints about malformed content
        msg = " ".join(str(exc).split())[:200]
        raise PointFileError(src, "data", p.name, f"cannot read points: {msg}") from None
    return _as_points(pts, src)


def _as_points(pts: Any, src: str) -> np.ndarray:
    arr = np.asarray(pts)
    if arr.dtype.kind not in "fiu":
        raise PointFileError(src, "dtype", str(arr.dtype), "expected a numeric array")
    if arr.ndim != 2 or arr.shape[1] < 3:
        raise PointFileError(src, "shape", arr.shape, "expected an (N, 3) array of points")
    return np.ascontiguousarray(arr[:, :3], dtype=np.float64)


def finite_points(
    points: object, source: str = "<points>", non_finite: NonFinite = NonFinite.DROP
) -> tuple[np.ndarray, int]:
    """Points ``(k, 3)`` [m] with the non-finite ones dropped or refused, and how many dropped.

    Raises:
        PointFileError: not an ``(N, 3)`` numeric array; a non-finite point with
            ``NonFinite.REFUSE``; no (finite) point left: an empty cloud cannot be told from a
            blind sensor, so it is refused rather than read as free space.
    """
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError):
        raise PointFileError(source, "points", type(points).__name__, "expected numbers") from None
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, 3)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise PointFileError(source, "shape", arr.shape, "expected an (N, 3) array of points")
    ok = np.isfinite(arr).all(axis=1)
    bad = int(len(arr) - np.count_nonzero(ok))
    if bad and non_finite is NonFinite.REFUSE:
        first = int(np.flatnonzero(~ok)[0])
        raise PointFileError(
            source, f"points[{first}]", arr[first].tolist(), f"{bad} non-finite point(s)"
        )
    out = np.ascontiguousarray(arr[ok]) if bad else np.ascontiguousarray(arr)
    if len(out) == 0:
        what = f"all {len(arr)} points are non-finite" if len(arr) else "no points"
        raise PointFileError(
            source, "points", len(arr), f"empty cloud ({what}); a frame must see something"
        )
    return out, bad


def load_points(path: str | Path, non_finite: NonFinite = NonFinite.DROP) -> tuple[np.ndarray, int]:
    """:func:`read_points` then :func:`finite_points`: ``(points (k, 3) [m], dropped)``."""
    return finite_points(read_points(path), str(path), non_finite)


# ---- PLY ---------------------------------------------------------------------------------------


def _read_ply(p: Path) -> np.ndarray:
    import trimesh

    loaded: Any = trimesh.load(str(p), file_type="ply", process=False)
    verts = getattr(loaded, "vertices", None)
    if verts is None:
        raise PointFileError(str(p), "element vertex", None, "no vertices in the PLY file")
    return np.asarray(verts, dtype=np.float64).reshape(-1, 3)


# ---- PCD ---------------------------------------------------------------------------------------


def _read_pcd(p: Path) -> np.ndarray:
    src = str(p)
    raw = p.read_bytes()
    header, pos = _pcd_header(raw, src)
    fields = header.get("FIELDS")
    if not fields:
        raise PointFileError(src, "FIELDS", None, "missing")
    missing = [f for f in ("x", "y", "z") if f not in fields]
    if missing:
        raise PointFileError(src, "FIELDS", " ".join(fields), f"no {', '.join(missing)} field")
    counts = _ints(src, "COUNT", header.get("COUNT", ["1"] * len(fields)), len(fields))
    n = _point_count(src, header)
    data = header["DATA"][0].lower() if header["DATA"] else ""
    if data == "ascii":
        return _pcd_ascii(raw[pos:], src, fields, counts, n)
    sizes = _ints(src, "SIZE", header.get("SIZE", []), len(fields))
    types = header.get("TYPE", [])
    if len(types) != len(fields):
        raise PointFileError(src, "TYPE", " ".join(types), f"expected {len(fields)} letters")
    dts = []
    for f, t, s in zip(fields, types, sizes):
        if (t.upper(), s) not in _PCD_TYPES:
            raise PointFileError(src, "TYPE", f"{f}: {t}{s}", "unknown TYPE / SIZE pair")
        dts.append(np.dtype(_PCD_TYPES[(t.upper(), s)]))
    body = raw[pos:]
    if data == "binary":
        names = [f"f{i}" for i in range(len(fields))]
        rec = np.dtype(
            [(nm, dt, (c,)) if c > 1 else (nm, dt) for nm, dt, c in zip(names, dts, counts)]
        )
        need = n * rec.itemsize
        if len(body) < need:
            raise PointFileError(
                src, "DATA", len(body), f"binary data too short: POINTS {n} need {need} bytes"
            )
        arr = np.frombuffer(body[:need], dtype=rec, count=n)
        xyz = [np.asarray(arr[names[fields.index(f)]], dtype=np.float64) for f in "xyz"]
        return np.stack([c.reshape(n, -1)[:, 0] for c in xyz], axis=1)
    if data == "binary_compressed":
        if len(body) < 8:
            raise PointFileError(src, "DATA", len(body), "compressed block too short")
        csize, usize = struct.unpack("<II", body[:8])
        need = sum(n * c * dt.itemsize for c, dt in zip(counts, dts))
        if usize != need:
            raise PointFileError(src, "DATA", usize, f"uncompressed size, POINTS {n} need {need}")
        plain = _lzf_decompress(body[8 : 8 + csize], usize, src)
        out = []
        off = 0
        for f, c, dt in zip(fields, counts, dts):  # field-major: all x, then all y, ...
            size = n * c * dt.itemsize
            if f in ("x", "y", "z"):
                col = np.frombuffer(plain[off : off + size], dtype=dt).reshape(n, c)[:, 0]
                out.append((f, col.astype(np.float64)))
            off += size
        cols_by = dict(out)
        return np.stack([cols_by["x"], cols_by["y"], cols_by["z"]], axis=1)
    raise PointFileError(
        src, "DATA", " ".join(header["DATA"]), "expected ascii, binary or binary_compressed"
    )


def _pcd_header(raw: bytes, src: str) -> tuple[dict[str, list[str]], int]:
    """The PCD header's values by upper-case key, and where the data after its DATA line starts."""
    header: dict[str, list[str]] = {}
    pos = 0
    while True:
        end = raw.find(b"\n", pos)
        if end < 0 or pos > _PCD_HEADER_MAX:
            raise PointFileError(src, "DATA", None, "no DATA line ending the header")
        line = raw[pos:end].decode("ascii", errors="replace").strip()
        pos = end + 1
        if not line or line.startswith("#"):
            continue
        key, *vals = line.split()
        header[key.upper()] = vals
        if key.upper() == "DATA":
            return header, pos


def _pcd_ascii(body: bytes, src: str, fields: list[str], counts: list[int], n: int) -> np.ndarray:
    """The ``(n, 3)`` points of an ASCII PCD body."""
    cols = np.loadtxt(io.StringIO(body.decode("ascii")), ndmin=2)
    if cols.size == 0:
        cols = cols.reshape(0, sum(counts))
    if cols.shape[1] != sum(counts):
        raise PointFileError(
            src,
            "DATA",
            cols.shape[1],
            f"rows have {cols.shape[1]} values, the header {sum(counts)}",
        )
    if len(cols) != n:
        raise PointFileError(src, "POINTS", n, f"the file has {len(cols)} rows")
    offs = np.cumsum([0, *counts])
    return np.stack([cols[:, offs[fields.index(f)]] for f in ("x", "y", "z")], axis=1)


def _ints(src: str, key: str, vals: list[str], n: int) -> list[int]:
    try:
        out = [int(v) for v in vals]
    except ValueError:
        raise PointFileError(src, key, " ".join(vals), "expected integers") from None
    if len(out) != n or any(v < 1 for v in out):
        raise PointFileError(src, key, " ".join(vals), f"expected {n} positive integers")
    return out


def _point_count(src: str, header: dict[str, list[str]]) -> int:
    """``POINTS``, or ``WIDTH`` x ``HEIGHT`` when it is missing."""
    keys = ("POINTS",) if "POINTS" in header else ("WIDTH", "HEIGHT")
    n = 1
    for key in keys:
        vals = header.get(key, [])
        try:
            v = int(vals[0])
        except (ValueError, IndexError):
            raise PointFileError(src, key, " ".join(vals), "expected an integer") from None
        if v < 0:
            raise PointFileError(src, key, v, "must be >= 0")
        n *= v
    return n


def _lzf_decompress(data: bytes, size: int, src: str) -> bytes:
    """LZF (liblzf's format, as PCL's ``binary_compressed`` uses it) to ``size`` bytes."""
    out = bytearray(size)
    ip = op = 0
    n = len(data)
    try:
        while ip < n:
            ctrl = data[ip]
            ip += 1
            if ctrl < 32:  # a literal run of ctrl + 1 bytes
                k = ctrl + 1
                if op + k > size or ip + k > n:
                    raise IndexError
                out[op : op + k] = data[ip : ip + k]
                ip += k
                op += k
                continue
            length = ctrl >> 5
            ref = op - ((ctrl & 0x1F) << 8) - 1
            if length == 7:
                length += data[ip]
                ip += 1
            ref -= data[ip]
            ip += 1
            length += 2
            if ref < 0 or op + length > size:
                raise IndexError
            if ref + length <= op:
                out[op : op + length] = out[ref : ref + length]
                op += length
            else:  # overlapping back-reference: byte by byte
                for _ in range(length):
                    out[op] = out[ref]
                    op += 1
                    ref += 1
    except IndexError:
        raise PointFileError(src, "DATA", ip, "corrupt LZF data in binary_compressed") from None
    if op != size:
        raise PointFileError(src, "DATA", op, f"LZF data decompressed to {op} of {size} bytes")
    return bytes(out)
