"""Plain meshes read by NumPy: OBJ files of vertices and faces only
(triangles, quads as Blender exports them, polygons), binary PLY files of
float vertices and triangle lists, and binary STL files.

A mesh without UVs (a scan, a CAD export) is what a cold bake starts from,
and for one of a million faces trimesh's OBJ parser takes seconds (3-4 s of
a 1.3M-face OBJ); for a small mesh its import is most of the load (0.3-0.5
s, scipy.spatial included).  These readers take the common shapes of those
files in a few vectorized passes and return what trimesh would give (the
same arrays, bit for bit: tests/test_plain.py).
Anything else (groups, several objects or materials, negative indices,
lines all of five or more corners, a malformed line) returns None and the
file goes to trimesh, which knows every variant and says what is wrong with
a broken one.
"""

from __future__ import annotations

import numpy as np

# The bytes a plain OBJ line may hold after its keyword: digits, a number's
# signs, point and exponent, and whitespace (no "nan", "inf" or "#"); a face
# line digits, slashes and whitespace.
_SPACE = b" \t\r\n"
_FLOAT_BYTES = b"0123456789.-+eE" + _SPACE
_FACE_BYTES = b"0123456789/" + _SPACE
# Lines a plain OBJ may hold besides v, vt, vn and f: comments, smoothing
# groups and blank lines (none of them changes the mesh trimesh makes), and
# one object name, one material library and one material before the first
# face (trimesh then makes one mesh, as of a file without them).
_IGNORED_FIRST = b"#s\r\n"
_NAMED = (b"o ", b"mtllib ", b"usemtl ")


def _byte_set(chars: bytes) -> np.ndarray:
    """(256,) bool, True at each byte of `chars`."""
    table = np.zeros(256, bool)
    table[np.frombuffer(chars, np.uint8)] = True
    return table


_IGNORED_OK = _byte_set(_IGNORED_FIRST)
_FLOAT_OK = _byte_set(_FLOAT_BYTES)
_FACE_OK = _byte_set(_FACE_BYTES)
_DIGIT = _byte_set(b"0123456789")


