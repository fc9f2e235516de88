"""Per-trial metrics from a loaded session log, the table over many trials, and its summary.

Every count comes from the events in the log, never from the ``/harps/trial/end`` message, so a
cut trial gets the same treatment as a finished one; when the end message exists, ``consistent``
says whether the events agree with it and ``mismatch`` names the fields that do not.
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from harps.analysis.accuracy import compass_accuracy, observations, softmax_accuracy
from harps.analysis.session_log import load_session
from harps.core.domain.sensors import ZONE_CAPTURED, ZONE_DETECTED
from harps.core.mission.asking import CLOSED_OUTCOMES, OUTCOMES
from harps.core.mission.survey import score_values

TTC_TOLERANCE_S = 1e-3
"""How far the time to capture from the events may lie from the end message's (both come from
the same simulated clock, so only rounding separates them)."""
CAMERA_KEY = "harps/camera"
SURVEY_KEY = "harps/survey"

ENDING_COLUMNS: tuple[str, ...] = tuple(o for o in OUTCOMES if o not in ("yes", "no"))
"""How the questions not answered Yes or No ended, a count column each (see :mod:`harps.core.mission.asking`)."""
COLUMNS: tuple[str, ...] = (
    "session",
    "file",
    "scenario",
    "seed",
    "mode",
    "human",
    "planner",
    "policy",
    "cut",
    "damaged",
    "reason",
    "captured",
    "time_to_capture_s",
    "first_sighting_s",
    "duration_s",
    "decisions",
    "questions",
    "answers",
    *ENDING_COLUMNS,
    "availability",
    "statements",
    "sketches",
    "sketch_rate_per_min",
    "view_rate_per_min",
    "observations",
    "softmax_accuracy",
    "compass_accuracy",
    "rtlx",
    "mdmt_trust",
    "mdmt_reliable",
    "mdmt_capable",
    "consistent",
    "mismatch",
)
"""The metrics table's columns, in order (``analyze`` adds ``error``)."""
INT_COLUMNS = (
    "seed",
    "decisions",
    "questions",
    "answers",
    *ENDING_COLUMNS,
    "statements",
    "sketches",
    "observations",
)
BOOL_COLUMNS = ("cut", "damaged", "captured", "consistent")


def _find_key(tree: Any, key: str) -> Any:
    """The first value of ``key`` anywhere in a nested dict/list (the session config's layout is its own)."""
    if isinstance(tree, Mapping):
        if key in tree:
            return tree[key]
        children: Iterable[Any] = tree.values()
    elif isinstance(tree, list):
        children = tree
    else:
        return None
    for child in children:
        found = _find_key(child, key)
        if found is not None:
            return found
    return None


def _first_time_in(frames: dict[str, pd.DataFrame], zone: int) -> float:
    """The first simulated time the target was in ``zone`` or nearer (the capture zone lies inside the
    detection zone): from the truth, else the drone's reading; NaN when it never was."""
    truth = frames["harps/truth"]
    if len(truth):
        hits = truth.index[truth["zone"] >= zone]
    else:  # a log without truth: the drone's own reading is the next best evidence
        drone = frames["harps/drone"]
        hits = drone.index[drone["reading"] >= zone] if len(drone) else []
    return float(hits[0]) if len(hits) else math.nan


def _meta(frames: dict[str, pd.DataFrame]) -> dict[str, Any]:
    """The session row, with seed/mode/human/planner filled from the trial start where the metadata lacks them.

    Not the scenario: the trial start holds its display name, which ``load_scenario`` need not know.
    """
    meta: dict[str, Any] = frames["session"].iloc[0].to_dict()
    start = frames["harps/trial/start"]
    if len(start):
        first = start.iloc[0]
        for name in ("seed", "mode", "human", "planner"):
            if meta.get(name) is None:
                meta[name] = first[name]
        policy = first.get("policy")
        meta["policy"] = "pomcp" if policy is None or pd.isna(policy) else policy  # logs from before baselines
    return meta


def _last_time(frames: dict[str, pd.DataFrame]) -> float:
    times = [float(f.index.max()) for key, f in frames.items() if key.startswith("harps/") and len(f)]
    return max(times) if times else math.nan


def _check_end(end: pd.Series, counted: dict[str, Any]) -> list[str]:
    """The fields where the events disagree with the trial end message."""
    wrong = [k for k in ("decisions", "questions", "answers", "statements", "sketches") if int(end[k]) != counted[k]]
    if bool(end["captured"]) != counted["captured"]:
        wrong.append("captured")
    ttc_end, ttc = float(end["time_to_capture_s"]), counted["time_to_capture_s"]
    if math.isnan(ttc_end) != math.isnan(ttc) or (not math.isnan(ttc) and abs(ttc_end - ttc) > TTC_TOLERANCE_S):
        wrong.append("time_to_capture_s")
    return wrong


