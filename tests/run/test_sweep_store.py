"""The sweep store (run/sweep_store.py, _Store) never hands back what it cannot verify: a chunk
whose file was lost, truncated or overwritten, or whose status or messages were lost, is
computed again (the result equals an uninterrupted sweep, failures and NaN included); a
store whose group metadata is damaged, or a path that is not a folder, is refused by name."""

from __future__ import annotations

import json
import os
import shutil
import warnings

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import dynsim as ds
from dynsim.core.errors import ModelError, StoreError

pytest.importorskip("xarray")
pytest.importorskip("zarr")
M = ds.metrics

#: x' = -a x: x(1) = exp(-a). a = -1000 makes x grow as exp(1000 t) past any bound before
#: t = 1, so that member fails (NaN with a status and message): the store must keep that.
A = [0.5, 0.75, -1000.0, 1.25, 1.5, 1.75, -1000.0, 2.0]
CHUNK = 2


@pytest.fixture(scope="module")
def decay():
    x = sp.Symbol("x", real=True)
    a = ds.parameters("a", real=True)
    return ds.StateSpace([-a * x], [x]), x, a


def _kw(decay, store):
    ss, x, a = decay
    return dict(params={a: A}, x0={x: 1.0}, t_end=1.0, rtol=1e-10, atol=1e-12,
                metrics=[M.final("x"), M.peak("x")], save=["x"], t_eval=[0.0, 0.5, 1.0],
                chunk=CHUNK, store=store, progress=False)


def _run(decay, store, **over):
    """The sweep, with the members' own failure warning silenced; the store's warnings are
    returned."""
    ss = decay[0]
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        res = ds.sweep(ss, **{**_kw(decay, store), **over})
    store_warnings = [str(w.message) for w in seen if "the store" in str(w.message)]
    return res, store_warnings


@pytest.fixture(scope="module")
def reference(decay, tmp_path_factory):
    """An uninterrupted sweep into a store (copied for each fault) and its result."""
    store = tmp_path_factory.mktemp("ref") / "ref.zarr"
    res, notes = _run(decay, store)
    assert notes == []
    return store, res


def _same(res, ref):
    for v in ("final_x", "peak_x", "x"):
        np.testing.assert_array_equal(res[v].values, ref[v].values)  # (NaN where NaN)
    assert list(res.status.values) == list(ref.status.values)
    assert list(res.message.values) == list(ref.message.values)


def test_the_reference_is_the_closed_form_and_names_its_failures(reference):
    """x(1) = exp(-a) to 1e-8 for the members that run; the two with a = -1000 fail with a
    status and a message, never a silent NaN."""
    _, ref = reference
    a = np.array(A)
    ok = a > 0
    np.testing.assert_allclose(ref.final_x.values[ok], np.exp(-a[ok]), rtol=1e-8)
    assert np.isnan(ref.final_x.values[~ok]).all()
    assert all(s != "ok" for s in ref.status.values[~ok])
    assert all(m for m in ref.message.values[~ok])
    assert list(ref.status.values[ok]) == ["ok"] * int(ok.sum())


def _chunk_file(store, array, k):
    rest = ["0"] if array == "save:x" else []
    return os.path.join(store, array, "c", str(k), *rest)


FAULTS = ("delete", "random bytes", "truncate", "empty", "another chunk's file")
ARRAYS = ("metric:final_x", "metric:peak_x", "save:x", "status", "message")


