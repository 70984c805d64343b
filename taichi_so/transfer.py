"""Copies between numpy arrays and Taichi fields, many fields per kernel launch.

Taichi's field.from_numpy / to_numpy compile one small kernel per field (the field is a
template argument): a new batch shape has some 80 fields, and those compiles cost more than the
fused physics kernel itself (measured: 11 s of 25 s for a 4-env TWOWHEELED). Here one kernel
copies a whole set of fields through one flat f64 buffer; it is compiled once per set of fields
(so once per batch shape and purpose) and cached.

    with batch():            # put() calls inside are queued, then written by one kernel
        put(field, array)    # array may be smaller than the field: the rest is zero (padding)
    arrays = read([f1, f2])  # one kernel, numpy arrays of the fields' shapes and dtypes

Integers (i32, u32) travel as f64, which holds them exactly. Each field element is written by
exactly one loop iteration, so copies are exact and deterministic.
"""

import contextlib

import numpy as np

_KERNELS: dict = {}
_QUEUE = None


def shape_of(f) -> tuple:
    """The numpy shape of a field (scalar, vector or matrix elements)."""
    shape = tuple(f.shape)
    if hasattr(f, "n"):
        shape += (f.n,) if getattr(f, "ndim", 2) == 1 else (f.n, f.m)
    return shape


def _np_dtype(f):
    import taichi as ti
    return {ti.i32: np.int32, ti.u32: np.uint32, ti.f64: np.float64}[f.dtype]


def _padded(f, a):
    a = np.asarray(a)
    want = shape_of(f)
    if a.shape == want:
        return a
    out = np.zeros(want)
    out[tuple(slice(0, n) for n in a.shape)] = a
    return out


@contextlib.contextmanager
def batch():
    """Queue the put() calls of the block and write them with one kernel at its end (nested
    blocks join the outermost one)."""
    global _QUEUE
    if _QUEUE is not None:
        yield
        return
    _QUEUE = []
    try:
        yield
        pending = _QUEUE
    finally:
        _QUEUE = None
    write(pending)


def put(field, array):
    """Write array into field (zero-padded to its shape); queued inside a batch() block."""
    if _QUEUE is not None:
        _QUEUE.append((field, array))
    else:
        write([(field, array)])


def write(pairs):
    """Write [(field, array)] with one kernel launch (the last write of a field wins)."""
    last = {}
    for f, a in pairs:
        last[id(f)] = (f, a)
    if not last:
        return
    fields = [f for f, _ in last.values()]
    kernel, sizes = _kernel(fields, "write")
    buf = np.concatenate([np.ascontiguousarray(_padded(f, a), dtype=np.float64).reshape(-1) for f, a in last.values()])
    assert buf.size == sum(sizes)
    kernel(buf)


def read(fields) -> list:
    """The fields' contents as numpy arrays (their shapes and dtypes), with one kernel launch."""
    fields = list(fields)
    kernel, sizes = _kernel(fields, "read")
    buf = np.zeros(sum(sizes))
    kernel(buf)
    out, o = [], 0
    for f, n in zip(fields, sizes):
        out.append(buf[o:o + n].reshape(shape_of(f)).astype(_np_dtype(f)))
        o += n
    return out


PER_KERNEL = 32     # fields per kernel: Taichi warns about static loops of more iterations


def _kernel(fields, direction):
    """A callable copying the fields through one flat buffer (a kernel per PER_KERNEL fields),
    and each field's size in the buffer."""
    key = (direction,) + tuple(id(f) for f in fields)
    hit = _KERNELS.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[2], fields)):
        return hit[0], hit[1]
    parts = [_build(fields[i:i + PER_KERNEL], direction) for i in range(0, len(fields), PER_KERNEL)]
    sizes = [n for _, part_sizes in parts for n in part_sizes]
    bounds = np.cumsum([0] + [sum(part_sizes) for _, part_sizes in parts])

    def copy(buf):
        for (kernel, _), a, b in zip(parts, bounds[:-1], bounds[1:]):
            part = np.ascontiguousarray(buf[a:b])
            kernel(part)
            if direction == "read":
                buf[a:b] = part

    _KERNELS[key] = (copy, sizes, list(fields))
    return copy, sizes


def _build(fields, direction):
    """A kernel over a static list of fields: for each, a loop over its elements that copies
    between the field and its slice of the flat buffer (row-major, components last)."""
    import taichi as ti

    specs = []
    offset = 0
    for f in fields:
        dims = tuple(f.shape)
        comp = shape_of(f)[len(dims):]
        strides = [int(np.prod(dims[d + 1:])) for d in range(len(dims))]
        ncomp = int(np.prod(comp)) if comp else 1
        specs.append((f, offset, strides, comp, ncomp))
        offset += int(np.prod(dims)) * ncomp
    sizes = [int(np.prod(shape_of(f))) for f in fields]
    writing = direction == "write"

    @ti.kernel
    def copy(buf: ti.types.ndarray(dtype=ti.f64, ndim=1)):
        for k in ti.static(range(len(specs))):
            f, off, strides, comp, ncomp = ti.static(specs[k])
            for I in ti.grouped(f):
                flat = 0
                for d in ti.static(range(len(strides))):
                    flat += I[d] * strides[d]
                base = off + flat * ncomp
                if ti.static(len(comp) == 0):
                    if ti.static(writing):
                        f[I] = ti.cast(buf[base], f.dtype)
                    else:
                        buf[base] = ti.cast(f[I], ti.f64)
                elif ti.static(len(comp) == 1):
                    for c in ti.static(range(comp[0])):
                        if ti.static(writing):
                            f[I][c] = ti.cast(buf[base + c], f.dtype)
                        else:
                            buf[base + c] = ti.cast(f[I][c], ti.f64)
                else:
                    for i, j in ti.static(ti.ndrange(comp[0], comp[1])):
                        if ti.static(writing):
                            f[I][i, j] = ti.cast(buf[base + i * comp[1] + j], f.dtype)
                        else:
                            buf[base + i * comp[1] + j] = ti.cast(f[I][i, j], ti.f64)

    return copy, sizes
