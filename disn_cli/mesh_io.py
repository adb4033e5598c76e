"""Mesh files: the exporter registry (OBJ, PLY, GLB, STL, OFF, keyed by extension), the
vectorised text and binary writers, and writing through :mod:`disn_cli.output` (atomic, staged
with side files).  Meshes come from :mod:`disn_cli.mesh`; the writers need numpy only, GLB
trimesh's exporter.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from disn_cli import output
from disn_cli.errors import OutputError, UsageError

if TYPE_CHECKING:
    from disn_cli.mesh import Mesh


#: The largest vertex coordinate the writers take (the text formats write fixed point in int64).
MAX_COORDINATE = 1e15


# --------------------------------------------------------------------------------------------
# Vectorised text formatting (OBJ, OFF).  Each row is a sequence of 4-byte words (uint32 views
# of ASCII; a zero byte means "no character").  A (rows, words) matrix is filled column by
# column from small lookup tables of words, and its zero bytes are deleted in one pass at the
# end (bytes.translate, ~4x faster than a boolean-mask compaction).  Numbers are written three
# digits per word, and a separator rides in the spare byte of a number's last word: the table
# mesh at 256^3 (145k vertices with colours, 290k faces) formats several times faster than
# digit-by-digit arithmetic (bench/bench_write.py measures both), byte for byte the same text.


def _word_table(texts: list[str]) -> np.ndarray:
    """(len(texts),) uint32: each text (at most 4 ASCII characters) zero-padded to one word."""
    buf = np.zeros((len(texts), 4), dtype=np.uint8)
    for i, text in enumerate(texts):
        raw = text.encode("ascii")
        buf[i, : len(raw)] = np.frombuffer(raw, dtype=np.uint8)
    return buf.view(np.uint32).reshape(-1)


@functools.cache
def _group_table(suffix: str = "") -> np.ndarray:
    """(3000,) words of one base-1000 digit g, each followed by ``suffix`` (0 or 1 character):
    [g] all three digits (a group after the number's first non-zero one); [1000 + g] leading
    zeros dropped, 0 giving nothing (a leading group); [2000 + g] leading zeros dropped, 0
    giving "0" (the last group of a number with nothing before it)."""
    return _word_table(
        [f"{g:03d}" + suffix for g in range(1000)]
        + [(str(g) if g else "") for g in range(1000)]
        + [str(g) + suffix for g in range(1000)]
    )


@functools.cache
def _tail_table(digits: int, suffix: str = "") -> np.ndarray:
    """(1000,) words: the last ``digits`` (1 or 2) digits of g, zero-padded, then ``suffix``."""
    return _word_table([f"{g:03d}"[3 - digits :] + suffix for g in range(1000)])


#: "-99." .. "99.": the sign, the whole part and the point of a fixed-point number in one word
#: ([w] for +w, [100 + w] for -w), for the usual coordinates of magnitude below 100.
_HEAD_TABLE = _word_table([f"{w}." for w in range(100)] + [f"-{w}." for w in range(100)])


@functools.cache
def _color_table(suffix: str = "") -> np.ndarray:
    """(256, 2) words: " 0.xxxx" (the channel value / 255, 4 decimals) then ``suffix``."""
    texts = [f" {v / 255:.4f}{suffix}".ljust(8, "\0") for v in range(256)]
    return _word_table([t[i : i + 4].rstrip("\0") for t in texts for i in (0, 4)]).reshape(256, 2)


def _digit_groups(q: np.ndarray, groups: int) -> list[np.ndarray]:
    """(N,) non-negative ints -> ``groups`` arrays of base-1000 digits, most significant first."""
    if len(q) and int(q.max()) < 2**31:  # int32 division is ~3x faster than int64's
        q = q.astype(np.int32)
    out = []
    for _ in range(groups - 1):
        q, g = np.divmod(q, 1000)
        out.append(g)
    out.append(q)
    return out[::-1]


def _int_words(q: np.ndarray, suffix: str = "") -> list[np.ndarray]:
    """(N,) non-negative ints -> word columns writing each in decimal (no leading zeros), then
    ``suffix``."""
    top = int(q.max()) if len(q) else 0
    groups = (len(str(top)) + 2) // 3
    started = np.zeros(len(q), dtype=bool)
    words = []
    for k, g in enumerate(_digit_groups(q, groups)):
        last = k == groups - 1
        table = _group_table(suffix if last else "")
        words.append(np.take(table, np.where(started, g, g + (2000 if last else 1000))))
        if not last:
            started |= g > 0
    return words


def _fraction_words(q: np.ndarray, decimals: int, suffix: str = "") -> list[np.ndarray]:
    """(N,) ints in [0, 10**decimals) -> word columns writing each with exactly ``decimals``
    digits, then ``suffix``."""
    groups = (decimals + 2) // 3
    top_digits = decimals - 3 * (groups - 1)
    words = []
    for k, g in enumerate(_digit_groups(q, groups)):
        end = suffix if k == groups - 1 else ""
        table = _tail_table(top_digits, end) if k == 0 and top_digits < 3 else _group_table(end)
        words.append(np.take(table, g))
    return words


_MINUS, _POINT = _word_table(["-", "."])


def _float_words(x: np.ndarray, decimals: int, suffix: str = "") -> list[np.ndarray]:
    """(N,) float64 -> word columns writing fixed point with ``decimals`` (>= 1) digits after
    the point (a minus only when the rounded value is not zero), then ``suffix``."""
    q = np.rint(np.abs(x) * 10.0**decimals).astype(np.int64)
    whole, frac = np.divmod(q, np.int64(10**decimals))
    negative = (x < 0) & (q > 0)
    if len(x) and int(whole.max()) < 100:
        head = [np.take(_HEAD_TABLE, whole + 100 * negative)]
    else:
        head = [np.where(negative, _MINUS, np.uint32(0)), *_int_words(whole), _POINT]
    return head + _fraction_words(frac, decimals, suffix)


def _rows(rows: int, columns: list) -> bytes:
    """Word columns ((rows,) uint32 arrays, or one word for all rows) -> the rows' text."""
    mat = np.empty((rows, len(columns)), dtype=np.uint32)
    for j, col in enumerate(columns):
        mat[:, j] = col
    return mat.tobytes().translate(None, b"\0")


def _text_words(text: str) -> list[np.uint32]:
    return list(_word_table([text[i : i + 4] for i in range(0, len(text), 4)]))


def _coordinate_decimals(vertices: np.ndarray) -> int:
    """Digits after the point for ~1e-7 resolution relative to the mesh's extent (float32)."""
    top = float(np.abs(vertices).max()) if len(vertices) else 1.0
    if not np.isfinite(top):
        raise ValueError("mesh has non-finite vertex coordinates")
    if top > MAX_COORDINATE:  # 10**decimals * top would overflow int64
        raise ValueError(f"vertex coordinates up to {top:.3g}: at most {MAX_COORDINATE:g} can be written as text")
    return int(np.clip(7 - np.floor(np.log10(max(top, 1e-30))), 1, 15))


def _vertex_rows(prefix: str, mesh: Mesh, with_colors: bool) -> bytes:
    """Rows "<prefix>x y z[ r g b]\\n": coordinates fixed point, colours 0..1."""
    v = mesh.vertices.astype(np.float64)
    n = len(v)
    if n == 0:
        return b""
    dec = _coordinate_decimals(v)
    columns = _text_words(prefix)
    for axis in range(3):
        columns += _float_words(v[:, axis], dec, " " if axis < 2 else ("" if with_colors else "\n"))
    if with_colors:
        for channel in range(3):
            pair = np.take(_color_table("\n" if channel == 2 else ""), mesh.vertex_colors[:, channel], axis=0)
            columns += [pair[:, 0], pair[:, 1]]
    return _rows(n, columns)


def _face_rows(prefix: str, faces: np.ndarray) -> bytes:
    """Rows "<prefix>a b c\\n" of the (F, 3) non-negative indices."""
    n = len(faces)
    if n == 0:
        return b""
    columns = _text_words(prefix)
    for k in range(3):
        columns += _int_words(faces[:, k], " " if k < 2 else "\n")
    return _rows(n, columns)


# --------------------------------------------------------------------------------------------
# Exporters


@dataclass(frozen=True)
class Exporter:
    """A mesh file format: ``extension`` (no dot) is the registry key and the ``fmt`` name."""

    name: str
    extension: str
    supports_color: bool
    write: Callable[[Mesh], bytes]


def _write_obj(mesh: Mesh) -> bytes:
    """Wavefront OBJ; colours as ``v x y z r g b`` (0..1, no alpha: Blender, trimesh, MeshLab)."""
    header = b"# disn reconstruction (object frame, +Y up)\n"
    verts = _vertex_rows("v ", mesh, mesh.vertex_colors is not None)
    return header + verts + _face_rows("f ", mesh.faces + 1)


def _write_off(mesh: Mesh) -> bytes:
    header = f"OFF\n{len(mesh.vertices)} {len(mesh.faces)} 0\n".encode("ascii")
    return header + _vertex_rows("", mesh, False) + _face_rows("3 ", mesh.faces)


def _write_ply(mesh: Mesh) -> bytes:
    """Binary little-endian PLY: float32 x y z (+ uchar red green blue alpha) per vertex, uchar
    count + int32 indices per face (the layout trimesh writes and reads).  numpy, not trimesh:
    importing trimesh costs ~0.3-0.4 s per process (docs/PERFORMANCE.md), writing 10 ms."""
    colors = mesh.vertex_colors is not None
    vertex = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if colors:
        vertex += [("red", "u1"), ("green", "u1"), ("blue", "u1"), ("alpha", "u1")]
    header = [
        "ply",
        "format binary_little_endian 1.0",
        "comment disn reconstruction (object frame, +Y up)",
        f"element vertex {len(mesh.vertices)}",
        "property float x",
        "property float y",
        "property float z",
    ]
    if colors:
        header += [f"property uchar {c}" for c in ("red", "green", "blue", "alpha")]
    header += [f"element face {len(mesh.faces)}", "property list uchar int vertex_indices", "end_header"]
    v = np.empty(len(mesh.vertices), dtype=vertex)
    for k, axis in enumerate("xyz"):
        v[axis] = mesh.vertices[:, k]
    if colors:
        for k, c in enumerate(("red", "green", "blue", "alpha")):
            v[c] = mesh.vertex_colors[:, k]
    f = np.empty(len(mesh.faces), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    f["n"] = 3
    f["i"] = mesh.faces
    return ("\n".join(header) + "\n").encode("ascii") + v.tobytes() + f.tobytes()


def _write_stl(mesh: Mesh) -> bytes:
    """Binary STL: 80-byte header, uint32 count, per face a float32 unit normal, three float32
    vertices and a uint16 0 (numpy, for the same reason as PLY)."""
    tri = mesh.vertices[mesh.faces].astype(np.float32)  # (F, 3, 3)
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    rec = np.zeros(len(tri), dtype=[("n", "<f4", (3,)), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["n"] = normal
    rec["v"] = tri
    header = b"disn reconstruction (object frame, +Y up)".ljust(80, b" ")
    return header + np.uint32(len(tri)).tobytes() + rec.tobytes()


def _to_trimesh(mesh: Mesh):
    import trimesh

    return trimesh.Trimesh(
        vertices=mesh.vertices,
        faces=mesh.faces,
        vertex_colors=mesh.vertex_colors,
        process=False,
        validate=False,
    )


def _trimesh_writer(file_type: str) -> Callable[[Mesh], bytes]:
    def write(mesh: Mesh) -> bytes:
        data = _to_trimesh(mesh).export(file_type=file_type)
        return data.encode("utf-8") if isinstance(data, str) else bytes(data)

    write.__name__ = f"_write_{file_type}"
    return write


#: Registry of output formats, keyed by file extension (lower case, no dot).
EXPORTERS: dict[str, Exporter] = {
    e.extension: e
    for e in (
        Exporter("Wavefront OBJ", "obj", True, _write_obj),
        # binary little-endian, float32 x y z, uchar RGBA per vertex, int face lists.
        Exporter("PLY (binary)", "ply", True, _write_ply),
        # trimesh: glTF 2.0 binary, POSITION float32 + COLOR_0 normalised uint8 RGBA; +Y up.
        Exporter("glTF binary", "glb", True, _trimesh_writer("glb")),
        Exporter("STL (binary)", "stl", False, _write_stl),
        Exporter("OFF", "off", False, _write_off),
    )
}


def _supported() -> str:
    return ", ".join("." + ext for ext in EXPORTERS)


def _exporter(fmt: str) -> Exporter:
    key = str(fmt).lower().lstrip(".")
    if key not in EXPORTERS:
        raise UsageError(f"unknown mesh format {fmt!r}; supported: {_supported()}")
    return EXPORTERS[key]


def format_from_path(path: str | os.PathLike) -> str:
    """Format key (registry extension) of an output path, from its extension."""
    suffix = Path(path).suffix.lower().lstrip(".")
    if not suffix:
        raise UsageError(f"{path}: no file extension to tell the mesh format; name it {_supported()} or pass --format")
    if suffix not in EXPORTERS:
        raise UsageError(f"{path}: extension '.{suffix}' is not a mesh format; use one of {_supported()}")
    return suffix


def mesh_bytes(mesh: Mesh, fmt: str) -> bytes:
    """The mesh serialised in ``fmt`` (a registry key such as "obj"), e.g. for stdout; distinct
    vertices never share a written position (:func:`separate_coincident_vertices`)."""
    return _exporter(fmt).write(separate_coincident_vertices(mesh))


def _output_error(path: str | os.PathLike, exc: OSError) -> OutputError:
    return output.output_error(path, exc, "mesh")


def write_mesh_atomic(mesh: Mesh, path: str | os.PathLike, fmt: str | None = None, force: bool = False) -> int:
    """Write the mesh to ``path`` atomically (:mod:`disn_cli.output`); returns the number of
    bytes written.

    ``fmt`` defaults to the path's extension.  Raises :class:`OutputError` when ``path`` exists
    and ``force`` is false, or when the directory is missing or unwritable or the disk is full.
    With ``force`` an existing file (or symlink, which is replaced itself) is overwritten; new
    files get the usual permissions (0666 minus the umask).
    """
    return stage_mesh(None, mesh, path, fmt, force)


def _coincident(vertices: np.ndarray, decimals: int) -> np.ndarray:
    """(V,) bool: vertices whose coordinates, rounded to ``decimals`` digits, equal another's."""
    q = np.round(vertices.astype(np.float64) * 10.0**decimals).astype(np.int64)
    order = np.lexsort((q[:, 2], q[:, 1], q[:, 0]))
    sq = q[order]
    same = (sq[1:] == sq[:-1]).all(axis=1)
    dup_sorted = np.zeros(len(q), bool)
    dup_sorted[1:] |= same
    dup_sorted[:-1] |= same
    out = np.zeros(len(q), bool)
    out[order] = dup_sorted
    return out


def separate_coincident_vertices(mesh: Mesh) -> Mesh:
    """The mesh with distinct vertices that share a position (a marching-cubes node exactly on
    or a hair from the level) moved apart: each one steps a few written digits towards the
    centre of its own neighbours.  Loaders that merge equal positions (trimesh's default
    ``process=True``, every STL reader) would otherwise join them into a non-manifold vertex.
    Checked at the text writers' precision and at trimesh's merge precision (8 digits)."""
    if mesh.n_vertices == 0:
        return mesh
    text = _coordinate_decimals(mesh.vertices)
    checks = sorted({min(text, 8), 8})
    vertices = mesh.vertices
    for _ in range(3):
        dup = np.zeros(len(vertices), bool)
        for d in checks:
            dup |= _coincident(vertices, d)
        if not dup.any():
            return mesh if vertices is mesh.vertices else type(mesh)(vertices, mesh.faces, mesh.vertex_colors)
        v = vertices.astype(np.float64)
        faces = mesh.faces
        total = np.zeros_like(v)
        count = np.zeros(len(v))
        for a, b in ((0, 1), (1, 2), (2, 0), (1, 0), (2, 1), (0, 2)):
            np.add.at(total, faces[:, a], v[faces[:, b]])
            np.add.at(count, faces[:, a], 1.0)
        idx = np.flatnonzero(dup & (count > 0))
        towards = total[idx] / count[idx, None] - v[idx]
        length = np.linalg.norm(towards, axis=1, keepdims=True)
        step = 4.0 * 10.0 ** -min(checks)
        move = np.divide(towards, length, out=np.zeros_like(towards), where=length > 0)
        v[idx] += move * np.minimum(step, 0.25 * length)
        vertices = v.astype(np.float32)
    return type(mesh)(vertices, mesh.faces, mesh.vertex_colors)


def stage_mesh(commit, mesh: Mesh, path: str | os.PathLike, fmt: str | None = None, force: bool = False) -> int:
    """Serialise the mesh and stage it in ``commit`` (an :class:`output.Commit`; None: write it
    at once).  Checks the destination before the (possibly long) serialisation."""
    path_str = os.fspath(path)
    exporter = _exporter(fmt) if fmt is not None else EXPORTERS[format_from_path(path_str)]
    if os.path.isdir(path_str):
        raise OutputError(f"{path_str}: is a directory")
    if not force and os.path.lexists(path_str):
        raise OutputError(f"{path_str}: already exists; pass --force to overwrite")
    data = exporter.write(separate_coincident_vertices(mesh))
    if commit is None:
        return output.write_atomic(path_str, data, "mesh", force)
    return commit.add(path_str, data, "mesh", force)