def _text_of(kind: np.ndarray, lengths: np.ndarray, data: np.ndarray, key: bytes,
             allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """(text, word starts, line ends) of the lines where `kind` is True, their
    keyword bytes made spaces; None if any other byte is not `allowed`.

    data: (N,) uint8 the file with a final newline, lengths (L,) int64 the
    bytes of each line (its newline included); text (M,) uint8 a copy, word
    starts (W,) and line ends (K,) int64 offsets into it."""
    text = data[np.repeat(kind, lengths)]
    # (a keyword byte anywhere else splits a number, which the counts catch)
    for byte in key:
        text[text == byte] = ord(" ")
    if np.bincount(text, minlength=256)[~allowed].any():
        return None
    word = text > ord(" ")  # (the only allowed bytes below "!" are spaces)
    starts = np.flatnonzero(word[1:] & ~word[:-1]) + 1  # (text[0] is a space)
    return text, starts, np.flatnonzero(text == ord("\n"))


def _per_line(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """(K,) int64 how many of the offsets `starts` fall in each line."""
    return np.diff(np.searchsorted(starts, ends), prepend=0)


def _numbers(kind, lengths, data, key: bytes, per_line: int) -> np.ndarray | None:
    """(lines, per_line) float64 of the lines where `kind` is True, or None
    unless each is its keyword and exactly `per_line` numbers."""
    got = _text_of(kind, lengths, data, key, _FLOAT_OK)
    if got is None:
        return None
    text, starts, ends = got
    if ends.size != int(kind.sum()) or not (_per_line(starts, ends) == per_line).all():
        return None
    values = np.fromstring(text.tobytes(), dtype=np.float64, sep=" ")  # noqa: NPY201 (text mode)
    if values.size != per_line * ends.size:
        return None
    return values.reshape(-1, per_line)


def _corners(kind, lengths, data) -> tuple[np.ndarray, np.ndarray, bool] | None:
    """((C, k) int64 1-based indices of every corner of every face line, in
    file order, (L,) int64 corners of each line (at least 3), whether the
    form is ``a//c``) of the face lines, all of one form: ``a`` (k = 1),
    ``a/b`` (2), ``a/b/c`` (3) or ``a//c`` (2); None otherwise."""
    got = _text_of(kind, lengths, data, b"f", _FACE_OK)
    if got is None:
        return None
    text, starts, ends = got
    per = _per_line(starts, ends)
    if ends.size != int(kind.sum()) or not ends.size or per.min() < 3:
        return None
    slash = np.flatnonzero(text == ord("/"))
    per_word = np.bincount(np.searchsorted(starts, slash, "right") - 1, minlength=starts.size)
    s = int(per_word[0])
    if s > 2 or not (per_word == s).all():
        return None
    double = s == 2 and text[slash[0] + 1] == ord("/")
    if double:  # every corner d+//d+
        left, right = slash[0::2], slash[1::2]
        if not ((right == left + 1).all() and _DIGIT[text[left - 1]].all()
                and _DIGIT[text[right + 1]].all()):
            return None
    elif s and not (_DIGIT[text[slash - 1]].all() and _DIGIT[text[slash + 1]].all()):
        return None  # every slash between two numbers: d+/d+ or d+/d+/d+
    text[slash] = ord(" ")
    k = 2 if double else s + 1
    values = np.fromstring(text.tobytes(), dtype=np.int64, sep=" ")  # noqa: NPY201 (text mode)
    if values.size != k * int(per.sum()) or (values.size and values.min() < 1):
        return None
    return values.reshape(-1, k), per, double


def _polygons(corners: np.ndarray, per: np.ndarray) -> tuple[np.ndarray, bool]:
    """The face lines' corners as trimesh's OBJ reader shapes them before
    it unmerges: ((F, n, k) every line's n corners, True) when every line has
    the same n (its vectorized reader, n = 3 or 4; trimesh's Trimesh splits
    each quad into (0, 1, 2) and (2, 3, 0) after unmerging, all first
    halves then all second ones), else ((T, 3, k) triangles, False): its
    fallback reader splits each line in place, a quad into (0, 1, 2) and
    (2, 3, 0), a larger polygon into the fan (0, i + 1, i + 2)."""
    if (per == per[0]).all():
        return corners.reshape(per.size, int(per[0]), -1), True
    first = np.concatenate(([0], np.cumsum(per)[:-1]))
    quad = per == 4
    n_tri = np.where(quad, 2, per - 2)
    line = np.repeat(np.arange(per.size), n_tri)
    i = np.arange(int(n_tri.sum())) - np.repeat(np.cumsum(n_tri) - n_tri, n_tri)
    fan = np.stack([np.zeros_like(i), i + 1, i + 2], axis=1)
    # a quad's second triangle is (2, 3, 0), not the fan's (0, 2, 3)
    fan[quad[line] & (i == 1)] = (2, 3, 0)
    return corners[first[line][:, None] + fan], False


def _quads_split(faces: np.ndarray) -> np.ndarray:
    """trimesh's triangulate_quads of (F, 4) faces: (2F, 3), every quad's
    (0, 1, 2), then every quad's (2, 3, 0)."""
    return np.vstack((faces[:, [0, 1, 2]], faces[:, [2, 3, 0]]))


def _unmerged(columns: list[np.ndarray]) -> tuple[np.ndarray, list[np.ndarray]]:
    """trimesh's unmerge_faces (trimesh.visual.texture) for (F, n) int64
    0-based index arrays (vertex first, then UV and/or normal): one vertex
    per distinct combination, in trimesh's order (its row hash, then sorted
    by vertex index), so the mesh is the one trimesh makes.  Returns ((F, n)
    int64 faces, [(V',) int64 index of each new vertex into each table])."""
    stack = np.column_stack([c.reshape(-1) for c in columns])
    precision = 64 // stack.shape[1]
    threshold = 2 ** (precision - 1) - 1
    if stack.max() < threshold and stack.min() > -threshold:
        rows = np.zeros(stack.shape[0], np.uint64)
        for offset, column in enumerate((stack.T + (threshold + 1)).astype(np.uint64)):
            np.bitwise_xor(rows, column << np.uint64(offset * precision), out=rows)
    else:
        rows = np.ascontiguousarray(stack).view(np.dtype((np.void, 8 * stack.shape[1])))
        rows = rows.reshape(-1)
    _, unique, inverse = np.unique(rows, return_index=True, return_inverse=True)
    pairs = stack[unique]
    order = pairs[:, 0].argsort()
    pairs = pairs[order]
    remap = np.zeros(order.size, np.int64)
    remap[order] = np.arange(order.size)
    return remap[inverse.reshape(-1)].reshape(columns[0].shape), list(pairs.T)


def read_plain_obj(path: str) -> tuple[np.ndarray, ...] | None:
    """(positions (V, 3) float64, faces (F, 3) int64 0-based, normals (V, 3)
    float64 or None, uvs (V, 2) float64 or None), the mesh trimesh makes of
    an OBJ of ``v x y z``, ``vt u v``, ``vn x y z`` lines and faces of one
    form (``f a b c ...``, ``a/b``, ``a/b/c`` or ``a//c``, positive indices;
    all triangles, all quads, or lines of mixed counts: ``_polygons``),
    with comments, ``s`` lines, blank lines and one ``o``, ``mtllib`` and
    ``usemtl`` before the faces; None for any other OBJ."""
    with open(path, "rb") as fh:
        raw = fh.read()
    if not raw:
        return None
    data = np.frombuffer(raw if raw.endswith(b"\n") else raw + b"\n", np.uint8)
    ends = np.flatnonzero(data == ord("\n"))
    starts = np.concatenate(([0], ends[:-1] + 1))
    lengths = ends - starts + 1
    at = [data[np.minimum(starts + k, data.size - 1)] for k in range(3)]
    first, second = at[0], at[1]
    space = ord(" ")
    is_v = (first == ord("v")) & (second == space)  # (trimesh reads no "v\t...")
    is_vt = (first == ord("v")) & (second == ord("t")) & (at[2] == space)
    is_vn = (first == ord("v")) & (second == ord("n")) & (at[2] == space)
    is_f = (first == ord("f")) & (second == space)
    known = is_v | is_vt | is_vn | is_f
    known |= _IGNORED_OK[first] & ((first != ord("s")) | (second == space))
    named = np.flatnonzero(~known)
    if named.size > len(_NAMED) or not is_f.any() or not is_v.any():
        return None
    first_face = int(np.argmax(is_f))
    seen = [raw[starts[k]:starts[k] + 7].split(b" ", 1)[0] + b" " for k in named]
    if (len(set(seen)) != len(seen) or not set(seen) <= set(_NAMED)
            or (named.size and named.max() > first_face)):
        return None
    positions = _numbers(is_v, lengths, data, b"v", 3)
    corners = _corners(is_f, lengths, data)
    if positions is None or corners is None:
        return None
    corners, per, double = corners
    idx, uniform = _polygons(corners - 1, per)
    if uniform and idx.shape[1] not in (3, 4):
        return None  # (trimesh's polygon split of n > 4 is not this reader's)
    split = _quads_split if idx.shape[1] == 4 else (lambda f: f)
    if idx[..., 0].max() >= positions.shape[0]:
        return None
    if idx.shape[2] == 1:
        return positions, split(idx[..., 0]), None, None
    uv_col = None if double else 1
    normal_col = 1 if double else (2 if idx.shape[2] == 3 else None)
    uv_table = _numbers(is_vt, lengths, data, b"vt", 2) if uv_col else None
    normal_table = _numbers(is_vn, lengths, data, b"vn", 3) if normal_col else None
    if ((uv_col and (uv_table is None or idx[..., uv_col].max() >= uv_table.shape[0]))
            or (normal_col and (normal_table is None
                                or idx[..., normal_col].max() >= normal_table.shape[0]))):
        return None
    cols = [c for c in (0, uv_col, normal_col) if c is not None]
    faces, masks = _unmerged([idx[..., c] for c in cols])
    uvs = uv_table[masks[1]] if uv_col else None
    normals = normal_table[masks[-1]] if normal_col else None
    return positions[masks[0]], split(faces), normals, uvs


_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
    "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
    "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
# Vertex properties that make a PLY more than plain: texture coordinates,
# which trimesh reads as UVs (colours and other scalars are ignored here as
# there).
_PLY_UV_NAMES = {"s", "t", "u", "v", "texture_u", "texture_v", "texture_s", "texture_t"}


def _ply_header(raw: bytes):
    """(byte order "<" or ">", [(element, count, [(name, type or
    (count type, index type))])], header bytes) of a binary PLY; None for
    ASCII or anything the header does not say plainly."""
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        return None
    newline = raw.find(b"\n", end)
    if newline < 0:
        return None
    lines = raw[:end].decode("ascii", "replace").splitlines()
    order, elements = None, []
    for line in lines[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) == 3:
            order = {"binary_little_endian": "<", "binary_big_endian": ">"}.get(words[1])
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property" and elements and len(words) == 3 and words[1] in _PLY_TYPES:
            elements[-1][2].append((words[2], _PLY_TYPES[words[1]]))
        elif (words[0] == "property" and elements and len(words) == 5 and words[1] == "list"
              and words[2] in _PLY_TYPES and words[3] in _PLY_TYPES):
            elements[-1][2].append((words[4], (_PLY_TYPES[words[2]], _PLY_TYPES[words[3]])))
        else:
            return None
    if order is None:
        return None
    return order, elements, newline + 1


def read_plain_ply(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
    """(positions (V, 3) float64, faces (F, 3) int64, normals (V, 3) float64
    or None) of a binary PLY holding a vertex element of scalar properties
    (x, y, z, maybe nx, ny, nz, colours; no texture coordinates) and then a
    face element of triangles (a ``vertex_indices`` list of three, maybe
    scalar properties after it), nothing else; None for any other PLY."""
    with open(path, "rb") as fh:
        raw = fh.read()
    header = _ply_header(raw)
    if header is None:
        return None
    order, elements, offset = header
    if [e[0] for e in elements] != ["vertex", "face"]:
        return None
    (_, n_vertices, vprops), (_, n_faces, fprops) = elements
    vnames = [name for name, _ in vprops]
    if (any(isinstance(t, tuple) for _, t in vprops) or not {"x", "y", "z"} <= set(vnames)
            or _PLY_UV_NAMES & set(vnames) or len(set(vnames)) != len(vnames)):
        return None
    if not fprops or fprops[0][0] not in ("vertex_indices", "vertex_index") \
            or not isinstance(fprops[0][1], tuple) \
            or any(isinstance(t, tuple) for _, t in fprops[1:]):
        return None
    vdtype = np.dtype([(name, order + t) for name, t in vprops])
    count_t, index_t = fprops[0][1]
    fdtype = np.dtype([("n", order + count_t), ("i", order + index_t, 3)]
                      + [(f"p{k}", order + t) for k, (_, t) in enumerate(fprops[1:])])
    if offset + n_vertices * vdtype.itemsize + n_faces * fdtype.itemsize != len(raw) \
            or n_faces == 0 or n_vertices == 0:
        return None  # polygons, trailing data or a truncated file
    vertices = np.frombuffer(raw, vdtype, n_vertices, offset)
    records = np.frombuffer(raw, fdtype, n_faces, offset + n_vertices * vdtype.itemsize)
    if not (records["n"] == 3).all():
        return None
    faces = records["i"].astype(np.int64)
    if faces.min() < 0 or faces.max() >= n_vertices:
        return None
    positions = np.stack([vertices[c].astype(np.float64) for c in "xyz"], axis=1)
    normals = None
    if {"nx", "ny", "nz"} <= set(vnames):
        normals = np.stack([vertices[c].astype(np.float64) for c in ("nx", "ny", "nz")], axis=1)
    return positions, faces, normals


# A binary STL: an 80-byte header, a uint32 triangle count, then per
# triangle its normal, its three corners (float32) and a uint16 attribute.
_STL_FACET = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attribute", "<u2")])


def read_plain_stl(path: str) -> tuple[np.ndarray, np.ndarray] | None:
    """(positions (3F, 3) float64, faces (F, 3) int64) of a binary STL, as
    trimesh reads it: every triangle its own three vertices, in file order
    (the bake merges duplicates afterwards, as for trimesh's); the facet
    normals and attributes are not used.  None for an ASCII STL, an empty one
    or one whose size disagrees with its count (load_mesh says which)."""
    with open(path, "rb") as fh:
        raw = fh.read()
    if len(raw) < 84:
        return None
    count = int.from_bytes(raw[80:84], "little")
    if count == 0 or len(raw) != 84 + _STL_FACET.itemsize * count:
        return None
    facets = np.frombuffer(raw, _STL_FACET, count, 84)
    positions = facets["corners"].reshape(-1, 3).astype(np.float64)
    return positions, np.arange(3 * count, dtype=np.int64).reshape(-1, 3)
