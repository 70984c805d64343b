"""The folder of a `taichi-so run`: a log in chunks, checkpoints, and a manifest written last, so
that whatever moment the process dies, `--resume` continues it bit for bit.

While the run goes on, DIR holds

  manifest.json            the run's one source of truth, replaced atomically at each commit:
                           format, the run's config (as the first process wrote it), target_steps,
                           record_every, checkpoint_steps, record groups, the command line,
                           done_steps, `chunks` (file, first/last record step, records, bytes,
                           sha256) and `checkpoints` (the last two: file, step, sha256)
  log/NNNNNN.npz           the records of one checkpoint interval (series/NAME arrays)
  state/SSSSSSSSSSSS.npz   the complete state after step S (Simulation.save's file)
  .lock                    the writing process (taichi_so/files.py)

A commit writes the interval's chunk, then the state, then the manifest; a kill before the
manifest's rename leaves the previous manifest in force, and what it does not name is stale (it
is removed on resume). So a checkpoint costs what it adds, never a rewrite of the log so far.
When the run is complete, the chunks are joined into run.npz (streamed one channel at a time),
the last state is copied to final_state.npz, trajectory.png is drawn, and only then the
manifest, the chunks and the states are removed.

Resume reads the manifest, checks each chunk and state against its size and sha256 and each
state's step against the manifest, and continues from the newest checkpoint whose state and
chunks all agree; an older one is used only when the newest is damaged (said in one line, the
damaged files moved to DIR/damaged/), and no consistent checkpoint is a one-line error.
"""
from __future__ import annotations

import io
import json
import os
import shutil
import zipfile

import numpy as np

from . import files
from .errors import SnapshotError
from .logs import FORMAT, log_config, read_npz       # FORMAT: of manifest.json and of run.npz's config
MANIFEST = "manifest.json"
KEEP_CHECKPOINTS = 2


