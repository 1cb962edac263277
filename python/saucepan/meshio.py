"""Triangle meshes on disk, for scene files and a bake's mesh_####.ply: read Wavefront OBJ and PLY (ASCII or binary,
with the PLY's vertex properties by name), write OBJ.

Coordinates are whatever the file holds (a scene's ``scale`` converts them to metres); polygons are fanned into
triangles; indices are 0-based in memory. Errors name the file (and line) and what is wrong.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InputError

#: The mesh files a scene may name, by suffix (lower case).
MESH_FILE_SUFFIXES = (".obj", ".ply")


def open_edges(triangles) -> tuple[int, int]:
    """(edges not shared by exactly two triangles, all edges): a closed surface, one with an inside, has none."""
    t = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    if not len(t):
        return 0, 0
    e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
    _, counts = np.unique(e, axis=0, return_counts=True)
    return int((counts != 2).sum()), len(counts)


def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n by 3) and triangles (m by 3) of an OBJ or PLY file, by its suffix, checked as a scene's mesh:
    every coordinate finite and every index one of the file's vertices (InputError naming the file and the value)."""
    if path.suffix.lower() == ".obj":
        return read_obj(path)
    v, t = read_ply(path)
    check_mesh_values(path, v, t)
    return v, t


def check_mesh_values(path: Path, vertices: np.ndarray, triangles: np.ndarray) -> None:
    """InputError naming @a path and the value unless every vertex coordinate is finite and every index of
    @a triangles (0-based) is one of the vertices."""
    bad = np.flatnonzero(~np.isfinite(vertices).all(axis=1)) if len(vertices) else []
    if len(bad):
        i = int(bad[0])
        raise InputError(f"{path}: vertex {i} is ({', '.join(f'{x:g}' for x in vertices[i])}): every coordinate "
                         f"must be a finite number ({len(bad)} vertices are not)")
    if len(triangles) and (triangles.min() < 0 or triangles.max() >= len(vertices)):
        face = int(np.flatnonzero(((triangles < 0) | (triangles >= len(vertices))).any(axis=1))[0])
        index = next(int(x) for x in triangles[face] if not 0 <= x < len(vertices))
        raise InputError(f"{path}: triangle {face} has vertex index {index}, out of range: the file has "
                         f"{len(vertices)} vertices, indices 0 to {len(vertices) - 1}")


def read_obj(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n by 3) and triangles (m by 3, polygons fanned) of a Wavefront OBJ file. Every coordinate must be
    finite and every face index one of the file's vertices (1 to n, or -1 back to -n from the face's line):
    InputError naming the file, the line and the value otherwise."""
    verts: list[list[float]] = []
    tris: list[list[int]] = []
    highest = (0, 0)  # (the largest 1-based index a face names, its line): checked once every vertex is read
    with open(path, encoding="utf-8", errors="replace") as f:
        for lineno, line in enumerate(f, 1):
            parts = line.split()
            if not parts:
                continue
            if parts[0] == "v":
                try:
                    xyz = [float(a) for a in parts[1:4]]
                except ValueError:
                    raise InputError(f"{path}:{lineno}: a vertex must be 'v x y z', got {line.strip()!r}") from None
                if len(xyz) < 3 or not all(np.isfinite(xyz)):
                    raise InputError(f"{path}:{lineno}: a vertex must be 'v x y z' with 3 finite numbers, got "
                                     f"{line.strip()[:80]!r}")
                verts.append(xyz)
            elif parts[0] == "f":
                try:
                    idx = [int(p.split("/")[0]) for p in parts[1:]]
                except ValueError:
                    raise InputError(f"{path}:{lineno}: a face must list vertex numbers, got {line.strip()[:80]!r}") \
                        from None
                if len(idx) < 3:
                    raise InputError(f"{path}:{lineno}: a face needs at least 3 vertices")
                for i in idx:
                    if i == 0 or i < -len(verts):
                        raise InputError(f"{path}:{lineno}: face index {i} out of range: vertices are numbered 1 to "
                                         f"n, or -1 back to -{len(verts)} (the {len(verts)} vertices before this "
                                         "line)")
                    if i > highest[0]:
                        highest = (i, lineno)
                idx = [i - 1 if i > 0 else len(verts) + i for i in idx]  # 1-based, negatives count back
                tris.extend([idx[0], idx[j], idx[j + 1]] for j in range(1, len(idx) - 1))
    if highest[0] > len(verts):
        raise InputError(f"{path}:{highest[1]}: face index {highest[0]} out of range: the file has {len(verts)} "
                         f"vertices, numbered 1 to {len(verts)}")
    return np.array(verts, float).reshape(-1, 3), np.array(tris, np.int64).reshape(-1, 3)


_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
              "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}


def read_ply(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and triangles of a PLY file (ascii or binary, little or big endian; polygons fanned)."""
    verts, tris, _ = read_ply_with_properties(path)
    return verts, tris


