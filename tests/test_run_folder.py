"""A run folder that no second writer, edit, crash or full disk can corrupt.

Each test is a probe a careless colleague (or a bad disk) would make; each must hold:
either the run goes on to the same table as an undisturbed run, saying what it repaired,
or it is refused with the reason. Runs here are in-process, on the smoke profile, with
parts of 10 cycles so that the parts and the journal's compaction are exercised.
"""

from __future__ import annotations

import errno
import json
import os

import numpy as np
import pandas as pd
import pytest

from fatigue_bench.campaign.inputs import apply_checked, load_checked
from fatigue_bench.campaign.session import new_run, resume_run
from fatigue_bench.campaign.state import HEAD
from fatigue_bench.control.layout import STATE
from fatigue_bench.plant.params import N_STATE
from fatigue_bench.plant.specimen import AgeingSpecimen
from fatigue_bench.profile.errors import InputError
from fatigue_bench.sim.simulated import SimulatedBench
from fatigue_bench.store import journal as J
from fatigue_bench.store import journal_records as JR

CYCLES = 25
#: the smoke profile's journal: the controller's state, the simulated plant's
#: the simulated bench's: the controller's state; the specimen's (its damage, a contact in
#: progress) and the plant's state
LAYOUT = J.JournalLayout(STATE.size, AgeingSpecimen.SNAPSHOT_SIZE + N_STATE, HEAD)


@pytest.fixture(autouse=True)
def small_parts(monkeypatch):
    rb = LAYOUT.record_bytes
    monkeypatch.setattr(JR, "PART_BYTES", 10 * rb)  # parts of 10 cycles


def _profile():
    return apply_checked(load_checked("smoke"), {"campaign.cycles": CYCLES}, "--set")


def run(path, stop_after=None):
    done = {"n": 0}

    def stop():
        return stop_after is not None and done["n"] >= stop_after

    def seen(p):
        done["n"] = p.done

    return new_run(_profile(), SimulatedBench, out=path).run(stop, seen)


def resume(path, cycles=None):
    session = resume_run(path, load_checked, lambda _p: SimulatedBench, cycles=cycles)
    return session.notes, session.run()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    mp.setattr(JR, "PART_BYTES", 10 * LAYOUT.record_bytes)
    path = tmp_path_factory.mktemp("ref") / "run"
    run(path)
    mp.undo()
    return pd.read_parquet(path / "cycles.parquet")


@pytest.fixture
def stopped(tmp_path):
    """A run interrupted after cycle 13: parts 1-10, the journal from cycle 10 on."""
    path = tmp_path / "run"
    out = run(path, stop_after=13)
    assert out.status == "interrupted" and out.completed == 13
    assert sorted(p.name for p in (path / "cycles.parts").iterdir()) == [
        "part-00000001-00000010.parquet"
    ]
    return path


def _same(path, reference):
    pd.testing.assert_frame_equal(
        pd.read_parquet(path / "cycles.parquet"), reference, check_exact=True
    )
    csv = pd.read_csv(path / "cycles.csv", engine="pyarrow")
    pd.testing.assert_frame_equal(csv, reference, check_exact=True)


def test_parts_and_compaction_keep_the_table_whole(stopped, reference):
    rb = LAYOUT.record_bytes
    assert (stopped / "journal.bin").stat().st_size == 4 * rb  # cycles 10..13 only
    notes, out = resume(stopped)
    assert notes == [] and out.status == "completed" and out.completed == CYCLES
    _same(stopped, reference)


# --- two writers ---------------------------------------------------------------------


def test_a_second_writer_is_refused_while_the_first_holds_the_folder(stopped):
    first = resume_run(stopped, load_checked, lambda _p: SimulatedBench)
    try:
        with pytest.raises(
            InputError, match=rf"being written by another process \(process {os.getpid()}"
        ):
            resume_run(stopped, load_checked, lambda _p: SimulatedBench)
        with pytest.raises(InputError, match="being written by another process"):
            new_run(_profile(), SimulatedBench, out=stopped)
    finally:
        first.run()  # and the first one goes on, alone