class RunFolder:
    """One run's output folder (see the module docstring)."""

    def __init__(self, folder):
        self.dir = os.fspath(folder)
        self.manifest_path = os.path.join(self.dir, MANIFEST)

    # -- what is there ------------------------------------------------------------------------
    def state(self):
        """'empty', 'unfinished' (a manifest), 'complete' (run.npz, no manifest) or 'old' (a
        checkpoint of an older version, before manifests)."""
        if os.path.exists(self.manifest_path):
            return "unfinished"
        if os.path.exists(os.path.join(self.dir, "checkpoint.npz")):
            return "old"
        if os.path.exists(os.path.join(self.dir, "run.npz")):
            return "complete"
        return "empty"

    def read_manifest(self):
        try:
            with open(self.manifest_path) as fh:
                m = json.load(fh)
        except (OSError, ValueError) as err:
            raise SnapshotError(f"{self.manifest_path}: damaged, not a taichi-so run manifest ({err})") from None
        if not isinstance(m, dict) or m.get("format") != FORMAT:
            raise SnapshotError(f"{self.manifest_path}: format {m.get('format') if isinstance(m, dict) else '?'}; "
                                f"this taichi-so reads format {FORMAT}")
        return m

    # -- writing ------------------------------------------------------------------------------
    def start(self, config, meta):
        """A fresh run: clear the pieces of any earlier run in the folder, write the first manifest."""
        os.makedirs(self.dir, exist_ok=True)
        self._clear(keep_outputs=False)
        m = dict(format=FORMAT, config=config, done_steps=0, chunks=[], checkpoints=[], **meta)
        files.write_json(self.manifest_path, m)
        return m

    def commit(self, m, sim, series, done):
        """Commit the records since the last commit (series) and the state after step `done`."""
        for sub in ("log", "state"):
            os.makedirs(os.path.join(self.dir, sub), exist_ok=True)
        chunks = list(m["chunks"])
        if series and len(series.get("time", ())):
            buf = io.BytesIO()
            np.savez(buf, **{"series/" + k: v for k, v in series.items()})
            name = os.path.join("log", f"{len(chunks):06d}.npz")
            data = buf.getvalue()
            sha = files.write_atomic(os.path.join(self.dir, name), data)
            chunks.append(dict(file=name, records=int(len(series["time"])), bytes=len(data), sha256=sha,
                               until_step=int(done)))
        buf = io.BytesIO()
        np.savez(buf, **sim.save_dict())
        name = os.path.join("state", f"{done:012d}.npz")
        data = buf.getvalue()
        sha = files.write_atomic(os.path.join(self.dir, name), data)
        kept = [c for c in m["checkpoints"] if c["step"] != done][-(KEEP_CHECKPOINTS - 1):]
        new = dict(m, done_steps=int(done), chunks=chunks,
                   checkpoints=kept + [dict(file=name, step=int(done), bytes=len(data), sha256=sha,
                                            chunks=len(chunks))])
        files.write_json(self.manifest_path, new)
        for c in m["checkpoints"]:
            if c not in new["checkpoints"]:
                files.remove(os.path.join(self.dir, c["file"]))
        return new

    def finish(self, m, sim, draw):
        """The run is complete (m's last checkpoint is its final state): run.npz from the chunks,
        final_state.npz, the plot (draw(series_reader) -> path), then the pieces are removed."""
        last = m["checkpoints"][-1]
        run_npz = os.path.join(self.dir, "run.npz")
        self.join_log(m, run_npz, sim)
        with open(os.path.join(self.dir, last["file"]), "rb") as fh:
            files.write_atomic(os.path.join(self.dir, "final_state.npz"), fh.read())
        png = draw()
        files.remove(self.manifest_path)
        self.clean()
        return run_npz, png

    def join_log(self, m, path, sim, keys=None):
        """Write the log of the chunks to `path` as one .npz (taichi_so/logs.py's layout), one
        channel at a time, so that memory holds one channel, not the whole log."""
        cfg = dict(m["config"], **log_config(sim), target_steps=m["target_steps"], record_every=m["record_every"],
                   checkpoint_steps=m["checkpoint_steps"], command=m["command"], done_steps=m["done_steps"],
                   record=m["record"], format=FORMAT)
        history = json.dumps(m.get("history", []))
        names = self.series_names(m)

        def write(fh):
            with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
                for key, arr in (("config", np.array(json.dumps(cfg, default=str))), ("history", np.array(history))):
                    with zf.open(key + ".npy", "w", force_zip64=True) as f:
                        np.lib.format.write_array(f, arr, allow_pickle=False)
                for name in names:
                    with zf.open("series/" + name + ".npy", "w", force_zip64=True) as f:
                        np.lib.format.write_array(f, self.read_series(m, name), allow_pickle=False)
                for k, v in sim.params.items():
                    with zf.open("param/" + k + ".npy", "w", force_zip64=True) as f:
                        np.lib.format.write_array(f, np.asarray(v), allow_pickle=False)
        files.write_atomic(path, write=write)
        return path

    def series_names(self, m):
        if not m["chunks"]:
            return []
        with np.load(os.path.join(self.dir, m["chunks"][0]["file"]), allow_pickle=False) as z:
            return [k[7:] for k in z.files if k.startswith("series/")]

    def read_series(self, m, name):
        parts = []
        for c in m["chunks"]:
            with np.load(os.path.join(self.dir, c["file"]), allow_pickle=False) as z:
                parts.append(z["series/" + name])
        return np.concatenate(parts)

    # -- resuming -----------------------------------------------------------------------------
    def _check(self, entry):
        """'' if the file of a manifest entry is there with its size and sha256, else what is wrong."""
        path = os.path.join(self.dir, entry["file"])
        if not os.path.exists(path):
            return f"{entry['file']} is missing"
        if os.path.getsize(path) != entry["bytes"]:
            return f"{entry['file']} has {os.path.getsize(path)} bytes, the manifest says {entry['bytes']}"
        if files.sha256_of(path) != entry["sha256"]:
            return f"{entry['file']} does not match its checksum in the manifest"
        return ""

    def consistent(self, m):
        """-> (manifest cut back to the newest consistent checkpoint, note or ''); a one-line
        SnapshotError when there is none."""
        problems = []
        for ck in reversed(m["checkpoints"]):
            why = self._check(ck)
            if not why:
                d, _ = read_npz(os.path.join(self.dir, ck["file"]), "saved state")
                if int(d.get("state/time_step", -1)) != ck["step"]:
                    why = f"{ck['file']} holds step {int(d.get('state/time_step', -1))}, the manifest says {ck['step']}"
            if not why:
                why = next((w for w in map(self._check, m["chunks"][:ck["chunks"]]) if w), "")
                if not why and ck["chunks"] and m["chunks"][ck["chunks"] - 1]["until_step"] != ck["step"]:
                    why = f"the log's chunks end at step {m['chunks'][ck['chunks'] - 1]['until_step']}, " \
                          f"the checkpoint is at step {ck['step']}"
            if not why:
                keep = [c for c in m["checkpoints"] if c["step"] <= ck["step"]]
                cut = dict(m, done_steps=ck["step"], chunks=m["chunks"][:ck["chunks"]], checkpoints=keep)
                note = ("" if not problems else f"the newest checkpoint is damaged ({problems[0]}); continuing "
                        f"from the one at step {ck['step']}, the damaged files are moved to "
                        f"{os.path.join(self.dir, 'damaged')}")
                return cut, note
            problems.append(why)
        if not m["checkpoints"]:
            raise SnapshotError("no checkpoint")
        raise SnapshotError(f"{self.dir}: no consistent checkpoint to resume from: {'; '.join(problems)}")

    def adopt(self, cut, original):
        """Make `cut` the folder's manifest: files that it does not name are stale temporaries or
        pieces of a commit that did not happen (removed) or damaged (moved to DIR/damaged/)."""
        named = {c["file"] for c in cut["chunks"]} | {c["file"] for c in cut["checkpoints"]}
        damaged = ({c["file"] for c in original["chunks"]} | {c["file"] for c in original["checkpoints"]}) - named
        for f in sorted(damaged):
            src = os.path.join(self.dir, f)
            if os.path.exists(src):
                os.makedirs(os.path.join(self.dir, "damaged", os.path.dirname(f)), exist_ok=True)
                os.replace(src, os.path.join(self.dir, "damaged", f))
        if cut != original:
            files.write_json(self.manifest_path, cut)
        for sub in ("log", "state"):
            folder = os.path.join(self.dir, sub)
            for n in sorted(os.listdir(folder)) if os.path.isdir(folder) else []:
                if os.path.join(sub, n) not in named:
                    files.remove(os.path.join(folder, n))
        for tmp in files.stale_temporaries(self.dir):
            files.remove(tmp)

    def clean(self):
        """Remove what a complete run no longer needs (the chunks, the states, temporaries)."""
        self._clear(keep_outputs=True)

    def _clear(self, keep_outputs):
        """Remove the pieces of a run (and, unless keep_outputs, its outputs) and stale temporaries."""
        for sub in ("log", "state"):
            shutil.rmtree(os.path.join(self.dir, sub), ignore_errors=True)
        for tmp in files.stale_temporaries(self.dir):
            files.remove(tmp)
        for name in ("checkpoint.npz", "run.partial.npz") + (() if keep_outputs else
                                                             ("run.npz", "final_state.npz", "trajectory.png")):
            files.remove(os.path.join(self.dir, name))


