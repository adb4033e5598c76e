"""Mesh writing: the time to turn a reconstructed mesh into each format's bytes, and the OBJ text
formatter against a digit-by-digit reference (the formatter of disn 0.6.0 and earlier), on the
same mesh in the same interleaved rounds.

The mesh is a real reconstruction: ``disn reconstruct`` of a bundled example (default: the
table, the largest surface of the five) at --resolution cells, with vertex colours, run once as
a process; its PLY output is read back exactly.  The writing stage of ``reconstruct`` is this
formatting plus an fsync'ed write of the bytes (also timed here).

    python bench/bench_write.py                       # table, 256 cells
    python bench/bench_write.py --image examples/chair.png --resolution 128 --rounds 9
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.common import machine_line, make_parser, table  # noqa: E402
from bench.timing import REPO, disn_command, interleaved, median  # noqa: E402


def digit_obj(mesh) -> bytes:
    """The OBJ formatter of disn 0.6.0 and earlier: every digit by int64 division by a
    power of ten, columns concatenated in a uint8 matrix, blanks removed by a boolean mask.
    Kept here only as the reference the shipped formatter is measured (and checked) against."""

    def const(text, rows):
        return np.broadcast_to(np.frombuffer(text.encode("ascii"), dtype=np.uint8), (rows, len(text)))

    def int_columns(q):
        top = int(q.max()) if len(q) else 0
        powers = 10 ** np.arange(len(str(top)) - 1, -1, -1, dtype=np.int64)
        digits = ((q[:, None] // powers) % 10 + 48).astype(np.uint8)
        lead = q[:, None] < powers
        lead[:, -1] = False
        digits[lead] = 0
        return digits

    def float_columns(x, decimals):
        q = np.rint(np.abs(x) * 10.0**decimals).astype(np.int64)
        unit = np.int64(10**decimals)
        sign = np.where((x < 0) & (q > 0), np.uint8(ord("-")), np.uint8(0))[:, None]
        return np.concatenate(
            [sign, int_columns(q // unit), const(".", len(x)), int_columns(q % unit + unit)[:, 1:]], axis=1
        )

    def rows(fields):
        mat = np.concatenate(fields, axis=1).ravel()
        return mat[mat != 0].tobytes()

    from disn_cli.mesh import _coordinate_decimals

    v = mesh.vertices.astype(np.float64)
    n = len(v)
    dec = _coordinate_decimals(v)
    fields = [const("v ", n)]
    for axis in range(3):
        if axis:
            fields.append(const(" ", n))
        fields.append(float_columns(v[:, axis], dec))
    if mesh.vertex_colors is not None:
        lut = np.array([list(f"{i / 255:.4f}".encode()) for i in range(256)], dtype=np.uint8)
        for channel in range(3):
            fields += [const(" ", n), lut[mesh.vertex_colors[:, channel]]]
    fields.append(const("\n", n))
    faces = mesh.faces + 1
    face_fields = [const("f ", len(faces))]
    for k in range(3):
        if k:
            face_fields.append(const(" ", len(faces)))
        face_fields.append(int_columns(faces[:, k]))
    face_fields.append(const("\n", len(faces)))
    return b"# disn reconstruction (object frame, +Y up)\n" + rows(fields) + rows(face_fields)


def fsynced_write(data: bytes, directory: str) -> None:
    with tempfile.NamedTemporaryFile(dir=directory) as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def main(argv=None) -> int:
    parser = make_parser(__doc__)
    parser.add_argument("--image", type=Path, default=REPO / "examples" / "table.png")
    parser.add_argument("--resolution", type=int, default=256)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args(argv)

    import trimesh

    from disn_cli import mesh as M

    with tempfile.TemporaryDirectory() as tmp:
        ply = Path(tmp) / "mesh.ply"
        subprocess.run(
            [*disn_command(), "reconstruct", str(args.image), "-o", str(ply), "--resolution", str(args.resolution)],
            check=True,
            capture_output=True,
        )
        loaded = trimesh.load(ply, process=False)
        mesh = M.Mesh(
            np.asarray(loaded.vertices, np.float32),
            np.asarray(loaded.faces, np.int64),
            np.asarray(loaded.visual.vertex_colors, np.uint8),
        )
        plain = M.Mesh(mesh.vertices, mesh.faces)
        if digit_obj(mesh) != M.mesh_bytes(mesh, "obj"):
            raise SystemExit("the shipped OBJ formatter and the reference disagree on this mesh")

        candidates = {
            "obj (shipped: word tables)": lambda: M.mesh_bytes(mesh, "obj"),
            "obj (digit by digit, disn <= 0.6.0)": lambda: digit_obj(mesh),
            "obj without colours": lambda: M.mesh_bytes(plain, "obj"),
        }
        for fmt in ("ply", "off", "stl", "glb"):
            candidates[fmt] = lambda fmt=fmt: M.mesh_bytes(mesh, fmt)
        sizes = {name: len(fn()) for name, fn in candidates.items()}
        data = M.mesh_bytes(mesh, "obj")
        candidates["fsync'ed write of the OBJ bytes"] = lambda: fsynced_write(data, tmp)
        times = interleaved(candidates, args.rounds)

    print(machine_line())
    print(
        f"Mesh: `disn reconstruct {args.image.name} --resolution {args.resolution}`: "
        f"{mesh.n_vertices:,} vertices (with colours), {mesh.n_faces:,} faces; "
        f"{args.rounds} interleaved rounds after one warm-up\n"
    )
    rows = [
        [name, f"{median(t) * 1000:.1f}", f"{min(t) * 1000:.1f}", f"{sizes[name] / 1e6:.2f}" if name in sizes else "-"]
        for name, t in times.items()
    ]
    print(table(["stage", "median ms", "best ms", "MB"], rows))
    ref = median(times["obj (digit by digit, disn <= 0.6.0)"])
    new = median(times["obj (shipped: word tables)"])
    print(f"\nOBJ formatting: {ref / new:.2f}x faster than digit by digit, the same bytes (checked above)")
    return 0


if __name__ == "__main__":
    t0 = time.perf_counter()
    code = main()
    print(f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    sys.exit(code)
