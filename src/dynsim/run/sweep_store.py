"""The store of a sweep (``sweep(store=...)``): a zarr group that holds its results chunk by
chunk with a SHA-256 digest of each, written after the chunk, and the sweep's
fingerprint; a chunk is reused only if it reads back to its digest, and a store of
another sweep is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings

import numpy as np

from ..core.errors import ModelError, StoreError, SweepWarning
from .sweep_plan import Plan

#: The store's layout. Version 2 keeps each member's status and message in arrays chunked
#: with the metrics and a digest per chunk; version 1 (a done flag per chunk, the notes in
#: one attribute) could not tell a lost chunk from a finished one, and is refused by name.
STORE_LAYOUT = 2


class _Store:
    """A zarr group holding a sweep's results, chunk by chunk, and its fingerprint.

    Per member: ``metric:<name>`` (float64), ``save:<name>`` (float64, member x time),
    ``status`` and ``message`` (strings), all cut into the sweep's chunks, so that a chunk of
    the sweep is one file of each array. Per chunk: ``digest``, the SHA-256 of the chunk's
    values, status and messages, its members and the sweep's fingerprint, written after
    them. A chunk is reused only if every array of it reads back and hashes to its digest;
    one whose file was lost (it would read as the fill value, NaN), truncated, overwritten
    or left half-written by a crash is computed again, with a SweepWarning that says so. A
    digest of zeros is a chunk not finished. The group's attributes hold the fingerprint
    and the layout; a group whose metadata cannot be read is reported as damaged
    (StoreError), never guessed at.
    """

    def __init__(self, path, plan: Plan, fingerprint: str):
        try:
            import zarr
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise ImportError("sweep(store=...) needs zarr: pip install 'dynsim[sweep]'") \
                from exc
        self.path = os.fspath(path)
        self.fingerprint = fingerprint
        self.damaged: list[str] = []
        if os.path.lexists(self.path) and not os.path.isdir(self.path):
            raise ModelError(f"sweep: the store {self.path} exists and is not a folder (a "
                             "store is a folder that zarr writes): give a new path")
        meta = os.path.join(self.path, "zarr.json")
        listed = set(os.listdir(self.path)) if os.path.isdir(self.path) else set()
        if listed and not os.path.exists(meta):
            if listed & {"digest", "done", "status"}:
                raise self._error("its group metadata (zarr.json) is missing")
            raise ModelError(f"sweep: {self.path} exists and is not a sweep's store (a "
                             "folder of other files): give a new path")
        self.fresh = fresh = not os.path.exists(meta)
        try:
            self.group = zarr.open_group(self.path, mode="a")
            attrs = dict(self.group.attrs)
        except Exception as exc:  # (JSONDecodeError, zarr's metadata errors, OSError, ...)
            if fresh:
                raise StoreError(f"sweep: the store {self.path} cannot be made: "
                                 f"{type(exc).__name__}: {exc}") from exc
            raise self._error("its group metadata (zarr.json) cannot be read", exc) from exc
        if not fresh and attrs.get("fingerprint") is None and not list(self.group.keys()):
            # (an empty group: another process running this sweep has just made it, or one
            # was stopped right after making it)
            self.fresh = fresh = True
        if not fresh and attrs.get("fingerprint") is None:
            raise ModelError(f"sweep: {self.path} exists and is not a sweep's store (it "
                             "has no sweep fingerprint; if it was one, its metadata is "
                             "damaged): remove it or give a new path")
        if not fresh and attrs.get("layout") != STORE_LAYOUT:
            raise ModelError(f"sweep: the store {self.path} was written by an earlier "
                             "dynsim, whose layout cannot verify its chunks: remove it (its "
                             "results are computed again) or give a new path")
        if not fresh and attrs["fingerprint"] != fingerprint:
            raise ModelError(
                f"sweep: the store {self.path} holds another sweep (another model, "
                "design, values, metric or option): remove it or give another store")
        if fresh:
            # (the attributes first: arrays missing below them are recreated, not refused)
            try:
                self.group.attrs.update({"fingerprint": fingerprint, "layout": STORE_LAYOUT})
            except OSError as exc:
                raise StoreError(f"sweep: the store {self.path} cannot be made: "
                                 f"{exc.strerror or exc}") from exc
        n, k, size = plan.n, len(plan.chunks), max(1, plan.chunk)
        self.specs = {f"metric:{m}": ((n,), "f8", (size,), np.nan) for m in plan.metrics}
        self.specs.update({f"save:{s}": ((n, plan.t_eval.size), "f8",
                                         (size, plan.t_eval.size), np.nan)
                           for s in plan.save})
        self.specs.update({"status": ((n,), str, (size,), ""),
                           "message": ((n,), str, (size,), ""),
                           "digest": ((k, 32), "u1", (1, 32), 0)})
        self.arrays = {name: self._array(name, *spec) for name, spec in self.specs.items()}
        self.digests = self._digests(k)

    def _error(self, what: str, exc: BaseException | None = None) -> StoreError:
        why = f" ({type(exc).__name__}: {exc})" if exc is not None else ""
        return StoreError(f"sweep: the store {self.path} is damaged: {what}{why}. Delete it "
                          "(rm -r) and run the sweep again: every member is computed anew")

    def _array(self, name, shape, dtype, chunks, fill):
        """The array ``name`` as the plan needs it. In a store that existed, one that is
        missing, unreadable or of another shape is damage: it is made anew (its chunks then
        fail their digests and are computed again, or, if only its metadata was lost, the
        chunk files left pass them)."""
        from zarr.errors import ContainsArrayError  # (zarr is optional: see __init__)
        try:
            arr = self.group[name]
            if arr.shape == shape and arr.chunks == chunks and (
                    arr.dtype.kind == "T" if dtype is str else arr.dtype == np.dtype(dtype)):
                return arr
            why, replace = (f"has shape {arr.shape}, chunks {arr.chunks}, type {arr.dtype}",
                            True)
        except KeyError:
            why, replace = "is missing", False
        except Exception as exc:  # (zarr raises JSONDecodeError, ValueError, ... by case)
            why, replace = f"cannot be read ({type(exc).__name__}: {exc})", True
        if not self.fresh:
            self.damaged.append(f"the array {name} {why}: made anew")
        try:
            return self.group.create_array(name, shape=shape, dtype=dtype, chunks=chunks,
                                           fill_value=fill, overwrite=replace)
        except ContainsArrayError:  # (made by another process running the same sweep)
            return self.group[name]
        except Exception as exc:
            if self.fresh:
                raise StoreError(f"sweep: the store {self.path} cannot be made (its array "
                                 f"{name}): {type(exc).__name__}: {exc}") from exc
            raise self._error(f"its array {name} cannot be made anew", exc) from exc

    def _digests(self, k: int) -> np.ndarray:
        """Each chunk's stored digest; zeros where none was written or it cannot be read."""
        arr = self.arrays["digest"]
        try:
            return np.asarray(arr[:], dtype=np.uint8)
        except Exception:  # (one damaged digest chunk: read them one by one)
            out = np.zeros((k, 32), dtype=np.uint8)
            for i in range(k):
                try:
                    out[i] = arr[i]
                except Exception as exc:
                    self.damaged.append(f"the digest of chunk {i} cannot be read "
                                        f"({type(exc).__name__})")
            return out

    def _value_keys(self) -> list[str]:
        return [key for key in self.specs if key.startswith(("metric:", "save:"))]

    def digest(self, k: int, lo: int, hi: int, out: dict) -> np.ndarray:
        """SHA-256 of chunk k's values (NaN in one bit pattern), status and messages, of its
        members lo..hi-1 and of the sweep's fingerprint."""
        h = hashlib.sha256(f"{self.fingerprint}:{k}:{lo}:{hi}".encode())
        for key in self._value_keys():
            v = np.asarray(out[key], dtype="<f8")
            h.update(key.encode())
            h.update(np.where(np.isnan(v), np.nan, v).astype("<f8").tobytes())
        h.update(json.dumps([[str(s) for s in out["status"]],
                             [str(m) for m in out["message"]]]).encode())
        return np.frombuffer(h.digest(), dtype=np.uint8)

    def write(self, k: int, lo: int, hi: int, out: dict) -> None:
        try:
            for key in self._value_keys():
                self.arrays[key][lo:hi] = out[key]
            for key in ("status", "message"):
                self.arrays[key][lo:hi] = np.asarray([str(s) for s in out[key]], dtype=object)
            digest = self.digest(k, lo, hi, out)
            self.arrays["digest"][k] = digest  # last: see the class
        except OSError as exc:
            raise StoreError(
                f"sweep: the store {self.path} could not be written (chunk {k}, members "
                f"{lo} to {hi - 1}): {exc.strerror or exc}. The chunks finished before it "
                "are stored: make room (or fix the folder) and run the same call again to "
                "resume") from exc
        self.digests[k] = digest

    def read(self, k: int, lo: int, hi: int) -> dict | None:
        """Chunk k as stored, if it is finished and its digest holds; else None (and the
        reason is kept for the warning)."""
        want = self.digests[k]
        if not want.any():
            return None
        where = f"chunk {k} (members {lo} to {hi - 1})"
        try:
            out = {key: np.asarray(self.arrays[key][lo:hi], dtype=float)
                   for key in self._value_keys()}
            for key in ("status", "message"):
                out[key] = np.asarray(self.arrays[key][lo:hi]).astype(object)
        except Exception as exc:  # (a truncated or overwritten file: zstd's RuntimeError)
            self.damaged.append(f"{where} cannot be read ({type(exc).__name__}: {exc})")
            return None
        if not np.array_equal(self.digest(k, lo, hi, out), want):
            self.damaged.append(f"{where} does not match the digest written with it (a "
                                "file lost or changed)")
            return None
        return out

    def saved(self, name: str, plan: Plan):
        """The stored trajectories of ``name`` (members x time) as a dask array read from
        the store when used, or None without dask: a sweep's saved points then need not
        fit in memory. Each chunk is read with its whole record and checked against the
        digest this sweep computed when it wrote or reused it; a chunk that no longer
        matches (the store removed, overwritten by another sweep, damaged) raises
        StoreError when read, never gives other numbers."""
        try:
            import dask
            import dask.array as da
        except ImportError:
            return None
        blocks = [da.from_delayed(dask.delayed(self._verified)(k, lo, hi, f"save:{name}"),
                                  shape=(hi - lo, plan.t_eval.size), dtype=float)
                  for k, (lo, hi) in enumerate(plan.chunks)]
        return da.concatenate(blocks, axis=0)

    def _verified(self, k: int, lo: int, hi: int, key: str) -> np.ndarray:
        out = self.read(k, lo, hi)
        if out is None:
            raise StoreError(
                f"sweep: the store {self.path} changed after the sweep: chunk {k} (members "
                f"{lo} to {hi - 1}) no longer matches what the sweep wrote "
                f"({self.damaged[-1] if self.damaged else 'it cannot be read'}). The saved "
                "trajectories of a sweep with a store are read from it when used: keep the "
                "store while its result is in use, or run the sweep again")
        return out[key]

    def warn_damage(self) -> None:
        if self.damaged:
            shown = "; ".join(self.damaged[:5])
            more = f"; and {len(self.damaged) - 5} more" if len(self.damaged) > 5 else ""
            warnings.warn(f"sweep: the store {self.path} was damaged: {shown}{more}. What did "
                          "not verify is computed again (nothing damaged is reused)",
                          SweepWarning, stacklevel=3)