def read_ply_with_properties(path: Path) -> tuple[np.ndarray, np.ndarray, dict[str, np.ndarray]]:
    """Vertices (n by 3), triangles (m by 3, polygons fanned) and every scalar vertex property by name (n values
    each, x, y, z among them, as the file's type) of a PLY file: ascii or binary, little or big endian. A bake's
    ``mesh_####.ply`` has vx, vy, vz [m/s] and mix_<label> [-] besides x, y, z [m]."""
    path = Path(path)
    data = path.read_bytes()
    end = data.find(b"end_header")
    if not data.startswith(b"ply") or end < 0:
        raise InputError(f"{path}: not a PLY file (no 'ply' ... 'end_header')")
    header = data[:end].decode("ascii", "replace").splitlines()
    body = data[data.index(b"\n", end) + 1:]
    fmt, elements = "", []
    for line in header:
        p = line.split()
        if not p:
            continue
        if p[0] == "format":
            fmt = p[1]
        elif p[0] == "element":
            elements.append([p[1], int(p[2]), []])
        elif p[0] == "property" and elements:
            elements[-1][2].append(p[1:])
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise InputError(f"{path}: unknown PLY format {fmt!r}")
    order = "<" if fmt == "binary_little_endian" else ">"
    verts = np.zeros((0, 3))
    props: dict[str, np.ndarray] = {}
    tris: list[np.ndarray] = []
    tokens = body.decode("ascii", "replace").split() if fmt == "ascii" else None
    at = 0
    for name, count, plist in elements:
        if name == "vertex":
            names = [q[-1] for q in plist]
            if any(q[0] == "list" for q in plist) or not {"x", "y", "z"} <= set(names):
                raise InputError(f"{path}: vertices need scalar x, y, z properties")
            if tokens is not None:
                vals = np.array(tokens[at:at + count * len(plist)], float).reshape(count, len(plist))
                at += count * len(plist)
                props = {n: vals[:, i].astype(_PLY_TYPES[q[0]]) for i, (n, q) in enumerate(zip(names, plist))}
            else:
                dt = np.dtype([(q[-1], order + _PLY_TYPES[q[0]]) for q in plist])
                rec = np.frombuffer(body, dt, count, at)
                at += count * dt.itemsize
                props = {n: rec[n].astype(rec[n].dtype.newbyteorder("=")) for n in names}
            verts = np.stack([props[a].astype(float) for a in "xyz"], 1)
        elif (fixed := _fixed_faces(body, at, count, plist, order) if tokens is None and name == "face"
              else None) is not None:
            faces, size = fixed
            at += size
            fan = [faces[:, [0, j, j + 1]] for j in range(1, faces.shape[1] - 1)]  # fanned, all faces at once
            tris.append(np.stack(fan, 1).reshape(-1, 3))  # each face's triangles together, in face order
        else:
            for _ in range(count):
                for q in plist:
                    if q[0] == "list":
                        if tokens is not None:
                            k = int(tokens[at])
                            idx = [int(t) for t in tokens[at + 1:at + 1 + k]]
                            at += 1 + k
                        else:
                            ct, it = np.dtype(order + _PLY_TYPES[q[1]]), np.dtype(order + _PLY_TYPES[q[2]])
                            k = int(np.frombuffer(body, ct, 1, at)[0])
                            idx = np.frombuffer(body, it, k, at + ct.itemsize).tolist()
                            at += ct.itemsize + k * it.itemsize
                        if name == "face" and q[-1] in ("vertex_indices", "vertex_index"):
                            tris.extend(np.array([[idx[0], idx[j], idx[j + 1]]]) for j in range(1, len(idx) - 1))
                    else:
                        at += 1 if tokens is not None else np.dtype(_PLY_TYPES[q[0]]).itemsize
    faces = np.concatenate(tris).astype(np.int64) if tris else np.zeros((0, 3), np.int64)
    return verts, faces.reshape(-1, 3), props


def _fixed_faces(body: bytes, at: int, count: int, plist: list, order: str) -> tuple[np.ndarray, int] | None:
    """A binary face element whose only property is the vertex list and whose faces all have as many vertices as
    the first (a triangle mesh, as OpenVDB's tools and ours write): (count by k indices, its size in bytes), read
    at once. None for any other layout (then the faces are read one by one)."""
    if count == 0 or len(plist) != 1 or plist[0][0] != "list" or plist[0][-1] not in ("vertex_indices",
                                                                                       "vertex_index"):
        return None
    ct, it = np.dtype(order + _PLY_TYPES[plist[0][1]]), np.dtype(order + _PLY_TYPES[plist[0][2]])
    k = int(np.frombuffer(body, ct, 1, at)[0])
    dt = np.dtype([("n", ct), ("i", it, (k,))])
    if k < 3 or len(body) - at < count * dt.itemsize:
        return None
    rec = np.frombuffer(body, dt, count, at)
    if not (rec["n"] == k).all():
        return None
    return rec["i"].astype(np.int64), count * dt.itemsize


def write_obj(path: str | Path, vertices, triangles, comments=()) -> None:
    """Write a triangle mesh as OBJ for a scene file: vertices in metres to 1 µm (far finer than any cell), 0-based
    triangles, ``comments`` as '#' lines first. The example scenes and the Blender add-on write their meshes so."""
    lines = [f"# {c}" for c in comments]
    lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in np.asarray(vertices, float)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(triangles, int)]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
