"""Spatial algebra in the world frame about the origin O (docs/physics.md, "Notation").

Motion vectors v = (w; v_O), force vectors f = (n_O; f). Every function here is a pure
ti.func on small local vectors; 6x6 is the largest local matrix.
"""
import taichi as ti

vec3 = ti.types.vector(3, ti.f64)
vec4 = ti.types.vector(4, ti.f64)
vec6 = ti.types.vector(6, ti.f64)
mat3 = ti.types.matrix(3, 3, ti.f64)
mat6 = ti.types.matrix(6, 6, ti.f64)
sym6 = ti.types.vector(21, ti.f64)     # a symmetric 6x6 stored as its lower triangle, row by row
SYM = [(i, j) for i in range(6) for j in range(i + 1)]


@ti.func
def sym_pack(A):
    """The lower triangle of A (i >= j), the storage of the Scratch inertias: 21 numbers
    instead of 36 to store, load and add (what is left of the step is mostly such traffic)."""
    return sym6([A[i, j] for i, j in ti.static(SYM)])


@ti.func
def sym_unpack(v):
    """The symmetric 6x6 whose lower triangle is v (both triangles from the same numbers)."""
    A = mat6(0.0)
    for k in ti.static(range(21)):
        i, j = ti.static(SYM[k])
        A[i, j] = v[k]
        if ti.static(i != j):
            A[j, i] = v[k]
    return A


@ti.func
def top(v):
    return vec3(v[0], v[1], v[2])


@ti.func
def bottom(v):
    return vec3(v[3], v[4], v[5])


@ti.func
def join(a, b):
    return vec6(a[0], a[1], a[2], b[0], b[1], b[2])


