"""A study folder's settings record: written, checked, replaced while it binds nothing."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from harps.core.studies.catalogue import StudySettings
from harps.core.studies.runner import SETTINGS_NAME, StudySettingsError, _record, claim_settings


def _finish_a_trial(folder: Path) -> None:
    (folder / "none").mkdir(parents=True, exist_ok=True)
    (folder / "none" / "seed10001.json").write_text("{}")


def test_the_first_run_records_and_the_same_settings_pass(tmp_path: Path) -> None:
    assert claim_settings(tmp_path, StudySettings()) is None
    recorded = json.loads((tmp_path / SETTINGS_NAME).read_text())
    assert recorded == {
        "simulations": 2000,
        "particles": 10_000,
        "scenario": "default",
        "close_search": True,
        "tie_break": "sighting",
    }
    _finish_a_trial(tmp_path)
    # the mission's default budget given explicitly is the same setting as none given
    assert claim_settings(tmp_path, StudySettings(simulations=2000, particles=10_000)) is None


def test_other_settings_are_refused_once_a_trial_has_finished_and_replace_the_record_before(tmp_path: Path) -> None:
    claim_settings(tmp_path, StudySettings(simulations=30))
    assert claim_settings(tmp_path, StudySettings(simulations=40)) is None  # nothing played yet
    assert json.loads((tmp_path / SETTINGS_NAME).read_text())["simulations"] == 40
    _finish_a_trial(tmp_path)
    with pytest.raises(StudySettingsError, match=r"simulations 40 \(this run: 30\)") as refused:
        claim_settings(tmp_path, StudySettings(simulations=30))
    assert "fresh --out" in str(refused.value)
    assert json.loads((tmp_path / SETTINGS_NAME).read_text())["simulations"] == 40


def test_a_setting_missing_from_the_record_is_what_its_trials_were_played_with(tmp_path: Path) -> None:
    """A record from before a setting was recorded: the tie-break then was none (the search's own
    noise), so the folder's trials do not pass as played with today's default; other settings
    missing from it are their defaults."""
    _finish_a_trial(tmp_path)
    (tmp_path / SETTINGS_NAME).write_text(json.dumps({"simulations": 2000, "particles": 10_000, "scenario": "default"}))
    assert claim_settings(tmp_path, StudySettings(tie_break="none")) is None
    with pytest.raises(StudySettingsError, match=r"tie_break 'none' \(this run: 'sighting'\)"):
        claim_settings(tmp_path, StudySettings())
    with pytest.raises(StudySettingsError, match=r"close_search True \(this run: False\)"):
        claim_settings(tmp_path, StudySettings(close_search=False, tie_break="none"))


def test_trials_from_before_the_record_are_taken_with_a_warning(tmp_path: Path) -> None:
    """Taken as played with this run's settings, but not with a tie-break: there was none then."""
    _finish_a_trial(tmp_path)
    with pytest.raises(StudySettingsError, match=r"tie_break 'none' \(this run: 'sighting'\)"):
        claim_settings(tmp_path, StudySettings(simulations=500))
    assert not (tmp_path / SETTINGS_NAME).exists()
    warning = claim_settings(tmp_path, StudySettings(simulations=500, tie_break="none"))
    assert warning is not None
    assert "before studies recorded their settings" in warning
    assert "500" in warning
    assert json.loads((tmp_path / SETTINGS_NAME).read_text())["simulations"] == 500


def test_an_unreadable_record_binds_only_when_trials_have_finished(tmp_path: Path) -> None:
    (tmp_path / SETTINGS_NAME).write_text("{not json")
    assert claim_settings(tmp_path, StudySettings()) is None  # nothing played: replaced
    assert json.loads((tmp_path / SETTINGS_NAME).read_text())["simulations"] == 2000
    (tmp_path / SETTINGS_NAME).write_text("{not json")
    _finish_a_trial(tmp_path)
    with pytest.raises(StudySettingsError, match="cannot read"):
        claim_settings(tmp_path, StudySettings())


def test_a_record_is_written_only_where_none_exists(tmp_path: Path) -> None:
    path = tmp_path / SETTINGS_NAME
    assert _record(path, {"simulations": 1})
    assert not _record(path, {"simulations": 2})  # another host's record holds
    assert json.loads(path.read_text()) == {"simulations": 1}
    assert _record(path, {"simulations": 3}, replace=True)
    assert json.loads(path.read_text()) == {"simulations": 3}
    assert sorted(p.name for p in tmp_path.iterdir()) == [SETTINGS_NAME]  # no temporary left