# --- edits ---------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("edit", "named"),
    [
        (("seed: 2000", "seed: 7"), "campaign.seed: 2000 -> 7"),
        (("plateau_n: 250.0", "plateau_n: 200.0"), "references.force.plateau_n: 250.0 -> 200.0"),
        (("enabled: false\n    gain", "enabled: true\n    gain"), "control.learning.enabled"),
    ],
    ids=["seed", "plateau", "learning"],
)
def test_an_edited_profile_is_refused_naming_what_changed(stopped, edit, named):
    prof = stopped / "profile.yaml"
    text = prof.read_text()
    assert edit[0] in text
    prof.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(InputError, match="was changed since the run started") as exc:
        resume_run(stopped, load_checked, lambda _p: SimulatedBench)
    assert named in str(exc.value)


def test_extending_the_cycles_is_the_change_a_resume_takes(stopped, reference):
    prof = stopped / "profile.yaml"
    prof.write_text(prof.read_text().replace(f"cycles: {CYCLES}", "cycles: 30"))
    _, out = resume(stopped)
    assert out.completed == 30 and out.planned == 30
    table = pd.read_parquet(stopped / "cycles.parquet")
    pd.testing.assert_frame_equal(table.head(CYCLES), reference, check_exact=True)


def test_another_version_or_journal_layout_is_refused(stopped):
    man = json.loads((stopped / "manifest.json").read_text())
    man["seal"]["tool_version"] = "0.0.1"
    (stopped / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(InputError, match="was started with fatigue-bench 0.0.1"):
        resume_run(stopped, load_checked, lambda _p: SimulatedBench)
    man["seal"]["tool_version"] = json.loads((stopped / "manifest.json").read_text())["seal"][
        "tool_version"
    ]
    from fatigue_bench import __version__

    man["seal"]["tool_version"] = __version__
    man["seal"]["journal"] = "journal/v0/other"
    (stopped / "manifest.json").write_text(json.dumps(man))
    with pytest.raises(InputError, match="another journal layout"):
        resume_run(stopped, load_checked, lambda _p: SimulatedBench)


# --- damaged journals ----------------------------------------------------------------


def _cut_csv(path, keep_bytes_of_last_line):
    data = (path / "cycles.csv").read_bytes()
    start = data.rstrip(b"\n").rfind(b"\n") + 1
    (path / "cycles.csv").write_bytes(data[: start + keep_bytes_of_last_line])


@pytest.mark.parametrize(
    ("damage", "note"),
    [
        (lambda p: _cut_csv(p, 40), "a line cut short"),
        (lambda p: _cut_csv(p, 4), "a line cut short"),  # a number cut short: '13.7' -> '13.'
        (lambda p: (p / "cycles.csv").unlink(), "cycles.csv was missing"),
        (lambda p: (p / "cycles.csv").write_text("cycle\n"), "rewritten"),
        (
            lambda p: (p / "journal.bin").write_bytes(
                (p / "journal.bin").read_bytes() + os.urandom(100)
            ),
            "going back to cycle 13",
        ),
        (lambda p: _garble_last_record(p), "going back to cycle 12"),
    ],
    ids=["half-line", "number-cut", "csv-deleted", "csv-emptied", "trailing-bytes", "bad-record"],
)
def test_a_damaged_tail_is_repaired_and_said(stopped, reference, damage, note):
    damage(stopped)
    notes, out = resume(stopped)
    assert any(note in n for n in notes), notes
    assert out.status == "completed" and out.completed == CYCLES
    _same(stopped, reference)
    man = json.loads((stopped / "manifest.json").read_text())
    assert man["sessions"][-1]["repairs"] == notes  # and the manifest keeps what was repaired


def _garble_last_record(path):
    data = bytearray((path / "journal.bin").read_bytes())
    data[-20:-10] = os.urandom(10)
    (path / "journal.bin").write_bytes(bytes(data))


def _nan_state(path):
    """A record whose checksum holds but whose state is NaN (written that way)."""
    lay = LAYOUT
    data = bytearray((path / "journal.bin").read_bytes())
    rec = data[-lay.record_bytes :]
    vals = np.frombuffer(bytes(rec[16:]), dtype="<f8").copy()
    vals[-1] = np.nan
    payload = vals.tobytes()
    import struct
    import zlib

    head = struct.pack("<4sIII", b"FBJ1", 13, zlib.crc32(payload), vals.size)
    data[-lay.record_bytes :] = head + payload
    (path / "journal.bin").write_bytes(bytes(data))


@pytest.mark.parametrize(
    ("damage", "message"),
    [
        (
            lambda p: (p / "journal.bin").write_bytes(os.urandom(5000)),
            "holds no record that verifies",
        ),
        (lambda p: (p / "journal.bin").unlink(), "holds no record that verifies"),
        (_nan_state, "is not finite"),
        (
            lambda p: (p / "cycles.parts" / "part-00000001-00000010.parquet").unlink(),
            "are missing",
        ),
    ],
    ids=["random-journal", "journal-deleted", "nan-state", "part-deleted"],
)
def test_what_cannot_be_repaired_is_refused(stopped, damage, message):
    csv_before = (stopped / "cycles.csv").read_bytes()
    damage(stopped)
    with pytest.raises(InputError, match=message):
        resume_run(stopped, load_checked, lambda _p: SimulatedBench)
    assert (stopped / "cycles.csv").read_bytes() == csv_before  # nothing rerun, nothing dropped


# --- the last moments ----------------------------------------------------------------


def test_a_run_killed_after_its_last_cycle_is_finished_by_resume(tmp_path, reference):
    path = tmp_path / "run"
    run(path)
    for name in ("cycles.parquet", "summary.json"):
        (path / name).unlink()
    man = json.loads((path / "manifest.json").read_text())
    man["status"] = "running"
    (path / "manifest.json").write_text(json.dumps(man))
    notes, out = resume(path)
    assert out.status == "completed" and out.completed == CYCLES
    _same(path, reference)
    assert json.loads((path / "summary.json").read_text())["completed_cycles"] == CYCLES
    # once finished, it is complete
    with pytest.raises(InputError, match="already complete"):
        resume_run(path, load_checked, lambda _p: SimulatedBench)


def _full_disk_at(monkeypatch, cls, method, after):
    real = getattr(cls, method)
    calls = {"n": 0}

    def failing(self, *args, **kw):
        calls["n"] += 1
        if calls["n"] > after:
            raise OSError(errno.ENOSPC, "No space left on device", str(self.path))
        return real(self, *args, **kw)

    monkeypatch.setattr(cls, method, failing)
    return lambda: monkeypatch.setattr(cls, method, real)


def test_a_full_disk_while_journalling_aborts_resumably(tmp_path, reference, monkeypatch):
    path = tmp_path / "run"
    undo = _full_disk_at(monkeypatch, J.Journal, "append", after=7)
    out = run(path)
    assert out.status == "aborted" and out.completed == 7
    assert "the disk is full" in out.reason and "resume" in out.reason
    undo()
    _, out = resume(path)
    assert out.status == "completed"
    _same(path, reference)


def test_a_full_disk_at_the_final_write_is_finished_by_resume(tmp_path, reference, monkeypatch):
    from fatigue_bench.campaign.finish import FinishError

    path = tmp_path / "run"
    undo = _full_disk_at(monkeypatch, J.Journal, "write_table", after=0)
    with pytest.raises(FinishError, match="--resume"):
        run(path)
    undo()
    _, out = resume(path)
    assert out.status == "completed" and out.completed == CYCLES
    _same(path, reference)


# --- writes outside the folder -------------------------------------------------------


@pytest.mark.parametrize("name", ["cycles.csv", "journal.bin", "summary.json", "traces"])
def test_a_link_in_the_folder_is_never_written_through(stopped, tmp_path, name):
    outside = tmp_path / "outside"
    outside.write_text("precious\n") if name != "traces" else outside.mkdir()
    target = stopped / name
    if target.is_dir():
        import shutil

        shutil.rmtree(target)
    else:
        target.unlink(missing_ok=True)
    target.symlink_to(outside)
    with pytest.raises(InputError, match="is a symbolic link"):
        resume_run(stopped, load_checked, lambda _p: SimulatedBench).run()
    if name != "traces":
        assert outside.read_text() == "precious\n"
    else:
        assert not any(outside.iterdir())


@pytest.mark.parametrize(
    "name",
    [
        "cycles.csv",
        "journal.bin",
        "manifest.json",
        "summary.json",
        "cycles.parquet",
        "run.lock",
    ],  # fmt: skip
)
def test_a_hard_link_in_the_folder_is_never_written_through(stopped, tmp_path, name):
    """The files of an interrupted run replaced by hard links to files outside it: the
    resume is refused, naming the file, and the outside file is unchanged."""
    target = stopped / name
    outside = tmp_path / "outside"
    outside.write_bytes(target.read_bytes() if target.exists() else b"precious\n")
    before = outside.read_bytes()
    target.unlink(missing_ok=True)
    os.link(outside, target)
    with pytest.raises(InputError, match="is a hard link") as err:
        resume_run(stopped, load_checked, lambda _p: SimulatedBench).run()
    assert name in str(err.value)
    assert outside.read_bytes() == before


def test_without_the_csv_mirror_nothing_is_lost(tmp_path, reference):
    prof = apply_checked(_profile(), {"outputs.csv": False}, "--set")
    path = tmp_path / "run"
    new_run(prof, SimulatedBench, out=path).run(lambda: False)
    assert not (path / "cycles.csv").exists()
    pd.testing.assert_frame_equal(
        pd.read_parquet(path / "cycles.parquet"), reference, check_exact=True
    )


# --- the runner owns the campaign, whatever the bench ---------------------------------


def test_a_plug_in_bench_gets_the_same_judging_failure_detection_and_learning(tmp_path):
    """A minimal backend written for the test: the runner measures its records, sees the
    specimen's measured stiffness collapse, ends the test there, and learns from its
    feedback, exactly as for the simulated bench."""
    from .support.fake_bench import FEEDBACK_V, FakeBench

    prof = apply_checked(
        load_checked("specimen"),
        {
            "campaign.cycles": 12,
            "control.learning.enabled": True,
            "bench.structure.damage.failure_stiffness_ratio": 0.5,
        },
        "--set",
    )
    bench = FakeBench(prof, k0_n_m=2.0e5, loss=0.1)  # 10 % stiffness lost a cycle
    out = new_run(prof, lambda _p: bench, "fake", tmp_path / "run").run()
    # 0.9^(n-1) < 0.5 first at n = 8: measured, not told
    assert out.summary.end.how == "specimen-failure" and out.summary.end.cycle == 8
    table = pd.read_parquet(tmp_path / "run" / "cycles.parquet")
    np.testing.assert_allclose(table.stiffness_n_mm, 200.0 * 0.9 ** np.arange(8), rtol=1e-6)
    assert table.jitter_p50_us.eq(1.0).all() and table.damage.isna().all()  # the bench's own
    assert bench.u_ff_seen[0] == 0.0 and bench.u_ff_seen[1] > 0.4 * FEEDBACK_V  # learnt
    assert bench.cycles_run == list(range(1, 9))


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_a_run_folders_files_follow_the_umask(tmp_path, umask, mode):
    """A colleague's watch and a CI job read the folder: its files get the mode any new file
    gets under the umask (mkstemp alone would give 0600 whatever the umask)."""
    old = os.umask(umask)
    try:
        path = tmp_path / "run"
        out = new_run(apply_checked(load_checked("smoke"), {"campaign.cycles": 2}, "--set"),
                      SimulatedBench, out=path).run(lambda: False, lambda p: None)  # fmt: skip
    finally:
        os.umask(old)
    assert out.completed == 2
    files = [p for p in path.rglob("*") if p.is_file() and p.name != "run.lock"]
    assert {"manifest.json", "cycles.csv", "cycles.parquet", "profile.yaml"} <= {
        p.name for p in files
    }
    wrong = {str(p.relative_to(path)): oct(p.stat().st_mode & 0o777) for p in files
             if p.stat().st_mode & 0o777 != mode}  # fmt: skip
    assert not wrong, wrong


def test_a_refused_resume_of_a_finished_run_leaves_its_folder_as_it_was(tmp_path):
    path = tmp_path / "run"
    new_run(apply_checked(load_checked("smoke"), {"campaign.cycles": 2}, "--set"),
            SimulatedBench, out=path).run(lambda: False, lambda p: None)  # fmt: skip
    before = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in path.iterdir()
              if p.is_file()}  # fmt: skip
    with pytest.raises(InputError, match="already complete"):
        resume(path)
    after = {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in path.iterdir()
             if p.is_file()}  # fmt: skip
    assert after["run.lock"][0] == before["run.lock"][0]  # who wrote it last, still
    changed = [n for n in before if n != "run.lock" and after.get(n) != before[n]]
    assert not changed, changed
