"""Outputs the system refuses: a read-only folder, a full disk, a path under a regular file, an
existing folder. Every command that writes says so in one line naming the path, with exit 2 and
no traceback, before it starts its work; a log cut by a full disk mid-trial stays readable."""

from __future__ import annotations

import errno
from pathlib import Path

import pytest

from harps.analysis.session_log import load_session
from harps.cli.arguments import EXIT_USAGE
from harps.cli.main import main
from harps.core.mission import recording
from tests.support.paths import REPOSITORY
from tests.support.session_logs import write_trial

QUICK = ["--sims", "30", "--particles", "300"]
READ_ONLY = Path("/sys/harps-test")
"""Creating anything under /sys is refused even to root, so this stands for a read-only folder."""


def _read_only_available() -> bool:
    """Whether /sys exists and refuses a new folder with "permission denied", as it does to root."""
    try:
        (Path("/sys") / "harps-probe").mkdir()
    except PermissionError:
        return True
    except OSError:  # no /sys at all, or another refusal: the read-only case is skipped
        return False
    return False  # pragma: no cover - a writable /sys


def _places(tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """Kind of fault -> (an output path showing it, the words the message must contain)."""
    blocker = tmp_path / "a-file"
    blocker.write_text("in the way")
    folder = tmp_path / "a-folder.mcap"
    folder.mkdir()
    full = tmp_path / "full.mcap"
    full.symlink_to("/dev/full")  # every write to it fails with ENOSPC
    places = {
        "under a file": (blocker / "x.mcap", "a file"),
        "a folder": (folder, "is a folder"),
        "a full disk": (full, "the disk is full"),
    }
    if _read_only_available():
        places["read-only"] = (READ_ONLY / "x.mcap", "permission denied")
    return places


def _place(tmp_path: Path, fault: str) -> tuple[Path, str]:
    """The output path showing ``fault`` and the words its message must contain; skips the
    read-only case where this system has no read-only location."""
    places = _places(tmp_path)
    if fault not in places:
        pytest.skip("no read-only location on this system")
    return places[fault]


def _one_line(err: str, path: Path, words: str) -> None:
    """One error line, naming the path; a full disk found at the first write may follow the
    command's own progress line ("compiling kernels ..."), which is not an error."""
    errors = [line for line in err.splitlines() if line.startswith("harps ")]
    assert len(errors) == 1, err
    assert err.rstrip("\n").endswith(errors[0]), err
    assert str(path) in errors[0], err
    assert words in errors[0], err
    assert "Traceback" not in err, err


@pytest.mark.parametrize("fault", ["under a file", "a folder", "a full disk", "read-only"])
def test_sim_refuses_an_output_it_cannot_write(tmp_path: Path, capsys, fault: str) -> None:
    out, words = _place(tmp_path, fault)
    assert main(["sim", *QUICK, "--human", "none", "--out", str(out)]) == EXIT_USAGE
    _one_line(capsys.readouterr().err, out, words)


@pytest.mark.parametrize("fault", ["under a file", "read-only"])
def test_study_tui_and_script_refuse_an_output_folder_they_cannot_write(tmp_path: Path, capsys, fault: str) -> None:
    out, words = _place(tmp_path, fault)
    folder = out.parent
    assert main(["study", "human", "--trials", "1", *QUICK, "--workers", "1", "--out", str(folder)]) == EXIT_USAGE
    _one_line(capsys.readouterr().err, folder, words)
    assert main(["tui", "--log-dir", str(folder)]) == EXIT_USAGE
    _one_line(capsys.readouterr().err, folder, words)
    script = REPOSITORY / "examples" / "operator.harps"
    assert main(["script", str(script), "--out", str(out)]) == EXIT_USAGE
    _one_line(capsys.readouterr().err, folder, words)


@pytest.mark.parametrize("fault", ["under a file", "read-only"])
def test_analyze_refuses_an_output_folder_it_cannot_write(tmp_path: Path, capsys, fault: str) -> None:
    out, _ = _place(tmp_path, fault)
    log = write_trial(tmp_path / "logs" / "trial.mcap")
    assert main(["analyze", str(log), "--out", str(out.parent / "analysis")]) == EXIT_USAGE
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert str(out.parent) in err, err
    assert "Traceback" not in err, err


def test_a_disk_that_fills_mid_trial_leaves_a_readable_cut_log(tmp_path: Path, capsys, monkeypatch) -> None:
    """A fake file system with room for 30 kB: the trial stops at the refused write, the command
    says so in one line, and the log reads up to its last whole chunk."""
    room = {"left": 30_000}
    real_write = recording._UnbufferedFile.write

    def write_until_full(self: recording._UnbufferedFile, data: bytes) -> int:
        if len(data) > room["left"]:
            if room["left"] > 0:  # a partial write, as a real full disk gives
                real_write(self, bytes(data)[: room["left"]])
                room["left"] = 0
            raise OSError(errno.ENOSPC, "No space left on device")
        room["left"] -= len(data)
        return real_write(self, data)

    monkeypatch.setattr(recording._UnbufferedFile, "write", write_until_full)
    out = tmp_path / "filled.mcap"
    assert main(["sim", *QUICK, "--human", "none", "--out", str(out)]) == EXIT_USAGE
    _one_line(capsys.readouterr().err, out, "the disk is full")
    assert 0 < out.stat().st_size <= 30_000
    frames = load_session(out)
    row = frames["session"].iloc[0]
    assert row["cut"]
    assert row["truncated"]
    assert len(frames["harps/drone"]) > 0
