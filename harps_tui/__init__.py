"""HARPS: human-assisted robotic planning and sensing.

``harps`` is the front end (the command line, the Textual operator console, scripted trials
and replay); :mod:`harps.core` is the decision core (never imports Textual) and
:mod:`harps.analysis` the session-log analysis. Importing ``harps`` itself loads nothing heavy.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("harps")
except PackageNotFoundError:  # a source tree that is not installed
    __version__ = "unknown"
