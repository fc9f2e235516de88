"""The replay viewer: a logged session as a function of time, played back read-only."""