def trial_metrics(frames: dict[str, pd.DataFrame]) -> dict[str, Any]:
    """The metrics of one trial from :func:`~harps.analysis.session_log.load_session`'s frames (keys: :data:`COLUMNS`).

    - ``captured``: the truth was ever in the capture zone; ``time_to_capture_s`` the first such
      time (NaN if not captured).
    - ``first_sighting_s``: the first time the truth was in the sensor's view, detection or capture
      zone (without a truth topic, the drone's first such reading; NaN if never): a miss with a
      sighting is a failed interception, one without a failed search.
    - ``duration_s``: the time to capture if captured; for a timeout, the flight time from the
      session config (``flight_time_s``), else the last simulated time logged.
    - ``decisions``, ``questions``, ``statements``, ``sketches``: messages on those topics;
      ``answers`` the Yes/No answers; ``dont_know``, ``no_answer`` (the window closed first; a
      log written before outcomes were told apart says "null"), ``unavailable`` and the
      ``closed_by_*`` endings (cut off while open: by the capture, the flight time, a stop, the
      sketch's removal) count how the other questions ended (:mod:`harps.core.mission.asking`);
      ``availability`` = answers / the questions not cut off (NaN when there are none): a question
      cut off says nothing of whether the operator would have answered it.
    - ``sketch_rate_per_min``: sketches per minute of ``duration_s`` (the paper's sketches per
      scenario time); ``view_rate_per_min``: camera switches (``/harps/camera`` messages) per
      minute, NaN when the log has no camera topic.
    - ``observations``: answers plus statements; ``softmax_accuracy`` and ``compass_accuracy``
      as in :mod:`harps.analysis.accuracy`.
    - ``rtlx``, ``mdmt_trust``, ``mdmt_reliable``, ``mdmt_capable``: the questionnaire's scores
      (:func:`harps.core.mission.survey.score_values`; NaN without a ``/harps/survey`` answer, as in headless trials).
    - ``consistent``: the counts, capture and time to capture agree with ``/harps/trial/end``
      (None when the trial did not end); ``mismatch``: the fields that do not, comma-separated
      ("" when all agree, None when the trial did not end).
    """
    meta = _meta(frames)
    ttc = _first_time_in(frames, ZONE_CAPTURED)
    captured = not math.isnan(ttc)
    end = frames["harps/trial/end"]
    reason = str(end["reason"].iloc[-1]) if len(end) else None
    if captured:
        duration = ttc
    else:
        flight = _find_key(meta.get("config"), "flight_time_s") if reason == "timeout" else None
        duration = float(flight) if isinstance(flight, (int, float)) else _last_time(frames)

    answers = frames["harps/answer"]["answer"]
    questions = len(frames["harps/question"])
    answered = int(answers.isin(("yes", "no")).sum())
    judged = questions - int(answers.isin(CLOSED_OUTCOMES).sum())  # the questions the operator had time for
    counted: dict[str, Any] = {
        "captured": captured,
        "time_to_capture_s": ttc,
        "decisions": len(frames["harps/decision"]),
        "questions": questions,
        "answers": answered,
        "statements": len(frames["harps/statement"]),
        "sketches": len(frames["harps/sketch"]),
    }
    minutes = duration / 60.0 if duration > 0 else math.nan  # NaN (no time logged) compares False too

    def per_minute(count: int) -> float:
        return count / minutes if not math.isnan(minutes) else math.nan

    views = per_minute(len(frames[CAMERA_KEY])) if CAMERA_KEY in frames else math.nan
    obs = observations(frames)
    mismatch = _check_end(end.iloc[-1], counted) if len(end) else []
    return {
        "session": meta["session"],
        "file": meta["file"],
        "scenario": meta.get("scenario"),
        "seed": meta.get("seed"),
        "mode": meta.get("mode"),
        "human": meta.get("human"),
        "planner": meta.get("planner"),
        "policy": meta.get("policy", "pomcp"),
        "cut": bool(meta["cut"]),
        "damaged": bool(meta.get("damaged", False)),
        "reason": reason,
        **counted,
        "first_sighting_s": _first_time_in(frames, ZONE_DETECTED),
        "duration_s": duration,
        **{e: int((answers == e).sum()) for e in ENDING_COLUMNS},  # load_session reads an old "null" as no_answer
        "availability": answered / judged if judged > 0 else math.nan,
        "sketch_rate_per_min": per_minute(counted["sketches"]),
        "view_rate_per_min": views,
        "observations": len(obs),
        "softmax_accuracy": softmax_accuracy(obs),
        "compass_accuracy": compass_accuracy(obs, frames["harps/sketch"]),
        **_survey_scores(frames),
        "consistent": (not mismatch) if len(end) else None,
        "mismatch": ",".join(mismatch) if len(end) else None,
    }