# -- runs that resume inside a script (the figure scripts) -------------------------------------
#
# A run is a pure function of (state, parameters, steps, what is recorded). With a memo folder
# set, every Simulation.run call of the process is cut into pieces of at most MEMO_PIECE_SECONDS
# simulated seconds (a multiple of record_every, so the records are the same), and each piece's
# records and the state after it are written under the hash of (state before, parameters,
# steps, record, record_every). A script killed at any moment and run again finds the pieces it
# had done, restores the state after each, and computes from the first missing one: the same
# numbers, bit for bit, having lost at most one piece.

MEMO_PIECE_SECONDS = 60.0
_memo = {"dir": None, "used": set(), "hits": 0, "runs": 0}


def set_memo_dir(folder):
    """Memoize every Simulation.run of this process in `folder` (None: off)."""
    _memo.update(dir=None if folder is None else os.fspath(folder), used=set(), hits=0, runs=0)


def memo_dir():
    return _memo["dir"]


def forget():
    """Remove the pieces this process used (its script finished) and stop memoizing; -> (hits, runs)."""
    for key in _memo["used"]:
        files.remove(os.path.join(_memo["dir"], key + ".npz"))
    hits = (_memo["hits"], _memo["runs"])
    try:
        os.rmdir(_memo["dir"])
    except (OSError, TypeError):
        pass
    set_memo_dir(None)
    return hits


def _key(sim, steps, record, record_every):
    import hashlib

    h = hashlib.sha256()
    h.update(json.dumps([sim.config()["body"], sim.config()["controller"], int(steps), list(record),
                         int(record_every), FORMAT], default=str).encode())
    for group in (sim.params, sim.snapshot()):
        for k in sorted(group):
            a = np.ascontiguousarray(group[k])
            h.update(k.encode() + str(a.dtype).encode() + str(a.shape).encode())
            h.update(a.tobytes())
    return h.hexdigest()[:32]


def memo_run(sim, run, steps, record, record_every, progress=None):
    """sim.run through the memo folder (see above); run(steps) is the real run of one piece."""
    k = int(record_every) if record else 1
    piece = max(k, int(MEMO_PIECE_SECONDS / sim.dt) // k * k)
    parts, done = [], 0
    while done < steps:
        n = min(piece, steps - done)
        key = _key(sim, n, record, record_every)
        path = os.path.join(_memo["dir"], key + ".npz")
        _memo["runs"] += 1
        got = None
        if os.path.exists(path):
            try:
                d, _ = read_npz(path, "memo piece")
                got = {k_[7:]: v for k_, v in d.items() if k_.startswith("series/")}
                sim.restore({k_[6:]: v for k_, v in d.items() if k_.startswith("state/")}, source=path)
                _memo["hits"] += 1
            except (SnapshotError, KeyError, FileNotFoundError):
                got = None
        if got is None:
            got = run(n)
            os.makedirs(_memo["dir"], exist_ok=True)
            buf = io.BytesIO()
            np.savez(buf, config=np.array("{}"), **{"series/" + k_: v for k_, v in got.items()},
                     **{"state/" + k_: v for k_, v in sim.snapshot().items()})
            files.write_atomic(path, buf.getvalue())
        _memo["used"].add(key)
        parts.append(got)
        done += n
        if progress is not None:
            progress(done, steps)
    if not parts:
        return run(0)
    return {k_: np.concatenate([p[k_] for p in parts]) for k_ in parts[0]}
