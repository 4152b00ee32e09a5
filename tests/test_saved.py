"""Saved progress (`hexjax.files.saved`, `hexjax.jobs.sweep.run_chunks`): a checkpoint or chunk is
used only if it is exactly what this run saved. By property: truncated at any byte, a byte
flipped anywhere, an array dropped, the loader gives back the identical arrays or raises
`SavedFileError`, never another error; a foreign or damaged chunk is computed again and said
so. A manifest that is damaged reads as none."""

import io
import json
import zipfile

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numpy.testing import assert_array_equal

from hexjax.errors import InputError
from hexjax.files import saved
from hexjax.files.runs import read_manifest, run_directory
from hexjax.jobs import sweep

ARRAYS = {
    ".swarm.x": np.arange(12.0).reshape(3, 4),
    "status": np.array(["ok", "unreachable: leg 3"]),
    "diverged": np.array([True, False]),
    "seed": np.array(7),
}
MARK = saved.fingerprint("plan", None, seed=7, n_particles=8)
FUZZ = settings(
    max_examples=200, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


def _assert_identical(loaded: dict, expected: dict) -> None:
    assert set(loaded) == set(expected), "the same arrays"
    for name, array in expected.items():
        assert loaded[name].dtype == array.dtype, name
        assert_array_equal(loaded[name], array, err_msg=name)


@pytest.fixture
def good(tmp_path):
    path = tmp_path / "checkpoint.npz"
    saved.save(path, ARRAYS, MARK)
    return path, path.read_bytes()


def test_a_saved_file_loads_as_it_was_saved(good):
    path, _ = good
    _assert_identical(saved.load(path, MARK), ARRAYS)
    assert not path.with_suffix(".partial.npz").exists(), "written atomically"


def _loads_or_refuses(path) -> None:
    try:
        loaded = saved.load(path, MARK)
    except saved.SavedFileError as err:
        assert str(path) in str(err), "the message names the file"
        return
    _assert_identical(loaded, ARRAYS)


@FUZZ
@given(fraction=st.floats(0, 1, exclude_max=True))
def test_a_truncated_file_is_refused(good, fraction):
    path, data = good
    path.write_bytes(data[: int(fraction * len(data))])
    with pytest.raises(saved.SavedFileError, match="damaged or incomplete"):
        saved.load(path, MARK)


@FUZZ
@given(where=st.floats(0, 1, exclude_max=True), mask=st.integers(1, 255))
def test_a_flipped_byte_gives_the_same_arrays_or_is_refused(good, where, mask):
    path, data = good
    flipped = bytearray(data)
    flipped[int(where * len(data))] ^= mask
    path.write_bytes(bytes(flipped))
    _loads_or_refuses(path)


@pytest.mark.parametrize("dropped", [*ARRAYS, "__saved__"])
def test_a_file_without_one_of_its_arrays_is_refused(good, dropped):
    path, _ = good
    with zipfile.ZipFile(path) as source:
        members = {name: source.read(name) for name in source.namelist()}
    with zipfile.ZipFile(path, "w") as target:
        for name, content in members.items():
            if name != f"{dropped}.npy":
                target.writestr(name, content)
    with pytest.raises(saved.SavedFileError, match="incomplete|not a file hexjax saved"):
        saved.load(path, MARK)


def _npy() -> bytes:
    buffer = io.BytesIO()
    np.save(buffer, np.arange(3))
    return buffer.getvalue()


@pytest.mark.parametrize(
    "content",
    [b"", _npy(), b"not numpy", None],
    ids=["empty", "an .npy, not a zip", "text", "no fingerprint: an older hexjax's"],
)
def test_an_empty_file_or_another_format_is_refused(tmp_path, content):
    path = tmp_path / "checkpoint.npz"
    if content is None:
        np.savez(path, **ARRAYS)
    else:
        path.write_bytes(content)
    with pytest.raises(saved.SavedFileError, match="checkpoint.npz"):
        saved.load(path, MARK)


def test_another_runs_file_is_refused_naming_what_differs(good):
    path, _ = good
    mine = saved.fingerprint("plan", None, seed=7, n_particles=40)
    with pytest.raises(saved.ForeignFileError, match="n_particles: 8 there, 40 here"):
        saved.load(path, mine)


def _rows(indices):
    return {"value": indices * 10.0, "label": np.array([f"cell {i}" for i in indices])}


def _chunks(out, fingerprint, computed, notices):
    def compute(indices):
        computed.append(indices.tolist())
        return _rows(indices)

    return sweep.run_chunks(out, 5, 2, compute, fingerprint, notice=notices.append)


def test_a_chunk_of_another_sweep_or_a_damaged_one_is_computed_again(tmp_path):
    """The issue's case: a sweep interrupted after a chunk, then another sweep in its folder.
    Its chunk 0 (other values) must not become a row of the new sweep."""
    other = saved.fingerprint("sweep gains", None, definition={"params": ["kp_rate=1:2:5"]})
    mine = saved.fingerprint("sweep gains", None, definition={"params": ["kd_rate=1:2:5"]})
    (tmp_path / "chunks").mkdir()
    saved.save(tmp_path / "chunks" / "00000.npz", {"value": np.array([7.0, 7.0])}, other)
    computed, notices = [], []
    (tmp_path / "chunks" / "00001.npz").write_bytes(b"PK\x03\x04 cut short")
    rows = _chunks(tmp_path, mine, computed, notices)
    assert_array_equal(rows["value"], np.arange(5) * 10.0, "every row this sweep's")
    assert computed == [[0, 1], [2, 3], [4]], "the foreign and the damaged chunk computed"
    assert (
        'definition.params: ["kp_rate=1:2:5"] there' in notices[0] and "chunk 0 again" in notices[0]
    )
    assert "damaged or incomplete" in notices[1] and "chunk 1 again" in notices[1]

    computed.clear()
    notices.clear()
    again = _chunks(tmp_path, mine, computed, notices)
    assert computed == [] and notices == [], "its own chunks are used"
    _assert_identical(again, rows)
    computed.clear()
    _chunks(tmp_path, mine | {"definition": {"chunk": 3}}, computed, notices)
    assert computed == [[0, 1], [2, 3], [4]], "another layout's chunks are not used"


_MANIFEST = {"command": ["hexjax", "plan"], "verb": "plan", "seed": 3, "status": "interrupted"}


@FUZZ
@given(
    cut=st.floats(0, 1),
    where=st.floats(0, 1, exclude_max=True),
    mask=st.integers(0, 255),
    dropped=st.sampled_from([None, *_MANIFEST]),
)
def test_a_damaged_manifest_reads_as_none_or_with_its_fields_well_typed(
    tmp_path, cut, where, mask, dropped
):
    text = bytearray(json.dumps({k: v for k, v in _MANIFEST.items() if k != dropped}).encode())
    text[int(where * len(text))] ^= mask
    (tmp_path / "manifest.json").write_bytes(bytes(text[: max(1, int(cut * len(text)))]))
    manifest = read_manifest(tmp_path)
    if manifest is not None:
        assert isinstance(manifest.get("command", []), list)
        assert all(isinstance(word, str) for word in manifest.get("command", []))
        assert isinstance(manifest.get("verb", ""), str)
        assert isinstance(manifest.get("status", ""), str)
        assert isinstance(manifest.get("seed"), (int, type(None)))


def test_a_manifest_with_a_field_of_the_wrong_type_reads_as_none(tmp_path):
    for bad in [{"seed": "3"}, {"command": "hexjax plan"}, {"command": [1]}, {"verb": None}]:
        (tmp_path / "manifest.json").write_text(json.dumps(_MANIFEST | bad))
        assert read_manifest(tmp_path) is None, bad
    with pytest.raises(InputError, match="manifest.json is damaged .*pass --force"):
        with run_directory("plan", tmp_path, None, argv=["hexjax"], resume=True):
            pass
