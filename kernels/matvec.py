"""What every C-matrix controller kernel shares (fixed wiring, the learning rules, DEP): the
pairwise-tree sums over an env's sensor or motor channels, the matrix-vector products built on
them, the sensor smoothing and the motor output y = tanh(C x̄ + h).

Every sum over channels goes through spatial.tree_sum on a scratch row (bn over the ns sensor
channels, bm over the nm motor channels), so it is exact under the body's mirror map (mirror
partners are adjacent leaves of the tree) and independent of the batch. Names:
  mat_vec(M, i, v, SENSORS)    (M v)_i  = Σ_j M[i, j] v[j], j over the sensors
  mat_vec(M, i, v, MOTORS)     (M v)_i  = Σ_k M[i, k] v[k], k over the motors
  matT_vec(M, k, v, SENSORS)   (Mᵀ v)_k = Σ_j M[j, k] v[j], j over the sensors
  matT_vec(M, j, v, MOTORS)    (Mᵀ v)_j = Σ_i M[i, j] v[i], i over the motors
A kernel using these has ns, nm, the scratch rows bn (E, ns) and bm (E, nm), and for
smooth/output the fields p_s4avg (E,), xbar and xn (E, ns), C (E, nm, ns), h (E, nm).
"""
import taichi as ti

from . import spatial as sp

SENSORS, MOTORS = 0, 1       # which channels a product sums over
UNROLLED = 48                # products over at most this many channels are summed in registers


def allocate(kernel, f, table, sizes):
    """A controller kernel's fields from its declaration table: rows (name, shape, dtype, role)
    with shape a string of size letters (m motors, n sensors, H history) or "" (one per env);
    role "shared" allocates without the env axis (the same for every env). The table stays on
    the kernel as `arrays`; its "state" rows are what Controller.state snapshots."""
    kernel.arrays = tuple(table)
    for name, shape, dtype, role in table:
        dims = [sizes[c] for c in shape]
        setattr(kernel, name, f.shared(dtype, *dims) if role == "shared" else f.per_env(dtype, *dims))


class TreeSums:
    @ti.func
    def tree_n(self, e):
        sp.tree_sum(self.bn, e, 0, self.ns)
        return self.bn[e, 0]

    @ti.func
    def tree_m(self, e):
        sp.tree_sum(self.bm, e, 0, self.nm)
        return self.bm[e, 0]

    @ti.func
    def contract(self, e, M: ti.template(), i, v: ti.template(), buf: ti.template(), size: ti.template(),
                 transposed: ti.template()):
        """Σ_j M[i, j] v[j] (transposed: Σ_j M[j, i] v[j]) for j < size, by spatial.tree_sum's
        additions in its order (the same bits): up to UNROLLED channels unrolled in registers
        (1.8x faster ULR at 18 channels than through memory), else through the tree on buf."""
        out = 0.0
        if ti.static(int(size) <= UNROLLED):
            x = ti.Vector([0.0] * int(size), dt=ti.f64)
            for j in ti.static(range(int(size))):
                if ti.static(transposed):
                    x[j] = M[e, j, i] * v[e, j]
                else:
                    x[j] = M[e, i, j] * v[e, j]
            for k, s in ti.static(sp.tree_pairs(size)):
                x[k] = x[k] + x[k + s]
            out = x[0]
        else:
            for j in range(size):
                if ti.static(transposed):
                    buf[e, j] = M[e, j, i] * v[e, j]
                else:
                    buf[e, j] = M[e, i, j] * v[e, j]
            sp.tree_sum(buf, e, 0, size)
            out = buf[e, 0]
        return out

    @ti.func
    def product(self, e, M: ti.template(), i, v: ti.template(), over: ti.template(), transposed: ti.template()):
        out = 0.0
        if ti.static(over == SENSORS):
            out = self.contract(e, M, i, v, self.bn, self.ns, transposed)
        else:
            out = self.contract(e, M, i, v, self.bm, self.nm, transposed)
        return out

    @ti.func
    def mat_vec(self, e, M: ti.template(), i, v: ti.template(), over: ti.template()):
        return self.product(e, M, i, v, over, False)

    @ti.func
    def matT_vec(self, e, M: ti.template(), i, v: ti.template(), over: ti.template()):
        return self.product(e, M, i, v, over, True)

    @ti.func
    def smooth(self, e, io: ti.template()):
        """xn = x̄_k = x̄_{k−1} + (x_k − x̄_{k−1}) / s4avg, or x_k for s4avg ≤ 1 (the paper's s4avg)."""
        s4 = self.p_s4avg[e]
        for j in range(self.ns):
            x = io.x[e, j]
            if s4 > 1.0:
                x = self.xbar[e, j] + (io.x[e, j] - self.xbar[e, j]) / s4
            self.xn[e, j] = x

    @ti.func
    def output(self, e, io: ti.template()):
        """io.y = tanh(C x̄_k + h), x̄_k = xn (the controller K(x) = g(Cx + h), the paper's Eq. 5)."""
        for i in range(self.nm):
            io.y[e, i] = ti.tanh(self.mat_vec(e, self.C, i, self.xn, SENSORS) + self.h[e, i])
