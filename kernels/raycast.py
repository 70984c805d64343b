"""Ray casting of a body's visual shapes over a checker ground, one thread per pixel.

Every view (one camera over one env's shapes at one frame) is ray-cast with analytic ray-
primitive intersections: spheres, capsules (a cylinder and two end spheres), boxes (slabs in the
box's own axes). A pixel sees the nearest shape, shaded by the angle to a distant light, or the
ground plane z = ground_z: a checker, the base path (trail) drawn into it, and the bodies'
shadow (a second ray toward the light). Far ground fades into the sky. No display, OpenGL or
EGL: the same code runs on the CPU and on a GPU. All inputs are ndarrays, so one compile serves
every body, image size and view count.

Inputs (float64 unless said):
  cam    (V, 13)     eye, forward, right, up (unit vectors), tan(vertical fov / 2)
  geo    (V, S, 20)  per shape: a (0:3), b (3:6), radius (6), rotation row-major (7:16),
                     bounding sphere centre (16:19) and radius (19); see taichi_so/scene.py
  kind   (S,) i32    enums.SHAPE_*
  color  (S, 3)      RGB in [0, 1]
  bound  (V, 4)      a sphere around all shapes of the view
  trail  (K, NX, NY) i32, per trail texture: the first record index at which each ground cell
                     was on the base path (a large number: never)
  tmeta  (V, 5)      texture index (-1: no trail), x0, y0, cell size, the view's record index
  world  (8,)        ground_z, checker size, light direction (3), fog distance, -, -
Writes img (V, H, W, 3) u8. Pixel (i, j) of an H x W view looks along
forward + x right + y up with x = (2j + 1 - W)/H tan, y = (H - 2i - 1)/H tan: for a camera in
a mirror plane, column j and column W-1-j see mirrored rays exactly.
"""
import taichi as ti

from ..enums import SHAPE_BOX, SHAPE_CAPSULE, SHAPE_SPHERE

INF = 1e30
EPS = 1e-7


@ti.func
def v3(a: ti.template(), v, s, k):
    return ti.Vector([a[v, s, k], a[v, s, k + 1], a[v, s, k + 2]], dt=ti.f64)


@ti.func
def rot(a: ti.template(), v, s):
    return ti.Matrix([[a[v, s, 7], a[v, s, 8], a[v, s, 9]], [a[v, s, 10], a[v, s, 11], a[v, s, 12]],
                      [a[v, s, 13], a[v, s, 14], a[v, s, 15]]], dt=ti.f64)


@ti.func
def nearest_root(t1, t2):
    """The smaller root beyond EPS (INF if neither is): the ray may start inside a shape."""
    t = INF
    if t1 > EPS:
        t = t1
    elif t2 > EPS:
        t = t2
    return t


@ti.func
def hit_sphere(o, d, c, r):
    oc = o - c
    b = oc.dot(d)
    h = b * b - (oc.dot(oc) - r * r)
    t = INF
    if h > 0.0:
        sq = ti.sqrt(h)
        t = nearest_root(-b - sq, -b + sq)
    return t


@ti.func
def hit_capsule(o, d, pa, pb, r):
    """The nearest of the cylinder between the ends (where it lies between them) and the two end spheres."""
    ba, oa = pb - pa, o - pa
    baba, bard, baoa = ba.dot(ba), ba.dot(d), ba.dot(oa)
    t = ti.min(hit_sphere(o, d, pa, r), hit_sphere(o, d, pb, r))
    a = baba - bard * bard
    if a > 1e-12 * baba and baba > 0.0:
        b = baba * d.dot(oa) - baoa * bard
        c = baba * oa.dot(oa) - baoa * baoa - r * r * baba
        h = b * b - a * c
        if h > 0.0:
            sq = ti.sqrt(h)
            for k in ti.static(range(2)):
                tk = (-b - sq) / a if k == 0 else (-b + sq) / a
                y = baoa + tk * bard
                if tk > EPS and tk < t and y > 0.0 and y < baba:
                    t = tk
    return t


@ti.func
def hit_box(o, d, c, h, R):
    """Slabs in the box's axes (R's columns): the nearest entry (or exit, from inside)."""
    ol = R.transpose() @ (o - c)
    dl = R.transpose() @ d
    tn, tf = -INF, INF
    for k in ti.static(range(3)):
        dk = dl[k]
        if ti.abs(dk) < 1e-12:
            dk = 1e-12
        t1, t2 = (-h[k] - ol[k]) / dk, (h[k] - ol[k]) / dk
        tn = ti.max(tn, ti.min(t1, t2))
        tf = ti.min(tf, ti.max(t1, t2))
    t = INF
    if tn <= tf:
        t = nearest_root(tn, tf)
    return t


@ti.func
def shape_normal(k, p, geo: ti.template(), v, s):
    a, b = v3(geo, v, s, 0), v3(geo, v, s, 3)
    n = ti.Vector([0.0, 0.0, 1.0], dt=ti.f64)
    if k == SHAPE_SPHERE:
        n = p - a
    elif k == SHAPE_CAPSULE:
        ba = b - a
        u = ti.math.clamp((p - a).dot(ba) / ti.max(ba.dot(ba), 1e-30), 0.0, 1.0)
        n = p - a - ba * u
    else:
        R = rot(geo, v, s)
        pl = R.transpose() @ (p - a)
        best, axis = -1.0, 0
        for i in ti.static(range(3)):
            f = ti.abs(pl[i]) / ti.max(b[i], 1e-30)
            if f > best:
                best, axis = f, i
        nl = ti.Vector([0.0, 0.0, 0.0], dt=ti.f64)
        for i in ti.static(range(3)):
            if i == axis:
                nl[i] = 1.0 if pl[i] >= 0.0 else -1.0
        n = R @ nl
    return n.normalized()