def _survey_scores(frames: dict[str, pd.DataFrame]) -> dict[str, float]:
    survey = frames.get(SURVEY_KEY)
    if survey is None or survey.empty:
        return score_values([])
    return score_values(zip(survey["instrument"], survey["scale"], survey["value"], strict=False))


def outcome(metrics: dict[str, Any]) -> str:
    """A few words on how a trial went (from :func:`~harps.analysis.metrics.trial_metrics`), for titles and tables."""
    if metrics["captured"]:
        text = f"captured at {metrics['time_to_capture_s']:.0f} s"
    elif isinstance(metrics["reason"], str) and metrics["reason"]:  # a table row holds NaN for "no end message"
        text = f"not captured ({metrics['reason']} at {metrics['duration_s']:.0f} s)"
    elif not math.isnan(metrics["duration_s"]):
        text = f"not captured by {metrics['duration_s']:.0f} s"
    else:
        text = "not captured"
    return text + (" [cut]" if metrics["cut"] else "")


def metrics_table(paths_or_frames: Iterable[str | Path | dict[str, pd.DataFrame]]) -> pd.DataFrame:
    """One row of :func:`trial_metrics` per trial, from log paths or already loaded frames (columns :data:`COLUMNS`).

    A file that cannot be read raises :class:`~harps.analysis.session_log.SessionLogError`; ``analyze``
    turns those into rows with an ``error`` instead.
    """
    rows = [trial_metrics(item if isinstance(item, dict) else load_session(item)) for item in paths_or_frames]
    return typed_table(pd.DataFrame(rows, columns=list(COLUMNS)))


def typed_table(table: pd.DataFrame) -> pd.DataFrame:
    """Counts as nullable integers and flags as nullable booleans, so a missing value (a trial that did not
    end, an unreadable file's row) is <NA> instead of turning the whole column into floats or objects."""
    for names, dtype in ((INT_COLUMNS, "Int64"), (BOOL_COLUMNS, "boolean")):
        for name in names:
            # e.g. a seed that is not a number in a hand-made log: keep the column as it is
            with contextlib.suppress(TypeError, ValueError):
                table[name] = table[name].astype(dtype)
    return table


def summary(table: pd.DataFrame) -> dict[str, Any]:
    """Aggregates over the trials of a metrics table (rows with an ``error`` are counted apart).

    ``n`` trials analysed, ``captured``, ``capture_rate`` (captured / n, NaN for no trial), mean and
    median ``time_to_capture_s`` over the captured trials, ``sighted`` (trials whose target was ever in
    the sensor's view), ``lost_after_sighting`` (of those, not captured), the median
    ``first_sighting_s`` over the sighted trials, ``cut`` trials and ``errors`` (unreadable files).
    """
    errors = int(table["error"].notna().sum()) if "error" in table else 0
    good = table[table["error"].isna()] if "error" in table else table
    n = len(good)
    captured = good["captured"].astype(bool) if n else pd.Series([], dtype=bool)
    ttc = good.loc[captured, "time_to_capture_s"].astype(float) if n else pd.Series([], dtype=float)
    seen = good["first_sighting_s"].astype(float).notna() if n else pd.Series([], dtype=bool)
    sighting = good.loc[seen, "first_sighting_s"].astype(float) if n else pd.Series([], dtype=float)
    return {
        "n": n,
        "captured": int(captured.sum()),
        "capture_rate": float(captured.mean()) if n else math.nan,
        "mean_time_to_capture_s": float(ttc.mean()) if len(ttc) else math.nan,
        "median_time_to_capture_s": float(np.median(ttc)) if len(ttc) else math.nan,
        "sighted": int(seen.sum()),
        "lost_after_sighting": int((seen & ~captured).sum()),
        "median_first_sighting_s": float(np.median(sighting)) if len(sighting) else math.nan,
        "cut": int(good["cut"].astype(bool).sum()) if n else 0,
        "errors": errors,
    }


def belief_error(frames: dict[str, pd.DataFrame]) -> pd.Series:
    """The distance (m) from the belief's mean to the true target at every belief update, indexed
    by ``t``: the truth is interpolated between its seconds. Empty without a truth topic."""
    belief, truth = frames["harps/belief"], frames["harps/truth"]
    if not len(belief) or not len(truth):
        return pd.Series([], index=pd.Index([], dtype="float64", name="t"), dtype="float64", name="belief_error_m")
    t = belief.index.to_numpy(dtype=float)
    truth_t = truth.index.to_numpy(dtype=float)
    tx = np.interp(t, truth_t, truth["target_x"].to_numpy(dtype=float))
    ty = np.interp(t, truth_t, truth["target_y"].to_numpy(dtype=float))
    error = np.hypot(belief["mean_x"].to_numpy(dtype=float) - tx, belief["mean_y"].to_numpy(dtype=float) - ty)
    return pd.Series(error, index=belief.index, name="belief_error_m")
