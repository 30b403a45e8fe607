"""History: append-only per-batch files, atomic writes, and loud handling of damaged runs."""

from __future__ import annotations

import json

import numpy as np
import pytest

from mjxcpg.search.history import Batch, History, HistoryError, checksum

META = {"algorithm": "ga", "options": {"population_size": 3}, "seed": 0, "dim": 2, "budget": 9}


def _batch(number: int, start: int, n: int = 3) -> Batch:
    rng = np.random.default_rng(number)
    return Batch(
        number=number,
        start=start,
        U=rng.random((n, 2)),
        fields={
            "reward": rng.normal(size=n),
            "params": rng.random((n, 2)),
            "fell": rng.random(n) > 0.5,
        },
        wall_time=0.5 + number,
        n_nonfinite=number,
        diagnostics={"kappa": np.asarray(1.0 + number), "lengthscale": np.ones(2)},
    )


def _filled(tmp_path, k=3) -> History:
    history = History.create(tmp_path / "run", META)
    for i in range(k):
        history.append(_batch(i, 3 * i))
    return history


def test_round_trip_concatenates_every_field_in_order(tmp_path):
    history = _filled(tmp_path)
    loaded = History.load(tmp_path / "run")
    assert loaded.n == 9 and len(loaded.batches) == 3
    assert loaded.meta["algorithm"] == "ga" and loaded.meta["dim"] == 2
    for name, a in history.arrays().items():
        np.testing.assert_array_equal(loaded[name], a)
    np.testing.assert_array_equal(loaded["batch"], np.repeat([0, 1, 2], 3))
    np.testing.assert_array_equal(loaded["index"], np.arange(9))
    assert loaded["fell"].dtype == bool
    assert [float(d["kappa"]) for d in loaded.diagnostics] == [1.0, 2.0, 3.0]
    assert [b.wall_time for b in loaded.batches] == [0.5, 1.5, 2.5]


def test_create_refuses_a_non_empty_directory(tmp_path):
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "notes.txt").write_text("precious")
    with pytest.raises(FileExistsError, match="not empty"):
        History.create(tmp_path / "run", META)


def test_writes_leave_no_temporary_files_and_leftovers_are_ignored(tmp_path):
    _filled(tmp_path)
    batches = tmp_path / "run" / "batches"
    assert sorted(p.name for p in batches.iterdir()) == [f"batch_00000{i}.npz" for i in range(3)]
    (batches / ".batch_000003.npz.tmp-123").write_bytes(b"half a batch")
    assert History.load(tmp_path / "run").n == 9


def test_a_truncated_trailing_batch_is_ignored_with_a_warning(tmp_path):
    _filled(tmp_path)
    last = tmp_path / "run" / "batches" / "batch_000002.npz"
    last.write_bytes(last.read_bytes()[:200])
    with pytest.warns(RuntimeWarning, match="ignoring unreadable trailing batch"):
        loaded = History.load(tmp_path / "run")
    assert loaded.n == 6 and len(loaded.batches) == 2


def test_a_corrupt_batch_before_the_last_is_an_error(tmp_path):
    _filled(tmp_path)
    middle = tmp_path / "run" / "batches" / "batch_000001.npz"
    data = bytearray(middle.read_bytes())
    data[100:140] = bytes(40)  # damage a member: the zip CRC check fails on read
    middle.write_bytes(bytes(data))
    with pytest.raises(HistoryError, match="batch_000001.npz before the last"):
        History.load(tmp_path / "run")


def test_a_gap_in_the_numbering_is_an_error(tmp_path):
    _filled(tmp_path)
    (tmp_path / "run" / "batches" / "batch_000001.npz").unlink()
    with pytest.raises(HistoryError, match=r"missing: \[1\]"):
        History.load(tmp_path / "run")


def test_append_rejects_out_of_order_or_misshaped_batches(tmp_path):
    history = _filled(tmp_path, k=1)
    with pytest.raises(ValueError, match="does not follow"):
        history.append(_batch(2, 3))
    bad = _batch(1, 3)
    with pytest.raises(ValueError, match="dim is 2"):
        history.append(Batch(1, 3, np.zeros((3, 5)), bad.fields, 0.0))
    assert History.load(tmp_path / "run").n == 3  # nothing half-written


def test_meta_is_plain_json(tmp_path):
    _filled(tmp_path)
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["format"] == "mjxcpg-history/2" and meta["options"] == {"population_size": 3}


def _rewrite(path, change):
    """Edit one member of a batch file, as a person with numpy would (checksum left as is)."""
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    change(arrays)
    np.savez(path, **arrays)
    return arrays


@pytest.mark.parametrize("which", [0, 2])  # before the last and the last: both are errors
def test_an_edited_reward_fails_the_checksum(tmp_path, which):
    _filled(tmp_path)
    path = tmp_path / "run" / "batches" / f"batch_00000{which}.npz"
    _rewrite(path, lambda a: a["field.reward"].__setitem__(0, 99.0))
    with pytest.raises(HistoryError, match=f"batch_00000{which}.npz: checksum mismatch"):
        History.load(tmp_path / "run")


def test_a_nan_written_into_a_file_fails_the_checksum(tmp_path):
    _filled(tmp_path)
    path = tmp_path / "run" / "batches" / "batch_000001.npz"
    _rewrite(path, lambda a: a["field.params"].__setitem__((0, 0), np.nan))
    with pytest.raises(HistoryError, match="checksum mismatch"):
        History.load(tmp_path / "run")


def test_reward_told_must_agree_with_reward_even_with_a_fresh_checksum(tmp_path):
    history = History.create(tmp_path / "run", META)
    b = _batch(0, 0)
    history.append(Batch(0, 0, b.U, {**b.fields, "reward_told": b.fields["reward"]}, 0.1))
    path = tmp_path / "run" / "batches" / "batch_000000.npz"

    def lie(a):
        a["field.reward_told"] = a["field.reward_told"] + 1.0
        a["checksum"] = np.asarray(checksum(a))

    _rewrite(path, lie)
    with pytest.raises(HistoryError, match="reward_told disagrees with reward"):
        History.load(tmp_path / "run")


def test_a_format_1_run_is_refused_by_name(tmp_path):
    _filled(tmp_path)
    meta = tmp_path / "run" / "meta.json"
    meta.write_text(json.dumps({**json.loads(meta.read_text()), "format": "mjxcpg-history/1"}))
    with pytest.raises(HistoryError, match="'mjxcpg-history/1', expected mjxcpg-history/2"):
        History.load(tmp_path / "run")
