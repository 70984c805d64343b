"""Counter-based hash RNG: a uniform number is a pure function of (env seed, step, channel).

No per-thread generator state exists, so results do not depend on threads, batch size or
launch splits. PCG-RXS-M-XS 32-bit hash (O'Neill 2014; Jarzynski & Olano 2020)."""
import taichi as ti


@ti.func
def pcg(v):
    state = ti.cast(v, ti.u32) * ti.u32(747796405) + ti.u32(2891336453)
    word = ((state >> ((state >> ti.u32(28)) + ti.u32(4))) ^ state) * ti.u32(277803737)
    return (word >> ti.u32(22)) ^ word


@ti.func
def uniform(seed, step, channel):
    """A number in [-1, 1) from the env seed, the control step and the channel."""
    h = pcg(ti.cast(seed, ti.u32) ^ pcg(ti.cast(step, ti.u32) ^ pcg(ti.cast(channel, ti.u32) + ti.u32(0x9E3779B9))))
    return ti.cast(h, ti.f64) * (2.0 / 4294967296.0) - 1.0


def pcg_np(v):
    """The same hash in numpy (uint32), for deriving env seeds on the host."""
    import numpy as np
    with np.errstate(over="ignore"):
        state = np.asarray(v, dtype=np.uint32) * np.uint32(747796405) + np.uint32(2891336453)
        word = ((state >> ((state >> np.uint32(28)) + np.uint32(4))) ^ state) * np.uint32(277803737)
        return (word >> np.uint32(22)) ^ word
