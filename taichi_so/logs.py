"""Run logs: the recorded time series of a run plus its full configuration, in one .npz.

Keys: `series/NAME` (time x env x ...) for every recorded channel, `param/NAME` (env,) for
every resolved parameter, and `config`, a JSON string with body, controller, seed, dt,
substeps, sensor and motor names, arch, thread count, versions and `format` (2; a log without it
was written before run folders had manifests and reads the same). A log of `taichi-so run` may
also hold `history`, a JSON list of the processes that ran it (start step, runtime, wall time):
one entry per resume. Written atomically (taichi_so/files.py); read with allow_pickle=False.
"""
from __future__ import annotations

import json
import os
import zipfile

import numpy as np

from . import files
from .errors import SnapshotError

FORMAT = 2


def atomic_savez(path, arrays: dict):
    """np.savez to a temporary file, fsync, then rename: a reader never sees half a file."""
    files.write_atomic(path, write=lambda fh: np.savez(fh, **arrays))


def log_config(sim) -> dict:
    """What a log's config says of the simulation beyond Simulation.config(): the names of its
    channels and segments, and the envs that diverged (env: control step)."""
    return dict(sensor_names=sim.sensor_names, motor_names=sim.motor_names, segment_names=sim.model.segment_names,
                diverged={str(k): v for k, v in sim.diverged.items()})


def write_log(path, sim, series: dict, extra: dict | None = None):
    cfg = sim.config()
    cfg.update(**log_config(sim), format=FORMAT, **(extra or {}))
    d = {"config": np.array(json.dumps(cfg, default=str))}
    d.update({"series/" + k: v for k, v in series.items()})
    d.update({"param/" + k: v for k, v in sim.params.items()})
    atomic_savez(path, d)


def read_npz(path, what):
    """-> (arrays, config) of a taichi-so .npz file (a log or a saved state), read with
    allow_pickle=False; one clear error naming the file if it is not one."""
    path = os.fspath(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            d = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise SnapshotError(f"{path}: not a taichi-so {what}, or damaged ({str(err).splitlines()[0][:120]})") from None
    if "config" not in d:
        raise SnapshotError(f"{path}: missing field 'config' (not a taichi-so {what})")
    try:
        cfg = json.loads(str(d["config"]))
    except json.JSONDecodeError:
        raise SnapshotError(f"{path}: field 'config' is not valid JSON") from None
    if not isinstance(cfg, dict):
        raise SnapshotError(f"{path}: field 'config' is not a taichi-so configuration")
    if int(cfg.get("format", 1)) > FORMAT:
        raise SnapshotError(f"{path}: written by a newer taichi-so (format {cfg['format']}; this one reads up to "
                            f"{FORMAT})")
    return d, cfg


def read_log(path):
    """-> (series, params, config); a clear error if the file is not a taichi-so log."""
    d, cfg = read_npz(path, "log")
    series = {k[7:]: v for k, v in d.items() if k.startswith("series/")}
    params = {k[6:]: v for k, v in d.items() if k.startswith("param/")}
    return series, params, cfg
