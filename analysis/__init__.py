"""Session-log analysis: MCAP logs to pandas frames, per-trial metrics, plots and ``harps analyze``.

- :mod:`harps.analysis.session_log`: :func:`load_session`, one tidy frame per topic, cut files read to the cut;
- :mod:`harps.analysis.accuracy`: the paper's softmax and compass accuracies of the operator's observations;
- :mod:`harps.analysis.metrics`: :func:`trial_metrics`, :func:`metrics_table`, :func:`summary`;
- :mod:`harps.analysis.plots`: trajectory and belief-spread PNGs (matplotlib, no GUI);
- :mod:`harps.analysis.report`: :func:`analyze` over files and folders, and the tables ``harps analyze`` prints.
"""

from harps.analysis.metrics import metrics_table, summary, trial_metrics
from harps.analysis.report import analyze
from harps.analysis.session_log import SessionLogError, load_session

__all__ = ["SessionLogError", "analyze", "load_session", "metrics_table", "summary", "trial_metrics"]