@ti.func
def trace(o, d, v, geo: ti.template(), kind: ti.template(), bound: ti.template(), S):
    """(t, shape) of the nearest shape along the ray (INF, -1 if none)."""
    best, hit = INF, -1
    bc = ti.Vector([bound[v, 0], bound[v, 1], bound[v, 2]], dt=ti.f64)
    if hit_sphere(o, d, bc, bound[v, 3]) < INF or (o - bc).norm() < bound[v, 3]:
        for s in range(S):
            oc = o - v3(geo, v, s, 16)
            bo = oc.dot(d)
            br = geo[v, s, 19]
            if oc.dot(oc) - bo * bo <= br * br and (bo <= 0.0 or oc.dot(oc) <= br * br):
                k = kind[s]
                a, b = v3(geo, v, s, 0), v3(geo, v, s, 3)
                t = INF
                if k == SHAPE_SPHERE:
                    t = hit_sphere(o, d, a, geo[v, s, 6])
                elif k == SHAPE_CAPSULE:
                    t = hit_capsule(o, d, a, b, geo[v, s, 6])
                elif k == SHAPE_BOX:
                    t = hit_box(o, d, a, b, rot(geo, v, s))
                if t < best:
                    best, hit = t, s
    return best, hit


@ti.func
def sky(d):
    u = ti.max(d[2], 0.0)
    return ti.Vector([0.86, 0.90, 0.95], dt=ti.f64) * (1.0 - u) + ti.Vector([0.52, 0.67, 0.88], dt=ti.f64) * u


@ti.kernel
def render(img: ti.types.ndarray(), cam: ti.types.ndarray(), geo: ti.types.ndarray(), kind: ti.types.ndarray(),
           color: ti.types.ndarray(), bound: ti.types.ndarray(), trail: ti.types.ndarray(),
           tmeta: ti.types.ndarray(), world: ti.types.ndarray()):
    V, H, W, S = img.shape[0], img.shape[1], img.shape[2], kind.shape[0]
    light = ti.Vector([world[2], world[3], world[4]], dt=ti.f64)
    for v, i, j in ti.ndrange(V, H, W):
        eye = ti.Vector([cam[v, 0], cam[v, 1], cam[v, 2]], dt=ti.f64)
        fwd = ti.Vector([cam[v, 3], cam[v, 4], cam[v, 5]], dt=ti.f64)
        right = ti.Vector([cam[v, 6], cam[v, 7], cam[v, 8]], dt=ti.f64)
        up = ti.Vector([cam[v, 9], cam[v, 10], cam[v, 11]], dt=ti.f64)
        x = (2.0 * j + 1.0 - W) / H * cam[v, 12]
        y = (H - 2.0 * i - 1.0) / H * cam[v, 12]
        d = (fwd + x * right + y * up).normalized()
        t, s = trace(eye, d, v, geo, kind, bound, S)
        rgb = sky(d)
        tg = INF
        if d[2] < 0.0:
            tg = (world[0] - eye[2]) / d[2]
        if s >= 0 and t < tg:
            p = eye + t * d
            n = shape_normal(kind[s], p, geo, v, s)
            base = ti.Vector([color[s, 0], color[s, 1], color[s, 2]], dt=ti.f64)
            if kind[s] == SHAPE_SPHERE:          # quadrants in the segment's x-z plane show rolling
                R = rot(geo, v, s)
                if n.dot(ti.Vector([R[0, 0], R[1, 0], R[2, 0]])) * n.dot(ti.Vector([R[0, 2], R[1, 2], R[2, 2]])) > 0.0:
                    base = base * 0.72
            hv = (light - d).normalized()
            spec = ti.max(n.dot(hv), 0.0) ** 32
            rgb = base * (0.35 + 0.65 * ti.max(n.dot(light), 0.0)) + 0.2 * spec
        elif tg < INF and tg > 0.0:
            g = eye + tg * d
            ci = ti.cast(ti.floor(ti.abs(g[0]) / world[1] + 0.5), ti.i64)
            cj = ti.cast(ti.floor(ti.abs(g[1]) / world[1] + 0.5), ti.i64)
            rgb = ti.Vector([0.80, 0.80, 0.78], dt=ti.f64) if (ci + cj) % 2 == 0 else \
                ti.Vector([0.64, 0.65, 0.66], dt=ti.f64)
            tex = ti.cast(tmeta[v, 0], ti.i32)
            if tex >= 0:
                ti_ = ti.cast(ti.floor((g[0] - tmeta[v, 1]) / tmeta[v, 3]), ti.i32)
                tj = ti.cast(ti.floor((g[1] - tmeta[v, 2]) / tmeta[v, 3]), ti.i32)
                if 0 <= ti_ < trail.shape[1] and 0 <= tj < trail.shape[2]:
                    if trail[tex, ti_, tj] <= tmeta[v, 4]:
                        rgb = ti.Vector([0.16, 0.55, 0.30], dt=ti.f64)
            ts, _ = trace(g + 1e-6 * light, light, v, geo, kind, bound, S)
            if ts < INF:
                rgb = rgb * 0.62
            fog = 1.0 - ti.exp(-tg / world[5])
            rgb = rgb * (1.0 - fog) + sky(d) * fog
        for c in ti.static(range(3)):
            img[v, i, j, c] = ti.cast(ti.min(ti.max(rgb[c], 0.0), 1.0) * 255.0 + 0.5, ti.u8)