@ti.func
def skew(v):
    return mat3([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@ti.func
def cross_motion(v, u):
    """v x_m u for motion vectors."""
    w, vo = top(v), bottom(v)
    return join(w.cross(top(u)), w.cross(bottom(u)) + vo.cross(top(u)))


@ti.func
def cross_force(v, f):
    """v x_f f for a motion vector v and a force vector f."""
    w, vo = top(v), bottom(v)
    return join(w.cross(top(f)) + vo.cross(bottom(f)), w.cross(bottom(f)))


@ti.func
def spatial_inertia(m, c, Ic):
    """Spatial inertia about O of a body of mass m, world centre of mass c and world
    rotational inertia Ic about the centre of mass."""
    C = skew(c)
    upper = Ic - m * (C @ C)
    out = mat6(0.0)
    for i, j in ti.static(ti.ndrange(3, 3)):
        out[i, j] = upper[i, j]
        out[i, j + 3] = m * C[i, j]
        out[i + 3, j] = -m * C[i, j]
    for i in ti.static(range(3)):
        out[i + 3, i + 3] = m
    return out


@ti.func
def wrench_at(x, F):
    """Force F applied at world point x, as a force vector about O."""
    return join(x.cross(F), F)


@ti.func
def point_impedance(x, B):
    """J^T B J for the point x: the 6x6 (about O) of a 3x3 symmetric B that acts on the
    velocity v_x = v_O + w x x of the body point at x and returns a force there. It has the
    form of a point mass's spatial inertia (B = m I gives spatial_inertia(m, x, 0))."""
    X = skew(x)
    upper = -(X @ B @ X)
    side = X @ B
    lower = -(B @ X)
    out = mat6(0.0)
    for i, j in ti.static(ti.ndrange(3, 3)):
        out[i, j] = upper[i, j]
        out[i, j + 3] = side[i, j]
        out[i + 3, j] = lower[i, j]
        out[i + 3, j + 3] = B[i, j]
    return out


# sin_cos: the polynomial kernels of fdlibm (k_sin.c, k_cos.c; |r| <= pi/4, under 1 ulp) after a
# two-term Cody-Waite reduction by pi/2 (PIO2_HI has 33 bits, so n PIO2_HI is exact for n < 2^20)
SIN_POLY = (-1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04,
            2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10)
COS_POLY = (4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05,
            -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11)
TWO_OVER_PI = 6.36619772367581382433e-01
PIO2_HI, PIO2_LO = 1.57079632673412561417e+00, 6.07710050650619224932e-11
SIN_COS_REDUCED = 8.0e5        # |q| beyond this (n >= 2^19): libm's sin and cos


@ti.func
def _poly(z, c: ti.template()):
    """c[0] + z (c[1] + z (c[2] + ...)) by Horner's rule, unrolled (sin_cos and tanh)."""
    n = ti.static(len(c))
    p = c[n - 1]
    for i in ti.static(range(n - 2, -1, -1)):
        p = c[i] + z * p
    return p


@ti.func
def sin_cos(q):
    """(sin q, cos q), about twice as fast as libm's pair and within 2 ulp of it (absolute error
    under 1.2e-16; 85 % of values bit-equal on [-2e4, 2e4]). Computed on |q|, so sin is exactly
    odd and cos exactly even, as the mirror tests need."""
    aq = ti.abs(q)
    sn, cs = 0.0, 0.0
    if aq < SIN_COS_REDUCED:
        n = ti.floor(aq * TWO_OVER_PI + 0.5)
        r = (aq - n * PIO2_HI) - n * PIO2_LO
        z = r * r
        s = r + r * z * _poly(z, ti.static(SIN_POLY))
        hz = 0.5 * z
        w = 1.0 - hz
        c = w + (((1.0 - w) - hz) + z * z * _poly(z, ti.static(COS_POLY)))
        k = ti.cast(n, ti.i32)
        odd = (k & 1) != 0
        sn = ti.select(odd, c, s)
        cs = ti.select(odd, s, c)
        sn = ti.select((k & 2) != 0, -sn, sn)
        cs = ti.select(((k + 1) & 2) != 0, -cs, cs)
    else:
        sn, cs = ti.sin(aq), ti.cos(aq)
    return ti.select(q < 0.0, -sn, sn), cs


# tanh: below TANH_POLY_END x + x^3 P(x^2), P of degree 9 fitted by weighted least squares to
# extended-precision tanh on 4000 Chebyshev points (relative error under 1.5e-16), above it
# (1 - E) / (1 + E) with E = exp(-2|x|)
TANH_POLY = (-3.3333333333332466e-01, 1.3333333333186267e-01, -5.3968253883332505e-02, 2.1869486125132103e-02,
             -8.8631962937939560e-03, 3.5917327053524182e-03, -1.4532754640732468e-03, 5.7929763402082990e-04,
             -2.1054636986086558e-04, 5.1179359645156835e-05)
TANH_POLY_END = 0.55
TANH_ONE = 22.0               # tanh(x) rounds to 1 beyond this


@ti.func
def tanh(x):
    """tanh x from a polynomial and one exp instead of libm's tanh (which calls expm1);
    computed on |x|, so exactly odd."""
    a = ti.abs(x)
    t = 1.0
    if a < TANH_POLY_END:
        z = a * a
        t = a + a * z * _poly(z, ti.static(TANH_POLY))
    elif a < TANH_ONE:
        E = ti.exp(-2.0 * a)
        t = (1.0 - E) / (1.0 + E)
    return ti.select(x < 0.0, -t, t)


@ti.func
def rotation(k, q):
    """Rodrigues: rotation by angle q about the unit axis k."""
    s, c = sin_cos(q)
    K = skew(k)
    return ti.Matrix.identity(ti.f64, 3) + s * K + (1.0 - c) * (K @ K)


@ti.func
def quat_to_mat(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    return mat3([[1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
                 [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
                 [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)]])


@ti.func
def quat_integrate(q, w, h):
    """q + h/2 (0, w) (x) q, re-normalised; w is the world-frame angular velocity."""
    dq = vec4(-w[0] * q[1] - w[1] * q[2] - w[2] * q[3],
              w[0] * q[0] + w[1] * q[3] - w[2] * q[2],
              w[1] * q[0] + w[2] * q[1] - w[0] * q[3],
              w[2] * q[0] + w[0] * q[2] - w[1] * q[1])
    r = q + (0.5 * h) * dq
    return r / ti.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3])


@ti.func
def solve6(A, b):
    """Solve A x = b for a symmetric positive-definite 6x6 A (unrolled Cholesky)."""
    L = mat6(0.0)
    for j in ti.static(range(6)):
        d = A[j, j]
        for k in ti.static(range(j)):
            d -= L[j, k] * L[j, k]
        L[j, j] = ti.sqrt(d)
        for i in ti.static(range(j + 1, 6)):
            s = A[i, j]
            for k in ti.static(range(j)):
                s -= L[i, k] * L[j, k]
            L[i, j] = s / L[j, j]
    y = vec6(0.0)
    for i in ti.static(range(6)):
        s = b[i]
        for k in ti.static(range(i)):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    x = vec6(0.0)
    for ii in ti.static(range(6)):
        i = ti.static(5 - ii)
        s = y[i]
        for k in ti.static(range(i + 1, 6)):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return x


def tree_pairs(n):
    """The additions (i, s) of tree_sum over n entries, in its order: x[i] = x[i] + x[i + s]."""
    n, pairs, s = int(n), [], 1
    while s < n:
        pairs += [(i, s) for i in range(0, n - s, 2 * s)]
        s *= 2
    return pairs


@ti.func
def tree_sum(buf: ti.template(), e, start, n):
    """Pairwise sum of buf[e, start:start+n] into buf[e, start] (stride doubling).

    Mirror partners placed at sibling leaves of this tree (checked by the model builder)
    are added to each other before anything else, which keeps mirrored runs bit-exact."""
    s = 1
    while s < n:
        i = 0
        while i + s < n:
            buf[e, start + i] = buf[e, start + i] + buf[e, start + i + s]
            i += 2 * s
        s *= 2


@ti.func
def non_finite(x):
    return ti.math.isnan(x) or ti.math.isinf(x)