def _damage(path, fault, rng, other=None):
    if fault == "another chunk's file" and other and os.path.exists(other):
        shutil.copyfile(other, path)  # (valid zstd, valid values: the wrong members' ones)
        return
    if not os.path.exists(path):  # (zarr writes no file for a chunk of fill values, such
        with open(path, "wb") as f:  # as the messages of a chunk without failures): one
            f.write(rng.bytes(24))   # appearing there is the damage
        return
    if fault == "delete":
        os.remove(path)
        return
    data = open(path, "rb").read()
    with open(path, "wb") as f:
        if fault == "random bytes":
            f.write(rng.bytes(max(len(data), 16)))
        elif fault == "truncate":
            f.write(data[: max(1, len(data) // 3)])
        # "empty": nothing


@settings(max_examples=12, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(k=st.integers(0, len(A) // CHUNK - 1), array=st.sampled_from(ARRAYS),
       fault=st.sampled_from(FAULTS), seed=st.integers(0, 2**16))
def test_a_damaged_chunk_is_computed_again_never_trusted(decay, reference, tmp_path, k, array,
                                                         fault, seed):
    """Whichever chunk of whichever array (a metric, a saved trajectory, the status or the
    messages) is deleted, overwritten, truncated, emptied or replaced by another chunk's
    file (readable, and wrong), the same call again equals the
    uninterrupted sweep entry by entry (a failed member stays failed, with its message) and
    a warning names the store and the chunk recomputed."""
    ref_store, ref = reference
    store = tmp_path / f"s{k}{array}{fault}{seed}.zarr".replace(":", "_").replace(" ", "_")
    shutil.copytree(ref_store, store)
    path = _chunk_file(store, array, k)
    before = open(path, "rb").read() if os.path.exists(path) else None
    _damage(path, fault, np.random.default_rng(seed),
            _chunk_file(store, array, (k + 1) % (len(A) // CHUNK)))
    after = open(path, "rb").read() if os.path.exists(path) else None
    res, notes = _run(decay, store)
    _same(res, ref)
    if after == before:  # (another chunk's file with the same bytes, all "ok": no damage)
        assert res.attrs["chunks_computed"] == 0 and notes == []
        return
    assert res.attrs["chunks_reused"] == len(A) // CHUNK - 1
    assert res.attrs["chunks_computed"] == 1
    assert len(notes) == 1 and str(store) in notes[0] and f"chunk {k} " in notes[0]
    again, notes = _run(decay, store)  # the recomputed chunk was stored, and verifies
    _same(again, ref)
    assert again.attrs["chunks_computed"] == 0 and notes == []


def test_a_lost_metric_chunk_is_recomputed_not_read_as_nan(decay, tmp_path):
    """The review's reproducer (R_FS_deleted_chunk.py): 8 members in chunks of 2, the chunk
    file of members 2 and 3 removed. Before, they came back NaN with status ok."""
    ss, x, a = decay
    store = tmp_path / "lost_chunk.zarr"
    kw = dict(params={a: list(np.linspace(0.5, 2.0, 8))}, x0={x: 1.0}, t_end=1.0,
              metrics=[M.final("x")], quiet=True, chunk=2, store=store, rtol=1e-10,
              atol=1e-12)
    first = ds.sweep(ss, **kw)
    os.remove(store / "metric:final_x" / "c" / "1")
    with pytest.warns(ds.SweepWarning, match=r"chunk 1 \(members 2 to 3\) does not match"):
        resumed = ds.sweep(ss, **kw)
    np.testing.assert_array_equal(resumed.final_x.values, first.final_x.values)
    np.testing.assert_allclose(resumed.final_x.values, np.exp(-np.linspace(0.5, 2.0, 8)),
                               rtol=1e-8)
    assert list(resumed.status.values) == ["ok"] * 8
    assert resumed.attrs["chunks_reused"] == 3


def test_failed_members_keep_their_status_when_the_group_attributes_are_emptied(
        decay, reference, tmp_path):
    """The members' status no longer lives in one group attribute: emptying every attribute
    but the fingerprint and layout changes nothing; the failed members stay failed."""
    ref_store, ref = reference
    store = tmp_path / "attrs.zarr"
    shutil.copytree(ref_store, store)
    meta = json.loads((store / "zarr.json").read_text())
    meta["attributes"] = {k: meta["attributes"][k] for k in ("fingerprint", "layout")}
    (store / "zarr.json").write_text(json.dumps(meta))
    res, notes = _run(decay, store)
    _same(res, ref)
    assert res.attrs["chunks_reused"] == len(A) // CHUNK and notes == []
    assert res.attrs["failed_members"] == 2


def test_a_damaged_digest_recomputes_its_chunk(decay, reference, tmp_path):
    """The digest (the chunk's done mark) overwritten: that chunk is computed again."""
    ref_store, ref = reference
    store = tmp_path / "digest.zarr"
    shutil.copytree(ref_store, store)
    (store / "digest" / "c" / "2" / "0").write_bytes(b"\x00garbage-not-zstd")
    res, notes = _run(decay, store)
    _same(res, ref)
    assert res.attrs["chunks_computed"] == 1 and "digest of chunk 2" in notes[0]
    shutil.rmtree(store / "digest" / "c")  # every digest lost: everything is computed again
    res, notes = _run(decay, store)
    _same(res, ref)
    assert res.attrs["chunks_computed"] == len(A) // CHUNK


@pytest.mark.parametrize("damage", ["truncated", "emptied", "deleted", "not json"])
def test_damaged_group_metadata_is_a_clear_error_naming_the_store(decay, reference, tmp_path,
                                                                  damage):
    """The group's zarr.json truncated, emptied, removed or replaced: a StoreError naming the
    store, saying it is damaged and can be deleted (not a JSONDecodeError from zarr)."""
    ref_store, _ = reference
    store = tmp_path / "group.zarr"
    shutil.copytree(ref_store, store)
    meta = store / "zarr.json"
    if damage == "truncated":
        meta.write_text(meta.read_text()[: len(meta.read_text()) // 2])
    elif damage == "emptied":
        meta.write_text("")
    elif damage == "deleted":
        meta.unlink()
    else:
        meta.write_bytes(b"\x89PNG\r\n")
    with pytest.raises(ds.StoreError, match=rf"the store {store} is damaged.*Delete it"):
        ds.sweep(decay[0], **_kw(decay, store))
    assert ds.StoreError is StoreError and not issubclass(StoreError, ModelError)


@pytest.mark.parametrize("damage", ["deleted", "truncated"])
def test_a_damaged_array_metadata_is_made_anew_and_its_chunks_verified(decay, reference,
                                                                       tmp_path, damage):
    """A metric array's zarr.json removed (the review's S18, a KeyError before) or cut in
    half: the array is made anew and the result equals the uninterrupted sweep."""
    ref_store, ref = reference
    store = tmp_path / "array.zarr"
    shutil.copytree(ref_store, store)
    meta = store / "metric:final_x" / "zarr.json"
    if damage == "deleted":
        meta.unlink()
    else:
        meta.write_text(meta.read_text()[:40])
    res, notes = _run(decay, store)
    _same(res, ref)
    assert "metric:final_x" in notes[0]
    again, notes = _run(decay, store)
    _same(again, ref)
    assert again.attrs["chunks_computed"] == 0 and notes == []


def test_a_store_path_that_is_a_file_or_a_foreign_folder_is_refused(decay, tmp_path):
    """SW17: an existing regular file as the store; and a folder of other files."""
    afile = tmp_path / "afile"
    afile.write_text("hello")
    with pytest.raises(ModelError, match=rf"the store {afile} exists and is not a folder"):
        ds.sweep(decay[0], **_kw(decay, afile))
    assert afile.read_text() == "hello"
    folder = tmp_path / "photos"
    folder.mkdir()
    (folder / "a.jpg").write_bytes(b"x")
    with pytest.raises(ModelError, match="exists and is not a sweep's store"):
        ds.sweep(decay[0], **_kw(decay, folder))
    assert os.listdir(folder) == ["a.jpg"]


def test_a_store_of_the_earlier_layout_is_refused_by_name(decay, reference, tmp_path):
    """A store whose chunks carry no digest (the earlier done flags) cannot be verified."""
    ref_store, _ = reference
    store = tmp_path / "old.zarr"
    shutil.copytree(ref_store, store)
    meta = json.loads((store / "zarr.json").read_text())
    del meta["attributes"]["layout"]
    (store / "zarr.json").write_text(json.dumps(meta))
    with pytest.raises(ModelError, match="written by an earlier dynsim"):
        ds.sweep(decay[0], **_kw(decay, store))


def test_a_failed_write_names_the_store_and_the_rerun_resumes(decay, reference, tmp_path,
                                                              monkeypatch):
    """A full disk (ENOSPC) on the third chunk: a StoreError naming the store and the chunk;
    the same call, with room again, resumes and equals the uninterrupted sweep."""
    import zarr
    _, ref = reference
    store = tmp_path / "full.zarr"
    real = zarr.Array.__setitem__
    writes = []

    def full_disk(self, key, value):
        if self.name.endswith("digest"):
            writes.append(key)
            if len(writes) == 3:
                raise OSError(28, "No space left on device")
        return real(self, key, value)

    monkeypatch.setattr(zarr.Array, "__setitem__", full_disk)
    with pytest.raises(StoreError, match=rf"the store {store} could not be written \(chunk "
                                         r"2, members 4 to 5\): No space left on device"):
        _run(decay, store)
    monkeypatch.setattr(zarr.Array, "__setitem__", real)
    res, notes = _run(decay, store)
    _same(res, ref)
    assert res.attrs["chunks_reused"] == 2 and notes == []


def test_saved_trajectories_stay_in_the_store_and_read_back_as_computed(decay, tmp_path):
    """With a store (and dask), the saved trajectories are not kept in this process: the
    result reads them from the store when used (a dask array), and they equal those of the
    same sweep without a store, on a grid of two axes too (member axis reshaped)."""
    da = pytest.importorskip("dask.array")
    ss, x, a = decay
    b = ds.parameters("b", real=True)
    model = ds.StateSpace([-a * x + b], [x])
    kw = dict(params={a: [0.5, 1.0, 2.0], b: [0.0, 0.25]}, x0={x: 1.0}, t_end=1.0,
              rtol=1e-10, atol=1e-12, metrics=[M.final("x")], save=["x"],
              t_eval=np.linspace(0, 1, 5), chunk=2, progress=False)
    plain = ds.sweep(model, **kw)
    stored = ds.sweep(model, **kw, store=tmp_path / "s.zarr")
    assert isinstance(stored["x"].data, da.Array)
    assert not isinstance(plain["x"].data, da.Array)
    assert stored["x"].dims == plain["x"].dims == ("a", "b", "time")
    np.testing.assert_array_equal(stored["x"].values, plain["x"].values)
    # x(1) = e^-a + b/a (1 - e^-a): the saved end equals the closed form and the metric
    av, bv = np.meshgrid([0.5, 1.0, 2.0], [0.0, 0.25], indexing="ij")
    exact = np.exp(-av) + bv / av * (1 - np.exp(-av))
    np.testing.assert_allclose(stored["x"].values[..., -1], exact, rtol=1e-8)
    np.testing.assert_array_equal(stored["final_x"].values, plain["final_x"].values)
    again = ds.sweep(model, **kw, store=tmp_path / "s.zarr")  # resumed: all reused
    assert again.attrs["chunks_reused"] == again.attrs["chunks_computed"] + 3
    np.testing.assert_array_equal(again["x"].values, plain["x"].values)


def test_saved_trajectories_read_after_their_store_changed_raise_never_mislead(decay,
                                                                                tmp_path):
    """The lazily read trajectories are checked against the digests the sweep computed:
    after the store is removed, or replaced by another sweep's, reading them raises a
    StoreError naming the store; the metrics (held in memory) stay the sweep's own."""
    pytest.importorskip("dask.array")
    ss, x, a = decay
    kw = dict(x0={x: 1.0}, t_end=1.0, rtol=1e-10, atol=1e-12, metrics=[M.final("x")],
              save=["x"], t_eval=[0.0, 0.5, 1.0], chunk=2, progress=False)
    store = tmp_path / "s.zarr"
    first = ds.sweep(ss, params={a: [0.5, 1.0, 2.0, 3.0]}, store=store, **kw)
    np.testing.assert_allclose(first["x"].values[:, -1], np.exp(-np.array([0.5, 1, 2, 3])),
                               rtol=1e-8)  # read while the store holds it
    shutil.rmtree(store)
    with pytest.raises(StoreError, match="changed after the sweep"):
        np.asarray(first["x"])
    ds.sweep(ss, params={a: [5.0, 6.0, 7.0, 8.0]}, store=store, **kw)  # another sweep there
    with pytest.raises(StoreError, match="changed after the sweep"):
        np.asarray(first["x"])
    np.testing.assert_allclose(first["final_x"].values, np.exp(-np.array([0.5, 1, 2, 3])),
                               rtol=1e-8)
